"""`sweep` and the aircraft: the swept servo goes back to its failsafe value on every exit."""

from __future__ import annotations

import itertools
import json
import signal
import threading
from pathlib import Path

import pytest
from board_watch import requests_served, wait_for_requests
from hypothesis import given
from hypothesis import strategies as st
from processes import answer_on_a_terminal, console, signal_after_lines

from emulator import get_board
from fap_console.capture.records import read_capture
from fap_console.commands.sweep import sweep_values
from fap_console.config import ConsoleConfig
from fap_console.protocol import RequestDecoder, SetServo
from fap_console.signals import Shield

ELEVATOR_FAILSAFE = 77
CONFIG = f"[servo.2]\nfailsafe = {ELEVATOR_FAILSAFE}\n"


def _config(tmp_path: Path) -> Path:
    path = tmp_path / "console.toml"
    path.write_text(CONFIG)
    return path


def _frames(capture: Path, direction: str) -> list[bytes]:
    return [r.data for r in read_capture(capture) if r.dir == direction]


@pytest.mark.parametrize(
    ("sig", "code"),
    [(signal.SIGINT, 130), (signal.SIGTERM, 143), (signal.SIGHUP, 129)],
    ids=["SIGINT", "SIGTERM", "SIGHUP"],
)
def test_a_sweep_stopped_by_a_signal_sends_the_failsafe_value_last(
    tmp_path: Path, sig: signal.Signals, code: int
) -> None:
    capture = tmp_path / "c.jsonl"
    argv = ["sweep", "--port", "fapemu://", "--config", str(_config(tmp_path))]
    argv += ["--record", str(capture), "--servo", "2", "--repeat", "50"]
    proc = console(*argv)
    out, err = signal_after_lines(proc, capture, 20, sig)
    assert proc.returncode == code, err
    assert "Traceback" not in err
    failsafe = bytes([0x01, ELEVATOR_FAILSAFE, 0xAA])
    sent = _frames(capture, "tx")
    assert sent[-1] == failsafe  # the last thing the elevator was told
    assert b"".join(_frames(capture, "rx")).endswith(failsafe)  # and the board echoed it
    lines = [line for line in out.splitlines() if line.startswith("failsafe")]
    assert lines == [f"failsafe: servo 2 (elevator) to {ELEVATOR_FAILSAFE} (38.1°) sent and echoed"]


def test_a_sweep_that_fails_still_returns_the_servo_to_failsafe(
    cli, tmp_path: Path, board_name: str
) -> None:
    board = get_board(board_name)
    url = f"fapemu://{board_name}?baud=0&corrupt=7"
    run = cli(
        "sweep", "--port", url, "--config", str(_config(tmp_path)), "--no-record",
        "--servo", "2", "--step", "32",
    )  # fmt: skip
    assert run.code == 1
    assert "sweep failed" in run.error_line()
    assert board.commanded[1] == ELEVATOR_FAILSAFE
    assert "failsafe: servo 2 (elevator) to 77 (38.1°) sent and echoed" in run.out


def test_a_sweep_that_completes_ends_at_failsafe(cli, tmp_path: Path, board_name: str) -> None:
    board = get_board(board_name)
    run = cli(
        "sweep", "--port", f"fapemu://{board_name}?baud=0", "--config", str(_config(tmp_path)),
        "--no-record", "--servo", "2", "--step", "64",
    )  # fmt: skip
    assert run.code == 0, run.err
    assert board.commanded[1] == ELEVATOR_FAILSAFE
    assert run.out.splitlines()[-1] == (
        "failsafe: servo 2 (elevator) to 77 (38.1°) sent and echoed"
    )


def test_a_failsafe_that_gets_no_answer_fails_the_run_and_says_so(cli) -> None:
    run = cli("sweep", "--port", "fapemu://?drop=all", "--no-record", "--servo", "1")
    assert run.code == 1
    (line,) = [x for x in run.out.splitlines() if x.startswith("failsafe")]
    assert line.startswith("failsafe NOT confirmed: servo 1 (rudder) to 128")


@given(st.integers(0, 255), st.integers(1, 255), st.integers(1, 3))
def test_the_sweep_path_runs_from_failsafe_through_0_and_255_back_to_failsafe(
    failsafe: int, step: int, repeat: int
) -> None:
    path = sweep_values(failsafe, step, repeat)
    assert path[0] == failsafe and path[-1] == failsafe
    assert all(0 <= v <= 255 for v in path)
    assert all(0 < abs(b - a) <= step for a, b in itertools.pairwise(path))
    turns = [v for a, v, b in zip(path, path[1:], path[2:], strict=False) if (v - a) * (b - v) < 0]
    # The turning points: min and max `repeat` times (from a failsafe of 0 the
    # path starts at min, so the first and last min are its ends, not turns).
    expected = [255, 0] * (repeat - 1) + [255] if failsafe == 0 else [0, 255] * repeat + [0]
    assert turns == expected


def test_the_throttle_path_is_exactly_0_to_255_to_0() -> None:
    assert sweep_values(0, 64, 1) == [0, 64, 128, 192, 255, 192, 128, 64, 0]
    assert sweep_values(128, 64, 1) == [128, 64, 0, 64, 128, 192, 255, 192, 128, 64, 0, 64, 128]


def test_sweeping_the_throttle_needs_yes_and_sends_nothing_without_it(cli, board_name: str) -> None:
    board = get_board(board_name)
    run = cli("sweep", "--port", f"fapemu://{board_name}?baud=0", "--no-record", "--servo", "3")
    assert run.code == 2
    assert run.error_line() == (
        "fap-console: sweep runs servo 3 (throttle) up to 255 and its failsafe is 0 "
        "(a motor or a release?): add --yes to confirm"
    )
    assert board.status()["counters"]["requests"] == 0
    yes = cli("sweep", "--port", f"fapemu://{board_name}?baud=0", "--no-record", "--servo", "3",
              "--step", "64", "--yes")  # fmt: skip
    assert yes.code == 0, yes.err


def test_a_servo_whose_failsafe_is_not_0_needs_no_yes(cli, tmp_path: Path) -> None:
    config = tmp_path / "c.toml"
    config.write_text("[servo.3]\nfailsafe = 40\n[servo.1]\nfailsafe = 0\n")
    throttle = cli("sweep", "--port", "fapemu://?baud=0", "--config", str(config),
                   "--no-record", "--servo", "3", "--step", "64")  # fmt: skip
    assert throttle.code == 0, throttle.err
    rudder = cli("sweep", "--port", "fapemu://?baud=0", "--config", str(config),
                 "--no-record", "--servo", "1", "--step", "64")  # fmt: skip
    assert rudder.code == 2 and "servo 1 (rudder)" in rudder.error_line()


@pytest.mark.pty
@pytest.mark.parametrize(("answer", "code"), [(b"y\n", 0), (b"n\n", 1), (b"\n", 1)])
def test_on_a_terminal_the_throttle_sweep_asks_first(answer: bytes, code: int) -> None:
    argv = ["sweep", "--port", "fapemu://?baud=0", "--servo", "3", "--step", "64", "--no-record"]
    returncode, out, err = answer_on_a_terminal(argv, answer)
    assert returncode == code, err
    assert b"Sweep it? [y/N]" in err
    if code == 0:
        assert b"verified 9/9 frames" in out
    else:
        assert out == b""
        # The prompt and the answer share a line on a terminal; the error follows.
        assert err.endswith(
            b"fap-console: sweep of servo 3 (throttle) not confirmed: nothing was sent\n"
        )


def test_a_safety_pilot_takeover_stops_the_sweep_for_good(cli, board_name: str) -> None:
    board = get_board(board_name)
    took_over = threading.Event()

    def take_over_then_hand_back() -> None:
        wait_for_requests(board, 20, 20)
        board.set_mode("manual")
        took_over.set()
        wait_for_requests(board, requests_served(board) + 1, 20)
        board.set_mode("auto")  # control comes back: the sweep must not carry on

    pilot = threading.Thread(target=take_over_then_hand_back, daemon=True)
    pilot.start()
    run = cli("sweep", "--port", f"fapemu://{board_name}", "--no-record", "--servo", "1",
              "--boot-wait", "0")  # fmt: skip
    pilot.join(20)
    assert took_over.is_set()
    assert run.code == 1
    line = run.error_line()
    assert line.startswith("fap-console: safety pilot took control at frame ")
    assert line.endswith(": sweep stopped")
    frame = int(line.split("at frame ")[1].split(":")[0])
    assert 20 <= frame <= 80  # the watcher thread may lag on a loaded machine
    # The probe, the frames up to the refused one, those already on the wire behind it
    # (the auto window: at most max_in_flight_bytes of 3-byte frames in flight, the
    # refused one among them) and the failsafe: nothing more went out.
    behind = ConsoleConfig().max_in_flight_bytes // 3 - 1
    assert board.status()["counters"]["requests"] <= 1 + frame + behind + 1
    assert board.commanded[0] == 128


def test_a_signal_during_the_failsafe_is_held_until_it_is_out() -> None:
    guard = Shield()
    with guard.shielded():
        guard.raise_or_hold(KeyboardInterrupt())  # returns: held, not raised
        guard.raise_or_hold(SystemExit(143))  # the first one is what counts
    held = guard.take_held()
    assert isinstance(held, KeyboardInterrupt)
    assert guard.take_held() is None
    with pytest.raises(SystemExit):
        guard.raise_or_hold(SystemExit(143))  # unshielded: raised at once


def test_a_sweep_stopped_early_sends_nothing_it_does_not_report(cli, board_name: str) -> None:
    """Issue 9: after 5 timeouts two queued frames still went out, unreported, before the
    failsafe. Now what is still queued is withdrawn and what is on the wire is reported."""
    board = get_board(board_name)
    run = cli("sweep", "--port", f"fapemu://{board_name}?drop=all", "--no-record", "--json",
              "--boot-wait", "0", "--servo", "1")  # fmt: skip
    assert run.code == 1
    lines = [json.loads(line) for line in run.out.splitlines()]
    reported = [r["value"] for r in lines if r.get("event") == "failure"]
    frames = [RequestDecoder().feed(f)[0] for f in board.requests()]
    sent = [f for f in frames if isinstance(f, SetServo)]  # (the loopback check reads first)
    assert frames[-1] == SetServo(1, 128)  # the failsafe, last
    assert [f.value for f in sent[:-1]] == reported  # every sweep frame sent was reported
