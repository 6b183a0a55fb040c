"""`fap-console preflight` against `fap-emulator --pty`, a scripted person at its prompts."""

from __future__ import annotations

import io
import json
import re
import signal
import subprocess
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any

import pytest
from scripted_person import BIN, Emulator, run_preflight

from emulator.sticks import SWEEP_DWELL
from fap_console.capture.records import read_capture
from fap_console.cli import main
from fap_console.config import load_config
from fap_console.protocol import RequestDecoder, SetServo

pytestmark = pytest.mark.pty

FAILSAFE = "128,128,0,128"
READ_ALL_SECONDS = (5 + 5 + 3 + 3) * 10 / 9600
"""One read of the four sticks on the wire: a 0x06 and a 0x04 request and their replies, 8N1."""


def report_of(outcome: Any) -> dict[str, Any]:
    return json.loads((outcome.report_dir / "report.json").read_text())


def step(report: dict[str, Any], name: str) -> dict[str, Any]:
    return next(s for s in report["steps"] if s["name"] == name)


def test_the_whole_check_passes_with_a_person_at_the_bench(bench, tmp_path: Path) -> None:
    board = bench()
    junit = tmp_path / "preflight.xml"
    outcome = run_preflight(board, tmp_path / "reports", "--junit", str(junit))
    assert outcome.code == 0, outcome.err
    assert outcome.out.splitlines()[-1].startswith("report: ")
    report = report_of(outcome)
    assert [(s["name"], s["result"]) for s in report["steps"]] == [
        (name, "PASS") for name in ("link", "switch", "sticks", "servos", "failsafe")
    ]
    assert report["result"] == "PASS" and report["complete"] is True
    switch = step(report, "switch")
    for key in ("to_manual", "to_auto"):
        assert switch[key]["prompt_to_detected_ms"] >= switch[key]["prompt_to_evidence_ms"] >= 0
    assert switch["refused"] == switch["echoed"] == "4/4"
    channels = step(report, "sticks")["channels"]
    assert [c["servo"] for c in channels] == [1, 2, 3, 4]
    # The emulated hand holds each end for SWEEP_DWELL s, the time of many reads of the
    # four sticks at 9600 baud: the check reads the ends themselves, however loaded the
    # machine, not whichever value on the way its last read happened to catch.
    assert SWEEP_DWELL > 10 * READ_ALL_SECONDS
    for c, rest in zip(channels, (128, 128, 0, 128), strict=True):
        assert (c["min"], c["centre"], c["max"], c["jitter"]) == (0, rest, 255, 0)
    # The suggested block is a config file the console takes, with each stick's rest.
    suggested = tmp_path / "suggested.toml"
    suggested.write_text(report["suggested_config"])
    assert load_config(str(suggested)).failsafe == (128, 128, 0, 128)
    throttle = (
        "[servo.3]\nfailsafe = 0  # throttle: stick 0-255, jitter 0;"
        " a motor: its low end, motor off\n"
    )
    assert throttle in report["suggested_config"]
    # Every step has its table in the readable report, and the run's capture is beside it.
    md = (outcome.report_dir / "report.md").read_text()
    for name in ("link", "switch", "sticks", "servos", "failsafe"):
        assert f"## {name}: PASS\n" in md
    assert md.count("| check | found |") == 5
    assert (outcome.report_dir / "capture.jsonl").stat().st_size > 0
    suite = ET.parse(junit).getroot().find("testsuite")
    assert suite is not None and suite.get("tests") == "5" and suite.get("failures") == "0"
    assert (outcome.report_dir / "report.xml").read_bytes() == junit.read_bytes()
    # The run ends at the failsafe, and the board says so itself.
    assert board.status()["commanded"] == FAILSAFE


@pytest.mark.parametrize(
    ("defect", "steps", "failed", "evidence"),
    [
        (("--stuck-switch",), "switch", "switch", lambda s: s["to_manual"]["detected"] is False),
        (("--swap", "1:2"), "sticks", "sticks", lambda s: s["channels"][0]["moved_channel"] == 2),
        (("--short-stick", "4"), "sticks", "sticks", lambda s: s["channels"][3]["travel"] < 0.9),
        (("--jitter-stick", "2"), "sticks", "sticks", lambda s: s["channels"][1]["jitter"] > 4),
        (("--bad-echo", "1"), "servos", "servos", lambda s: s["servos"][0]["result"] == "FAIL"),
        (("--mix", "1:2"), "sticks", "sticks", lambda s: s["channels"][0]["coupled"] == [2]),
    ],
    ids=["stuck-switch", "swapped-sticks", "short-stick", "jittering-stick", "wrong-echo", "mix"],
)
def test_a_faulty_board_fails_the_right_step_with_its_evidence(
    bench, tmp_path: Path, defect: tuple[str, ...], steps: str, failed: str, evidence: Any
) -> None:
    board = bench(*defect)
    outcome = run_preflight(board, tmp_path / "reports", "--steps", steps, "--timeout", "2")
    assert outcome.code == 1
    assert f"fap-console: pre-flight FAILED: {failed}" in outcome.err
    assert outcome.out.splitlines()[-1].startswith("report: ")
    report = report_of(outcome)
    assert step(report, failed)["result"] == "FAIL"
    assert evidence(step(report, failed)), step(report, failed)
    md = (outcome.report_dir / "report.md").read_text()
    assert f"## {failed}: FAIL" in md


def test_only_the_failed_channels_fail(bench, tmp_path: Path) -> None:
    board = bench("--swap", "1:2")
    outcome = run_preflight(board, tmp_path / "r", "--steps", "sticks")
    channels = step(report_of(outcome), "sticks")["channels"]
    assert [c["result"] for c in channels] == ["FAIL", "FAIL", "PASS", "PASS"]
    assert "stick 1 moved channel 2: wiring swapped?" in channels[0]["problems"]


@pytest.mark.parametrize(
    ("cue", "sig", "code", "why"),
    [
        ("switch to MANUAL", signal.SIGINT, 130, "Ctrl-C"),
        ("Servo 3 (throttle) has failsafe 0", signal.SIGINT, 130, "Ctrl-C"),
        ("Move stick 2", signal.SIGTERM, 143, "SIGTERM"),
    ],
)
def test_ctrl_c_mid_step_ends_at_the_failsafe_with_a_partial_report(
    bench, tmp_path: Path, cue: str, sig: signal.Signals, code: int, why: str
) -> None:
    board = bench()

    def on_cue(name: str, match: re.Match[str], proc: subprocess.Popen[bytes]) -> bool:
        line = match.string[match.string.rfind("\n", 0, match.start()) + 1 : match.end()]
        if cue in line:
            proc.send_signal(sig)
            return True
        return False

    outcome = run_preflight(board, tmp_path / "reports", on_cue=on_cue)
    assert outcome.code == code
    assert ("fap-console: interrupted" if code == 130 else "stopped by SIGTERM") in outcome.err
    assert outcome.out.splitlines()[-1].startswith("report: ")
    report = report_of(outcome)
    assert report["complete"] is False and report["interrupted"] == why
    interrupted = [s for s in report["steps"] if s.get("interrupted") == why]
    assert len(interrupted) == 1 and interrupted[0]["result"] == "SKIPPED"
    if sig == signal.SIGTERM:
        # Mid-stick in MANUAL: the safety pilot has the servos, and the STOP says so.
        assert "refused by the safety pilot" in report["failsafe"]
        return
    assert report["failsafe"] == "STOP: failsafe confirmed by the board"
    # The board's own values are the failsafe values (it held 0,0,0,0 from power-up).
    assert board.status()["commanded"] == FAILSAFE
    assert board.status()["mode"] == "auto"


def test_the_end_of_input_stops_the_run_at_the_failsafe(bench, tmp_path: Path) -> None:
    board = bench()

    def on_cue(name: str, match: re.Match[str], proc: subprocess.Popen[bytes]) -> bool:
        if name == "enter":
            assert proc.stdin is not None
            proc.stdin.close()
            return True
        return False

    outcome = run_preflight(board, tmp_path / "reports", on_cue=on_cue)
    assert outcome.code == 1
    assert "fap-console: pre-flight stopped: no answer: the input ended" in outcome.err
    report = report_of(outcome)
    assert step(report, "link")["result"] == "PASS"
    assert report["interrupted"] == "no answer: the input ended"
    assert board.status()["commanded"] == FAILSAFE


def _servo_writes(capture: Path) -> list[SetServo]:
    decoder = RequestDecoder()
    frames = []
    for record in read_capture(capture):
        if record.dir == "tx":
            frames += [f for f in decoder.feed(record.data) if isinstance(f, SetServo)]
    return frames


def test_no_servo_moves_without_a_yes(bench, tmp_path: Path) -> None:
    """Arming answered n: every servo command but the closing STOP re-sends a held value."""
    board = bench()

    def on_cue(name: str, match: re.Match[str], proc: subprocess.Popen[bytes]) -> bool:
        if name == "yn" and "Arm?" in match.string[match.string.rfind("\n", 0, match.start()) :]:
            assert proc.stdin is not None
            proc.stdin.write(b"n\n")
            proc.stdin.flush()
            return True
        return False

    outcome = run_preflight(board, tmp_path / "reports", on_cue=on_cue)
    report = report_of(outcome)
    assert step(report, "servos")["result"] == "SKIPPED"
    assert step(report, "servos")["summary"] == "not armed: the person said no"
    writes = _servo_writes(outcome.report_dir / "capture.jsonl")
    stop = writes[-4:]  # the failsafe step's STOP
    assert [(w.servo, w.value) for w in stop] == [(1, 128), (2, 128), (3, 0), (4, 128)]
    assert writes[:-4] and all(w.value == 0 for w in writes[:-4])  # the power-up values held


def test_bad_steps_and_an_unwritable_report_folder_are_one_line(tmp_path: Path, capsys) -> None:
    assert main(["preflight", "--port", "fapemu://", "--steps", "link,wings"]) == 2
    assert capsys.readouterr().err == "fap-console: --steps: unknown step 'wings'\n"
    blocker = tmp_path / "file"
    blocker.write_text("")
    assert main(["preflight", "--port", "fapemu://", "--report", str(blocker / "x")]) == 1
    err = capsys.readouterr().err
    assert err.startswith("fap-console: cannot write pre-flight reports in ")
    assert err.count("\n") == 1


def test_drifting_sticks_left_where_they_stop_fail_and_the_throttle_is_suggested_0(
    tmp_path: Path,
) -> None:
    """Issue 20's first contact: the default pty emulator (drifting sticks), `stick N sweep` for
    each. The sticks rest where the drift left them: the sprung ones off their centre, the
    throttle open. That FAILs, saying why, and the throttle's failsafe stays 0."""
    board = Emulator(tmp_path / "drifting")
    try:
        outcome = run_preflight(board, tmp_path / "r", "--steps", "sticks")
    finally:
        board.stop()
    sticks = step(report_of(outcome), "sticks")
    assert outcome.code == 1 and sticks["result"] == "FAIL"
    channels = sticks["channels"]
    assert [c["kind"] for c in channels] == ["centring", "centring", "motor", "centring"]
    for c in channels:
        assert c["coupled"] == [], c  # the drift is noise, not wiring
        off = abs(c["centre"] - (c["min"] + c["max"]) / 2)
        centred = off <= 0.1 * (c["max"] - c["min"])
        if c["kind"] == "centring":
            assert any("does not centre" in p for p in c["problems"]) == (not centred), c
    throttle = channels[2]
    closed = throttle["centre"] - throttle["min"] <= 0.1 * (throttle["max"] - throttle["min"])
    assert any("not at its low end" in p for p in throttle["problems"]) == (not closed)
    assert throttle["suggested_failsafe"] == 0
    suggested = report_of(outcome)["suggested_config"]
    assert "[servo.3]\nfailsafe = 0  # throttle: stick " in suggested


def test_the_emulator_is_the_persons_hands(tmp_path: Path) -> None:
    board = Emulator(tmp_path / "b", "--rc", "128,128,0,128")
    try:
        assert board.control("stick 2 200") == "stick 2 200"
        assert board.status()["sticks"] == "128,200,0,128"
        board.control("stick 2 sweep")
        assert board.control("status").split()[0] == "status"
    finally:
        board.stop()


def test_a_silent_board_fails_the_link_step_and_says_the_failsafe_was_not_confirmed(
    tmp_path: Path, capsys, monkeypatch
) -> None:
    monkeypatch.setattr("sys.stdin", io.StringIO("n\n"))  # "Repeat this step? [y/n]"
    code = main(
        ["preflight", "--port", "fapemu://?baud=0&drop=all", "--steps", "link", "--report",
         str(tmp_path), "--no-record"]
    )  # fmt: skip
    out, err = capsys.readouterr()
    assert code == 1
    assert "fap-console: pre-flight FAILED: link" in err
    assert out.splitlines()[-1].startswith("report: ")
    report = json.loads(Path(out.splitlines()[-1][8:]).with_name("report.json").read_text())
    link = step(report, "link")
    assert link["result"] == "FAIL" and link["summary"].startswith("the board stopped answering")
    assert "NOT confirmed" in report["failsafe"]
    markdown = Path(out.splitlines()[-1][8:]).read_text()
    assert "- capture: none, so no plot (the run was not recorded)" in markdown


def test_keys_typed_ahead_at_a_terminal_answer_no_question(bench, tmp_path: Path) -> None:
    """A `y` typed before the arming question is asked must not arm: at a terminal, what is
    typed ahead is flushed before each question (a script on a pipe still answers ahead)."""
    import os
    import time

    board = bench()
    master, slave = os.openpty()
    os.write(master, b"y\ny\n")  # typed ahead, before the console asks anything
    proc = subprocess.Popen(
        [str(BIN / "fap-console"), "preflight", "--port", str(board.path), "--report",
         str(tmp_path / "r"), "--steps", "servos", "--hold", "0.02", "--no-record"],
        stdin=slave, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
    )  # fmt: skip
    os.close(slave)
    try:
        assert proc.stderr is not None
        err = b""
        deadline = time.monotonic() + 30
        while b"Arm?" not in err:
            assert time.monotonic() < deadline, err
            err += os.read(proc.stderr.fileno(), 4096)
        os.write(master, b"n\n")  # the answer, typed after the question
        out, rest = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
        os.close(master)
    last = out.decode().splitlines()[-1]
    report = json.loads(Path(last.removeprefix("report: ")).with_name("report.json").read_text())
    assert step(report, "servos")["summary"] == "not armed: the person said no"
