"""A console in a subprocess: failsafe on SIGTERM and SIGHUP, capture complete after kill -9."""

from __future__ import annotations

import signal
import subprocess
import sys
from pathlib import Path

import pytest

from fap_console.capture.records import parse_record, read_capture
from fap_console.errors import CaptureError

SCRIPT = Path(__file__).with_name("armed_client.py")
FAILSAFE = (128, 128, 0, 128)


def start_console(port: str, capture: Path, *extra: str) -> subprocess.Popen[str]:
    proc = subprocess.Popen(
        [sys.executable, str(SCRIPT), port, str(capture), *extra],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    assert proc.stdout is not None
    line = proc.stdout.readline().strip()
    if line != "armed":
        proc.kill()
        _, err = proc.communicate(timeout=10)
        raise AssertionError(f"console did not arm: {line!r} {err[-500:]}")
    return proc


def tx_bytes(capture: Path) -> bytes:
    return b"".join(r.data for r in read_capture(capture) if r.dir == "tx")


@pytest.mark.pty
@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGHUP])
def test_a_signal_while_armed_sends_failsafe_before_the_port_closes(
    pty_emulator, tmp_path: Path, sig: signal.Signals
) -> None:
    emu = pty_emulator()
    capture = tmp_path / "capture.jsonl"
    proc = start_console(emu.url, capture)
    try:
        assert emu.commanded()[2] == 230
        proc.send_signal(sig)
        _, err = proc.communicate(timeout=10)
    finally:
        proc.kill()
    assert proc.returncode == 128 + sig, err
    assert "Traceback" not in err
    assert emu.commanded() == FAILSAFE  # the board itself got the failsafe
    sent = tx_bytes(capture)
    failsafe = b"".join(bytes([i, v, 0xAA]) for i, v in enumerate(FAILSAFE))
    assert sent.endswith(bytes([0x02, 230, 0xAA]) + failsafe)


def test_the_capture_is_complete_after_kill_9(tmp_path: Path, board_name: str) -> None:
    capture = tmp_path / "capture.jsonl"
    proc = start_console(f"fapemu://{board_name}?baud=0", capture, "--churn")
    try:
        assert proc.stdout is not None
        while proc.stdout.readline().strip() != "300":
            pass
        proc.kill()  # SIGKILL: no handler, no flush, no atexit
        proc.wait(10)
    finally:
        proc.kill()
    lines = capture.read_text().splitlines()
    # At most the line being written is lost or cut short.
    records = []
    for n, text in enumerate(lines, start=1):
        try:
            records.append(parse_record(text, n))
        except CaptureError:
            assert n == len(lines), f"line {n} of {len(lines)} is damaged"
    sent = b"".join(r.data for r in records if r.dir == "tx")
    received = b"".join(r.data for r in records if r.dir == "rx")
    # Every request acknowledged before the kill is in the capture, both ways.
    acked = b"".join(bytes([0x00, i % 256, 0xAA]) for i in range(300))
    assert acked in sent and acked in received
    assert all(r.t > 1e9 for r in records)  # unix seconds
