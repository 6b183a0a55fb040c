"""The link: one-line open errors, and disconnect/reconnect on fapemu:// and a real pty."""

from __future__ import annotations

import errno
import os
import shutil
import subprocess
import sys
import tempfile
import termios
import textwrap
import tty
from pathlib import Path

import pytest
import serial
from benches import connected
from waiting import DEADLINE

from fap_console.errors import PortError
from fap_console.events import LinkChanged
from fap_console.link import loss_detail, open_port
from fap_console.protocol import ServoEcho, SetServo
from fap_console.state import ArmState, ErrorKind, LinkState


def one_line(e: pytest.ExceptionInfo[BaseException]) -> str:
    msg = str(e.value)
    assert "\n" not in msg and "Traceback" not in msg
    return msg


def test_no_such_port_lists_the_ports_that_exist(tmp_path) -> None:
    with pytest.raises(PortError) as e:
        open_port(str(tmp_path / "ttyUSB9"))
    msg = one_line(e)
    assert msg.startswith(f"no such port {tmp_path / 'ttyUSB9'}; ")
    assert "ports that exist:" in msg or "no serial ports found" in msg


@pytest.mark.parametrize(
    "url, says",
    [
        ("nosuch://x", "bad port URL nosuch://x: unknown scheme 'nosuch'"),
        ("socket://no-port-here", "bad port URL socket://no-port-here"),
        ("fapemu://?baud=fast", "bad port URL fapemu://?baud=fast"),
        ("", "no port given"),
    ],
)
def test_bad_urls(url: str, says: str) -> None:
    with pytest.raises(PortError) as e:
        open_port(url)
    assert one_line(e).startswith(says)


def test_a_port_another_console_holds_is_busy() -> None:
    master, slave = os.openpty()
    try:
        tty.setraw(slave)
        path = os.ttyname(slave)
        first = open_port(path)
        try:
            with pytest.raises(PortError) as e:
                open_port(path)
            assert one_line(e).startswith(f"port {path} is busy")
        finally:
            first.close()
    finally:
        os.close(master)
        os.close(slave)


def test_permission_denied_names_the_devices_group_and_the_fix(tmp_path) -> None:
    import grp

    master, slave = os.openpty()
    path = os.ttyname(slave)
    # A device as udev makes a serial adapter: crw-rw---- root GROUP (uucp: as on Arch).
    group = grp.getgrnam("uucp") if os.geteuid() == 0 else None
    if group is not None:
        os.chown(path, 0, group.gr_gid)
        os.chmod(path, 0o660)
    else:
        os.chmod(path, 0)
    # As /dev/serial/by-id/..., in a directory anyone may look into (tmp_path is root's own).
    by_id = Path(tempfile.mkdtemp(prefix="by-id-"))
    by_id.chmod(0o755)
    link = by_id / "usb-FTDI_FT232R_A9XYZ-if00-port0"
    link.symlink_to(path)
    script = textwrap.dedent(
        f"""
        from fap_console.errors import PortError
        from fap_console.link import loss_detail, open_port
        try:
            open_port({str(link)!r})
        except PortError as e:
            print(e)
        """
    )
    try:
        if os.geteuid() != 0:
            with pytest.raises(PortError) as e:
                open_port(str(link))
            msg = one_line(e)
            assert msg.startswith(f"permission denied on {link} (-> {path}): ")
        else:
            # Root opens anything: ask as an unprivileged user instead.
            out = _run_unprivileged(script, tmp_path)
            msg = out.stdout.strip()
            assert msg == (
                f"permission denied on {link} (-> {path}): it belongs to group uucp; add "
                "yourself to it (sudo usermod -aG uucp $USER, then log out and in again)"
            )
    finally:
        os.close(master)
        os.close(slave)
        shutil.rmtree(by_id)


def _run_unprivileged(script: str, cwd) -> subprocess.CompletedProcess[str]:
    """Run `script` as nobody (uid 65534), or skip saying why that is not possible here."""
    import serial

    site = os.path.dirname(os.path.dirname(serial.__file__))
    repo = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    env = {"PYTHONPATH": os.pathsep.join([repo, site]), "PATH": "/usr/bin:/bin"}
    why = ""
    # The venv's interpreter may live under /root; a system one of the same version will do.
    for python in (sys.executable, f"/usr/bin/python{sys.version_info[0]}.{sys.version_info[1]}"):
        try:
            out = subprocess.run(
                [python, "-c", script],
                capture_output=True,
                text=True,
                timeout=30,
                user=65534,
                group=65534,
                extra_groups=[],
                cwd=cwd,
                env=env,
            )
        except (OSError, subprocess.SubprocessError) as err:
            why = str(err)
            continue
        if out.returncode == 0 and out.stdout:
            return out
        why = out.stderr.strip()[-200:]
    pytest.skip(f"running as root and cannot run python as an unprivileged user: {why}")


def test_fapemu_unplug_and_replug(fapemu, make_client) -> None:
    bench = fapemu()
    c = make_client(bench.url)
    c.wait_for(connected, DEADLINE)
    c.arm()
    c.wait_for(lambda s: s.servos[2].acknowledged == 0, DEADLINE)
    bench.board.unplug()
    s = c.wait_for(lambda s: s.link is LinkState.DISCONNECTED, DEADLINE)
    assert s.arm is ArmState.DISARMED and "retrying" in s.link_detail
    assert s.counters.error_count(ErrorKind.DISCONNECT) == 1
    assert c.set_servo(1, 9) is False  # disarmed by the loss
    bench.board.replug()
    s = c.wait_for(connected, DEADLINE)
    assert s.arm is ArmState.DISARMED  # a reconnect never re-arms
    assert c.request(SetServo(1, 3)) == ServoEcho(1, 3)
    _, events = c.events_since(0)
    states = [e.state for e in events if isinstance(e, LinkChanged)]
    assert states[:2] == [LinkState.CONNECTED, LinkState.DISCONNECTED]
    assert states[-1] is LinkState.CONNECTED


@pytest.mark.pty
def test_pty_killed_and_recreated_at_the_same_path(pty_emulator, make_client) -> None:
    emu = pty_emulator()
    c = make_client(emu.url)
    c.wait_for(connected, 10)
    c.arm()
    c.wait_for(lambda s: s.servos[2].acknowledged == 0, DEADLINE)
    emu.kill()  # kill -9: the pty vanishes under the open port
    # kill -9 leaves the symlink pointing at a dead /dev/pts/N, and N may be handed
    # to any other process's new pty; a real device node vanishes with its device.
    os.unlink(emu.path)
    s = c.wait_for(lambda s: s.link is LinkState.DISCONNECTED, DEADLINE)
    assert s.arm is ArmState.DISARMED
    emu.start()  # a new pty, symlinked at the same path
    s = c.wait_for(connected, 10)
    assert s.arm is ArmState.DISARMED
    assert c.request(SetServo(4, 77)) == ServoEcho(4, 77)
    assert emu.commanded()[3] == 77


def test_without_reconnect_a_lost_link_stays_down(fapemu, make_client) -> None:
    bench = fapemu()
    c = make_client(bench.url, reconnect=False)
    c.wait_for(connected, DEADLINE)
    bench.board.unplug()
    s = c.wait_for(lambda s: s.link is LinkState.DISCONNECTED, DEADLINE)
    assert "retrying" not in s.link_detail
    bench.board.replug()
    from fap_console.errors import LinkDown

    with pytest.raises(LinkDown, match=f"^board disconnected: {bench.url} "):
        c.request(SetServo(1, 1))


def test_a_directory_is_not_a_serial_port(tmp_path) -> None:
    with pytest.raises(PortError) as e:
        open_port(str(tmp_path))
    assert one_line(e) == f"could not open {tmp_path}: it is a directory, not a serial port"


def test_a_device_that_is_no_tty_is_not_a_serial_port() -> None:
    with pytest.raises(PortError) as e:
        open_port("/dev/null")
    assert one_line(e).startswith("could not open /dev/null: it is not a serial port")


READINESS = (
    "device reports readiness to read but returned no data "
    "(device disconnected or multiple access on port?)"
)


@pytest.mark.parametrize(
    "error, reason",
    [
        (
            serial.SerialException(READINESS),
            "the device returned no data: unplugged, or another program opened the port",
        ),
        (OSError(errno.EIO, "Input/output error"), "input/output error: unplugged?"),
        (
            serial.SerialException("write failed: [Errno 5] Input/output error"),
            "input/output error: unplugged?",
        ),
        (termios.error(errno.EIO, "Input/output error"), "input/output error: unplugged?"),
        (serial.SerialException("socket disconnected"), "the connection was closed"),
        (serial.SerialException("/dev/ttyUSB0 disconnected"), "the port went away"),
        (
            serial.SerialException("read failed: [Errno 9] Bad file descriptor"),
            "bad file descriptor",
        ),
    ],
)
def test_link_loss_is_one_plain_line(error: BaseException, reason: str) -> None:
    assert loss_detail("/dev/ttyUSB0", error) == f"board disconnected: /dev/ttyUSB0 ({reason})"


def test_a_request_in_flight_when_the_board_goes_says_board_disconnected(
    fapemu, make_client
) -> None:
    from fap_console.errors import LinkDown

    bench = fapemu("latency=2s")
    c = make_client(bench.url)
    c.wait_for(connected, DEADLINE)
    future = c.submit(SetServo(1, 5))
    c.wait_for(lambda s: s.counters.tx_frames == 1, DEADLINE)
    bench.board.unplug()
    with pytest.raises(LinkDown) as e:
        future.result(5)
    assert one_line(e).startswith(f"board disconnected: {bench.url} (")
    s = c.wait_for(lambda s: s.link is LinkState.DISCONNECTED, DEADLINE)
    assert s.link_detail.startswith(f"board disconnected: {bench.url} (the port went away)")
    assert bench.url not in s.link_detail.split("(", 1)[1]  # the port is named once
