"""sweep's window: auto by default (it grows over a slow link, never past the byte cap),
--window N fixed, --window 1 stop-and-wait; every echo verified either way."""

from __future__ import annotations

import json
import re
from collections import deque
from pathlib import Path
from typing import Any

import pytest

from fap_console.capture.records import read_capture
from fap_console.protocol import ReplyDecoder, RequestDecoder, ServoEcho, SetServo, echo_of
from fap_console.state import ErrorKind

SLOW = "fapemu://?latency=16ms"
"""A USB adapter's 16 ms latency timer before every reply, at 9600 baud."""


def most_in_flight(capture: Path) -> int:
    """The most servo commands on the wire at once, from the capture's bytes: sent and
    not yet answered (an echo answers its own command and any before it whose reply the
    board dropped: it has taken those in too)."""
    requests, replies = RequestDecoder(), ReplyDecoder()
    waiting: deque[SetServo] = deque()
    peak = 0
    for record in read_capture(capture):
        if record.dir == "tx":
            waiting.extend(f for f in requests.feed(record.data) if isinstance(f, SetServo))
            peak = max(peak, len(waiting))
            continue
        for reply in replies.feed(record.data):
            if isinstance(reply, ServoEcho) and any(echo_of(f) == reply for f in waiting):
                while echo_of(waiting.popleft()) != reply:
                    pass
    return peak


def _slow_sweep(cli: Any, tmp_path: Path) -> tuple[Any, Path]:
    """`sweep --servo 1 --step 8` over the slow link, recorded: its run and its capture."""
    capture = tmp_path / "sweep.jsonl"
    run = cli(
        "sweep", "--port", SLOW, "--record", str(capture), "--json", "--servo", "1",
        "--step", "8",
    )  # fmt: skip
    assert run.code == 0, run.err
    return run, capture


def test_auto_window_grows_over_a_slow_link_and_verifies_every_echo(cli, tmp_path: Path) -> None:
    run, capture = _slow_sweep(cli, tmp_path)
    record = json.loads(run.out)
    assert record["ok"] is True and record["window"] == "auto"
    assert record["verified"] == record["frames"] and record["failed"] == {}
    # No board error. The client's latency advice may count once when a loaded machine
    # answered its first frames slowly, before the window had grown (the sweep says it
    # otherwise): a true note about the round trips, not a failure.
    assert set(record["errors"]) <= {ErrorKind.SLOW.value}, record["errors"]
    assert record["window_max"] > 1
    # Its rate is held to the sending wire, not to stop-and-wait's.
    assert record["theoretical_per_s"] == pytest.approx(320.0)
    assert 1 < most_in_flight(capture) <= 32 // 3


def test_the_latency_advice_says_the_window_hid_it(cli) -> None:
    run = cli("sweep", "--port", SLOW, "--no-record", "--servo", "1", "--step", "8")
    assert run.code == 0, run.err
    text = " ".join(run.out.split())
    assert "window auto (1-10)" in text
    # Whichever said it (the client, from replies alone on the wire, or the sweep, from
    # its shortest round trip), the figure is what the machine gave: at least the timer.
    over = re.search(r"round trips \d+ ms, (\d+) ms over the wire", text)
    assert over is not None and int(over.group(1)) >= 16, text
    assert "The auto window hid it here: up to" in text
    assert "verified 97/97 frames" in text


def test_max_in_flight_bytes_caps_the_auto_window(cli, tmp_path: Path) -> None:
    config = tmp_path / "small-buffer.toml"
    config.write_text("max_in_flight_bytes = 8\n")  # two 3-byte frames fit, not three
    capture = tmp_path / "sweep.jsonl"
    run = cli(
        "sweep", "--config", str(config), "--port", SLOW, "--record", str(capture),
        "--json", "--servo", "1", "--step", "16",
    )  # fmt: skip
    assert run.code == 0, run.err
    record = json.loads(run.out)
    assert record["verified"] == record["frames"]
    assert record["window_max"] == 2
    assert most_in_flight(capture) == 2


@pytest.mark.parametrize("window", [1, 3])
def test_a_fixed_window_is_kept(cli, tmp_path: Path, window: int) -> None:
    capture = tmp_path / "sweep.jsonl"
    run = cli(
        "sweep", "--port", SLOW, "--record", str(capture), "--json", "--servo", "1",
        "--step", "16", "--window", str(window),
    )  # fmt: skip
    assert run.code == 0, run.err
    record = json.loads(run.out)
    assert (record["window"], record["window_max"]) == (window, window)
    assert record["verified"] == record["frames"]
    assert most_in_flight(capture) == window
    if window == 1:  # stop-and-wait is held to its own limit: request and echo
        assert record["theoretical_per_s"] == pytest.approx(160.0)


def test_a_dropped_echo_fails_its_frame_and_the_window_grows_again(cli, tmp_path: Path) -> None:
    """A board that drops every 20th reply: each drop is one timeout (the window goes
    back to 1, tests/test_window.py), and the window grows again after it."""
    capture = tmp_path / "sweep.jsonl"
    run = cli(
        "sweep", "--port", SLOW + "&drop=20", "--record", str(capture), "--json",
        "--servo", "1", "--step", "8",
    )  # fmt: skip
    assert run.code == 1
    record = json.loads(run.out.splitlines()[-1])
    lost = record["failed"].get("timeout", 0)
    assert lost >= 1 and set(record["failed"]) == {"timeout"}
    assert record["verified"] == record["frames"] - lost
    assert record["window_max"] > 1
    assert most_in_flight(capture) <= 32 // 3


def test_over_a_slow_link_the_whole_window_goes_out_after_the_first_echo(
    cli, tmp_path: Path
) -> None:
    """The board answers the sweep's first frame alone; its round trip (23 ms: 16 ms of
    latency timer) wants 9 in flight, and those go out before the second echo is back:
    the wire is busy from there, not after three more round trips of growing by one."""
    _, capture = _slow_sweep(cli, tmp_path)
    requests, replies = RequestDecoder(), ReplyDecoder()
    echoes = 0
    sent = [0, 0]  # servo frames sent before the first echo, and before the second
    for record in read_capture(capture):
        if record.dir == "tx":
            sent[echoes] += sum(isinstance(f, SetServo) for f in requests.feed(record.data))
        else:
            echoes += sum(isinstance(r, ServoEcho) for r in replies.feed(record.data))
        if echoes >= 2:
            break
    # ceil(23 ms / 3.125 ms) + 1 = 9 at the least (a loaded machine's slower first answer
    # may want more), never past the cap of 10.
    assert sent[0] == 1  # the board answers once before more is sent
    assert 9 <= sent[1] <= 32 // 3


def test_a_fixed_window_may_be_as_large_as_the_auto_window_s_cap(cli) -> None:
    """The summary said `window auto (1-10)` and `--window 10` was refused (`1-8`): the
    largest fixed window is the auto window's cap at the default byte limit."""
    auto = cli("sweep", "--port", "fapemu://?baud=0", "--no-record", "--servo", "1", "--step", "64")
    assert auto.code == 0, auto.err
    cap = re.search(r"window auto \(1-(\d+)\)", auto.out)
    assert cap is not None, auto.out
    fixed = cli(
        "sweep", "--port", "fapemu://?baud=0", "--no-record", "--servo", "1", "--step", "64",
        "--window", cap[1],
    )  # fmt: skip
    assert fixed.code == 0, fixed.err
    assert f"window {cap[1]}:" in fixed.out
