"""`fap-emulator --pty PATH` in a subprocess, reached through a real pseudo-terminal."""

from __future__ import annotations

import fcntl
import os
import signal
import termios
import time
from collections.abc import Callable
from pathlib import Path

import pytest
import serial
from board_answers import FD, FF, check_manual_answers, exchange
from emulator_procs import EmulatorProcess

from fap_console.protocol import FastRead, FastWrite, ReadIn, SetServo

pytestmark = pytest.mark.pty


Start = Callable[..., EmulatorProcess]


def serve_pty(start: Start, path: Path, *options: str, module: bool = False) -> EmulatorProcess:
    emu = start("--pty", str(path), *options, module=module)
    device = emu.line()
    assert device.startswith("/dev/") and os.path.realpath(path) == device
    # A person who started it by hand is told what to run next (stdout stays the device).
    assert f"connect with: fap-console --port {path} " in emu.err_line()
    return emu


def test_raw_pyserial_script_gets_the_specs_answers(start_emulator: Start, tmp_path: Path) -> None:
    """Issue 2's "done when": plain bytes in, the spec's answers out, byte for byte."""
    link = tmp_path / "board"
    serve_pty(start_emulator, link)
    port = serial.Serial(str(link), 9600, timeout=2)
    script = [
        (b"\x00\x3a\xaa", b"\x00\x3a\xaa"),  # servo 1 to 0x3A (33.6 deg over 20-80): echoed
        (b"\x01\xff\xaa", b"\x01\xff\xaa"),
        (b"\x02\x00\xaa", b"\x02\x00\xaa"),
        (b"\x03\x80\xaa", b"\x03\x80\xaa"),
        (b"\x04\x00\xaa", b"\x04\x3a\xaa"),  # read in servo 1: what the autopilot commanded
        (b"\x04\x03\xaa", b"\x04\x80\xaa"),
        (b"\x05\x10\x20\x30\xaa", b"\x05\x10\x20\x30\xaa"),  # fast write: echoed
        (b"\x06\x00\x00\x00\xaa", b"\x06\x10\x20\x30\xaa"),  # fast read
        (b"\x04\x04\xaa", b"\xff\xff\xaa"),  # read index out of range: general error
        (b"\x42\x00\xaa", b"\xff\xff\xaa"),  # unknown command: general error
        (b"\x00\x3a\x00", b"\xff\xfd\xaa"),  # wrong checksum byte: checksum error
        (b"\x01\x01\xaa", b"\x01\x01\xaa"),  # and the board is still in step
    ]
    for request, answer in script:
        assert exchange(port, request, len(answer)) == answer, request.hex(" ")
    port.timeout = 0.1
    assert port.read(1) == b"", "nothing extra on the line"
    port.close()


def test_every_command_in_both_modes_with_mode_switched_from_stdin(
    start_emulator: Start, tmp_path: Path
) -> None:
    link = tmp_path / "board"
    emu = serve_pty(start_emulator, link, "--rc", "11,22,33,44")
    with serial.Serial(str(link), 9600, timeout=2) as p:
        for servo in range(1, 5):
            assert (
                exchange(p, SetServo(servo, servo).encode(), 3) == SetServo(servo, servo).encode()
            )
        assert exchange(p, FastWrite((7, 8, 9)).encode(), 5) == FastWrite((7, 8, 9)).encode()
        for index, value in enumerate((7, 8, 9, 4)):
            assert exchange(p, ReadIn(index).encode(), 3) == bytes([0x04, value, 0xAA])
        assert exchange(p, FastRead().encode(), 5) == bytes([0x06, 7, 8, 9, 0xAA])

        assert emu.control("mode manual") == "mode manual"
        check_manual_answers(p)
        assert exchange(p, bytes([0x04, 0x05, 0xAA]), 3) == FF
        assert exchange(p, bytes([0x99, 0x00, 0xAA]), 3) == FF
        assert exchange(p, bytes([0x06, 0, 0, 0, 0x00]), 3) == FD
        assert emu.control("rc 1,2,3,4") == "rc 1,2,3,4"
        assert exchange(p, ReadIn(3).encode(), 3) == bytes([0x04, 4, 0xAA])

        assert emu.control("mode auto") == "mode auto"
        # The refused commands changed nothing.
        assert exchange(p, FastRead().encode(), 5) == bytes([0x06, 7, 8, 9, 0xAA])
        assert exchange(p, bytes([0x04, 0x05, 0xAA]), 3) == FF
        assert exchange(p, bytes([0x05, 1, 2, 3, 0x00]), 3) == FD
        status = emu.control("status")
        assert status.startswith("status mode=auto outputs=7,8,9,4")


def test_exchange_is_paced_like_a_9600_baud_cable(start_emulator: Start, tmp_path: Path) -> None:
    link = tmp_path / "board"
    serve_pty(start_emulator, link)
    expected = 6 * 10 / 9600 + 0.0003
    with serial.Serial(str(link), 9600, timeout=2) as p:
        times = []
        for i in range(10):
            t0 = time.perf_counter()
            assert exchange(p, SetServo(1, i).encode(), 3) == SetServo(1, i).encode()
            times.append(time.perf_counter() - t0)
    # Never early; a loaded machine only adds (how close it comes is the model's test).
    assert min(times) >= expected * 0.9, times


def test_console_closing_and_reopening_finds_the_same_board(
    start_emulator: Start, tmp_path: Path
) -> None:
    link = tmp_path / "board"
    serve_pty(start_emulator, link, "--baud", "0")
    with serial.Serial(str(link), timeout=2) as p:
        assert exchange(p, SetServo(2, 0x55).encode(), 3) == SetServo(2, 0x55).encode()
    with serial.Serial(str(link), timeout=2) as p:
        assert exchange(p, ReadIn(1).encode(), 3) == bytes([0x04, 0x55, 0xAA])


def test_faults_from_the_command_line_and_stdin(start_emulator: Start, tmp_path: Path) -> None:
    link = tmp_path / "board"
    emu = serve_pty(start_emulator, link, "--baud", "0", "--drop", "all")
    with serial.Serial(str(link), timeout=0.2) as p:
        assert exchange(p, SetServo(1, 1).encode(), 3) == b""
        assert emu.control("fault drop off") == "fault drop off"
        assert emu.control("fault garbage 2") == "fault garbage 2"
        p.timeout = 2
        assert exchange(p, SetServo(1, 1).encode(), 5) == b"\x3c\x99" + SetServo(1, 1).encode()
        assert emu.control("fault corrupt 1") == "fault corrupt 1"
        assert exchange(p, SetServo(1, 1).encode(), 5) == b"\x3c\x99\x00\x01\x55"
        assert emu.control("fault clear") == "fault clear"
        assert exchange(p, SetServo(1, 1).encode(), 3) == SetServo(1, 1).encode()


def test_bad_control_lines_get_one_line_errors_and_serving_goes_on(
    start_emulator: Start, tmp_path: Path
) -> None:
    link = tmp_path / "board"
    emu = serve_pty(start_emulator, link, "--baud", "0")
    for line, says in [
        ("launch", "unknown command"),
        ("mode sideways", "mode"),
        ("rc 1,2", "rc"),
        ("fault drop lots", "drop"),
        ("fault melt 1", "unknown fault"),
    ]:
        emu.send(line)
        error = emu.err_line()
        assert error.startswith("error: ") and says in error
    with serial.Serial(str(link), timeout=2) as p:
        assert exchange(p, FastRead().encode(), 5) == bytes([0x06, 0, 0, 0, 0xAA])
    assert emu.control("mode manual") == "mode manual"


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_a_signal_removes_the_symlink_and_exits_0(
    start_emulator: Start, tmp_path: Path, sig: signal.Signals
) -> None:
    link = tmp_path / "board"
    emu = serve_pty(start_emulator, link)
    emu.proc.send_signal(sig)
    assert emu.wait() == 0
    assert not os.path.lexists(link)


def test_eof_on_stdin_keeps_serving_and_quit_stops(start_emulator: Start, tmp_path: Path) -> None:
    link = tmp_path / "board"
    emu = serve_pty(start_emulator, link, "--baud", "0")
    emu.proc.stdin.close()
    with serial.Serial(str(link), timeout=2) as p:
        assert exchange(p, SetServo(4, 4).encode(), 3) == SetServo(4, 4).encode()
    assert emu.proc.poll() is None
    emu.proc.terminate()
    assert emu.wait() == 0

    emu = serve_pty(start_emulator, link, module=True)  # python -m emulator, and a stale-free path
    assert emu.control("quit") == "quit"
    assert emu.wait() == 0
    assert not os.path.lexists(link)


def test_a_stale_symlink_is_replaced_and_other_files_are_left_alone(
    start_emulator: Start, tmp_path: Path
) -> None:
    link = tmp_path / "board"
    link.symlink_to("/dev/pts/nonexistent")
    emu = serve_pty(start_emulator, link)
    emu.proc.terminate()
    assert emu.wait() == 0

    precious = tmp_path / "notes.txt"
    precious.write_text("keep me")
    emu = start_emulator("--pty", str(precious))
    assert emu.wait() == 1
    error = emu.err_line()
    assert "notes.txt" in error and "not a symlink" in error
    assert precious.read_text() == "keep me"
    assert not (tmp_path / "notes.txt.lock").exists()


def test_a_second_emulator_on_a_live_link_is_refused_and_the_first_keeps_serving(
    start_emulator: Start, tmp_path: Path
) -> None:
    link = tmp_path / "board"
    first = serve_pty(start_emulator, link, "--baud", "0")
    device = os.readlink(link)
    second = start_emulator("--pty", str(link), "--baud", "0")
    assert second.wait() == 1
    error = second.err_line()
    assert error.startswith("fap-emulator: cannot serve on ") and str(link) in error
    assert f"pid {first.proc.pid}" in error
    assert second.proc.stdout.read() == b""
    assert os.readlink(link) == device
    with serial.Serial(str(link), timeout=2) as p:
        assert exchange(p, SetServo(1, 7).encode(), 3) == SetServo(1, 7).encode()
    first.proc.terminate()
    assert first.wait() == 0
    assert not os.path.lexists(link)
    assert not os.path.lexists(f"{link}.lock")


def test_a_link_left_by_a_killed_emulator_is_taken_over(
    start_emulator: Start, tmp_path: Path
) -> None:
    link = tmp_path / "board"
    dead = serve_pty(start_emulator, link, "--baud", "0")
    dead.proc.kill()
    dead.wait()
    assert os.path.lexists(link)  # kill -9 leaves the link (and its lock file) behind
    emu = serve_pty(start_emulator, link, "--baud", "0")
    with serial.Serial(str(link), timeout=2) as p:
        assert exchange(p, ReadIn(0).encode(), 3) == bytes([0x04, 0, 0xAA])
    emu.proc.terminate()
    assert emu.wait() == 0
    assert not os.path.lexists(link)


def test_exit_leaves_a_link_that_no_longer_points_at_its_pty(
    start_emulator: Start, tmp_path: Path
) -> None:
    link = tmp_path / "board"
    emu = serve_pty(start_emulator, link)
    os.unlink(link)
    link.symlink_to("/dev/null")  # someone re-pointed the link while it served
    emu.proc.terminate()
    assert emu.wait() == 0
    assert os.readlink(link) == "/dev/null"


def status_field(emu: EmulatorProcess, name: str) -> str:
    status = emu.control("status")
    fields = dict(w.split("=", 1) for w in status.split()[1:])
    return fields[name]


def test_status_says_whether_a_client_has_the_device_open(
    start_emulator: Start, tmp_path: Path
) -> None:
    link = tmp_path / "board"
    emu = serve_pty(start_emulator, link, "--baud", "0")
    assert status_field(emu, "client") == "no"
    with serial.Serial(str(link), timeout=2) as p:
        assert status_field(emu, "client") == "yes"
        # Asking does not disturb the open port: it is still in step and raw.
        assert exchange(p, SetServo(2, 0x0A).encode(), 3) == SetServo(2, 0x0A).encode()
        assert exchange(p, bytes([0x04, 0x01, 0x0A]), 3) == FD  # 0x0A is no newline here
        assert status_field(emu, "client") == "yes"
    assert status_field(emu, "client") == "no"
    with serial.Serial(str(link), timeout=2) as p:
        assert exchange(p, ReadIn(1).encode(), 3) == bytes([0x04, 0x0A, 0xAA])
        assert status_field(emu, "client") == "yes"
    assert status_field(emu, "client") == "no"


def test_ranges_from_the_command_line_show_in_status(start_emulator: Start, tmp_path: Path) -> None:
    link = tmp_path / "board"
    emu = serve_pty(start_emulator, link, "--baud", "0", "--ranges", "20:80,20:80,0:90,20:80")
    with serial.Serial(str(link), timeout=2) as p:
        assert (
            exchange(p, FastWrite((0x3A, 0, 255)).encode(), 5) == FastWrite((0x3A, 0, 255)).encode()
        )
    assert status_field(emu, "angles") == "33.65,20,90,20"


def test_status_on_an_exclusive_device_drops_the_client_field_and_keeps_serving(
    start_emulator: Start, tmp_path: Path
) -> None:
    """TIOCEXCL would make the probe's reopen fail (EBUSY for non-root): do not probe."""
    link = tmp_path / "board"
    emu = serve_pty(start_emulator, link, "--baud", "0")
    with serial.Serial(str(link), timeout=2) as p:
        fcntl.ioctl(p.fd, termios.TIOCEXCL)
        status = emu.control("status")
        assert status.startswith("status mode=auto") and "client=" not in status
        assert exchange(p, ReadIn(0).encode(), 3) == bytes([0x04, 0, 0xAA])
        fcntl.ioctl(p.fd, termios.TIOCNXCL)
        assert status_field(emu, "client") == "yes"
