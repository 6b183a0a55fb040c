"""Local ports as a user meets them: busy devices, exclusive access, permissions, ser2net URLs."""

from __future__ import annotations

import errno
import grp
import os
import shutil
import subprocess
import sys
import tempfile
import tty
from collections.abc import Iterator
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st
from waiting import DEADLINE, wait_for

from fap_console.errors import PortError
from fap_console.link import ports
from fap_console.link.thread import open_port

pytestmark = pytest.mark.skipif(sys.platform == "win32", reason="POSIX ttys")


@pytest.fixture
def pty_pair() -> Iterator[tuple[int, str]]:
    """A real pseudo-terminal: (master fd, slave path); this process holds both ends."""
    master, slave = os.openpty()
    tty.setraw(slave)
    path = os.ttyname(slave)
    os.chmod(path, 0o666)  # so an unprivileged child may try to open it
    try:
        yield master, path
    finally:
        os.close(master)
        os.close(slave)


def _holder(path: str) -> subprocess.Popen[bytes]:
    """Another program with `path` open (as its stdin), as `screen` or a serial monitor would."""
    with open(path, "rb", buffering=0) as f:
        return subprocess.Popen(["sleep", "60"], stdin=f)


def _open_as_other_process(path: str) -> int:
    """errno of an open() of `path` by another, unprivileged process (0: it opened).

    Root may open an exclusive tty anyway, so as root the child drops to nobody.
    """
    pid = os.fork()
    if pid == 0:  # pragma: no cover - the child
        code = 0
        try:
            if os.geteuid() == 0:
                os.setgroups([])
                os.setgid(65534)
                os.setuid(65534)
            os.close(os.open(path, os.O_RDWR | os.O_NOCTTY | os.O_NONBLOCK))
        except OSError as e:
            code = e.errno or 1
        os._exit(code)
    _, status = os.waitpid(pid, 0)
    return os.waitstatus_to_exitcode(status)


@pytest.mark.pty
def test_a_port_another_program_holds_is_refused_naming_it(pty_pair) -> None:
    _, path = pty_pair
    holder = _holder(path)
    try:
        with pytest.raises(PortError) as e:
            open_port(path)
        msg = str(e.value)
        assert "\n" not in msg
        assert msg.startswith(f"port {path} is busy: already open in sleep (PID {holder.pid}); ")
        assert "--share" in msg
    finally:
        holder.kill()
        holder.wait()


@pytest.mark.pty
def test_share_opens_a_port_another_program_holds(pty_pair) -> None:
    _, path = pty_pair
    holder = _holder(path)
    try:
        port = open_port(path, share=True)
        try:
            assert port.is_open
            assert _open_as_other_process(path) == 0  # shared: not exclusive either
        finally:
            port.close()
    finally:
        holder.kill()
        holder.wait()


@pytest.mark.pty
def test_the_process_holding_a_ptys_master_is_its_board_not_a_holder(tmp_path) -> None:
    # The emulator keeps the master and a slave descriptor of its pty: it is the device.
    script = (
        "import os, sys; m, s = os.openpty(); os.chmod(os.ttyname(s), 0o666); "
        "print(os.ttyname(s), flush=True); sys.stdin.read()"
    )
    owner = subprocess.Popen(
        [sys.executable, "-c", script], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True
    )
    try:
        assert owner.stdout is not None
        path = owner.stdout.readline().strip()
        assert ports.holders(path) == []
        port = open_port(path)
        port.close()
    finally:
        owner.kill()
        owner.wait()


@pytest.mark.pty
@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="TIOCEXCL as Linux has it")
def test_while_the_console_holds_a_port_no_other_open_succeeds(pty_pair) -> None:
    _, path = pty_pair
    assert _open_as_other_process(path) == 0  # before: anyone may open it
    port = open_port(path)
    try:
        # Not only programs that flock: a plain open() is refused by the kernel.
        assert _open_as_other_process(path) == errno.EBUSY
    finally:
        port.close()
    # Closing gives exclusivity back, even though this process still holds the slave
    # (as the emulator does): the next console can open it.
    assert _open_as_other_process(path) == 0


def test_modemmanager_is_told_how_to_leave_the_device_alone() -> None:
    msg = ports.busy_message(
        "/dev/ttyACM0", [ports.Holder(812, "ModemManager")], vid_pid="2341:0043"
    )
    assert "\n" not in msg
    assert msg.startswith("port /dev/ttyACM0 is busy: already open in ModemManager (PID 812); ")
    assert 'ATTRS{idVendor}=="2341", ATTRS{idProduct}=="0043", ENV{ID_MM_DEVICE_IGNORE}="1"' in msg


# -- permission denied -------------------------------------------------------------------
@pytest.fixture
def by_id_dir() -> Iterator[Path]:
    """A /dev/serial/by-id stand-in anyone may look into (pytest's tmp_path is private)."""
    where = Path(tempfile.mkdtemp(prefix="by-id-"))
    where.chmod(0o755)
    try:
        yield where
    finally:
        shutil.rmtree(where)


@pytest.mark.pty
def test_permission_message_resolves_the_by_id_link_and_names_the_group(
    pty_pair, by_id_dir
) -> None:
    _, path = pty_pair
    link = by_id_dir / "usb-FTDI_FT232R_USB_UART_A9XYZ-if00-port0"
    link.symlink_to(path)
    if os.geteuid() == 0:
        os.chown(path, 0, grp.getgrnam("uucp").gr_gid)  # Arch's group for serial ports
        os.chmod(path, 0o660)
        assert ports.permission_message(str(link)) == (
            f"permission denied on {link} (-> {path}): it belongs to group uucp; add yourself "
            "to it (sudo usermod -aG uucp $USER, then log out and in again)"
        )
    else:
        # A user can only give a file to a group of their own: then joining is not the fix.
        group = grp.getgrgid(os.getegid()).gr_name
        os.chown(path, -1, os.getegid())
        os.chmod(path, 0o660)
        assert ports.permission_message(str(link)) == (
            f"permission denied on {link} (-> {path}): you are in its group {group} already, "
            f"yet {path} is crw-rw----; check who may open it (ls -l {path})"
        )


# -- ser2net's RFC 2217 ---------------------------------------------------------------------
@pytest.mark.parametrize(
    ("url", "expected"),
    [
        ("rfc2217://h:2000", "rfc2217://h:2000?ign_set_control"),
        ("rfc2217://h:2000?", "rfc2217://h:2000?ign_set_control"),
        ("rfc2217://h:2000?timeout=5", "rfc2217://h:2000?timeout=5&ign_set_control"),
        ("rfc2217://h:2000?ign_set_control", "rfc2217://h:2000?ign_set_control"),
        ("RFC2217://h:2000?logging=debug&ign_set_control", None),
        ("socket://h:2000", None),
        ("/dev/ttyUSB0", None),
    ],
)
def test_rfc2217_urls_get_ign_set_control_unless_they_set_it(url: str, expected) -> None:
    assert ports.rfc2217_url(url) == (url if expected is None else expected)


@given(st.lists(st.sampled_from(["timeout=3", "logging=debug", "poll_modem", "ign_set_control"])))
def test_rfc2217_url_has_the_option_once_and_keeps_every_other(options: list[str]) -> None:
    url = "rfc2217://127.0.0.1:2217" + ("?" + "&".join(options) if options else "")
    fixed = ports.rfc2217_url(url)
    query = fixed.partition("?")[2].split("&")
    assert "ign_set_control" in query
    assert query.count("ign_set_control") == max(1, options.count("ign_set_control"))
    assert [o for o in query if o != "ign_set_control"] == [
        o for o in options if o != "ign_set_control"
    ]
    assert ports.rfc2217_url(fixed) == fixed


# -- listing --------------------------------------------------------------------------------
def test_by_id_names_and_the_latency_timer_come_from_the_filesystem(tmp_path, pty_pair) -> None:
    _, path = pty_pair
    by_id = tmp_path / "by-id"
    by_id.mkdir()
    (by_id / "usb-FTDI_FT232R_A9XYZ-if00-port0").symlink_to(path)
    assert ports.by_id_names(str(by_id)) == {
        path: [str(by_id / "usb-FTDI_FT232R_A9XYZ-if00-port0")]
    }
    assert ports.by_id_names(str(tmp_path / "none")) == {}
    sysfs = tmp_path / "usb-serial"
    (sysfs / "ttyUSB3").mkdir(parents=True)
    (sysfs / "ttyUSB3" / "latency_timer").write_text("16\n")
    assert ports.latency_timer("/dev/ttyUSB3", str(sysfs)) == 16
    assert ports.latency_timer("/dev/ttyACM0", str(sysfs)) is None


@pytest.mark.pty
def test_share_reaches_the_port_through_the_client(pty_pair) -> None:
    """--share is an explicit BoardClient option (no process-wide flag): a client without it
    says the port is busy, one with it opens the port another program holds."""
    from fap_console.client import BoardClient
    from fap_console.state import LinkState

    _, path = pty_pair
    holder = _holder(path)
    clients = [BoardClient(path, record=False, reconnect=False, share=s) for s in (False, True)]
    try:
        for c in clients:
            c.start()
        refused, shared = clients
        snap = refused.wait_for(lambda s: s.link is LinkState.DISCONNECTED, DEADLINE)
        assert "is busy" in snap.link_detail
        shared.wait_for(lambda s: s.link is not LinkState.CONNECTING, DEADLINE)
        opened = (LinkState.CONNECTED, LinkState.NO_RESPONSE, LinkState.WAITING)
        assert shared.snapshot().link in opened  # nothing answers on the pty: it may wait
    finally:
        for c in clients:
            c.close()
        holder.kill()
        holder.wait()


def test_a_link_made_before_the_pty_it_names_is_refused_as_its_emulator_gone(
    pty_pair, tmp_path
) -> None:
    """A killed emulator leaves its link; its pty's number goes to the next program that
    makes one (an SSH login's terminal, another test's board). Opening the link then would
    write servo frames into that terminal: a link older than its pty is refused in one
    line, and a link made after its pty, as a running emulator makes it, opens, as does
    one made just before its pty's last change (socat sets a pty's mode after its link)."""
    _, slave = pty_pair
    link = tmp_path / "board"
    link.symlink_to(slave)
    assert ports.stale_link(str(link)) is None
    port = open_port(str(link), share=True)
    port.close()
    pty_made = os.stat(slave).st_ctime_ns
    # socat's `perm=` chmods the pty just after making its link: still its link.
    settling = pty_made - int(ports.LINK_SETTLES_S * 1e9)
    os.utime(link, ns=(settling, settling), follow_symlinks=False)
    assert ports.stale_link(str(link)) is None
    # An emulator that ran a few seconds, killed, its number taken since.
    before = pty_made - 5 * 10**9
    os.utime(link, ns=(before, before), follow_symlinks=False)
    line = ports.stale_link(str(link))
    assert line == (
        f"{link} points to {slave}, a pseudo-terminal made after the link: the emulator "
        "that made it is gone (start it again)"
    )
    with pytest.raises(PortError) as refused:
        open_port(str(link))
    assert str(refused.value) == line
    assert ports.stale_link(slave) is None  # the device itself: no link to be stale


def test_a_fap_emulator_s_link_whose_emulator_is_gone_is_refused_by_its_lock(
    pty_pair, tmp_path
) -> None:
    """`fap-emulator --pty PATH` writes its pid in PATH.lock, then makes the link: a link
    whose emulator is dead (exited, or killed and not yet waited for, a zombie) is refused
    with that pid, however new the link is; a live one's opens, and so does a link made
    there since by another program beside the lock a killed emulator left."""
    _, slave = pty_pair
    link = tmp_path / "board"
    link.symlink_to(slave)
    made = os.lstat(link).st_mtime_ns
    lock = tmp_path / "board.lock"

    def locked_by(pid: int | str, before_link: float = 0.001) -> None:
        lock.write_text(f"{pid}\n")
        written = made - int(before_link * 1e9)
        os.utime(lock, ns=(written, written))

    locked_by(os.getpid())
    assert ports.stale_link(str(link)) is None
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    gone = subprocess.Popen([sys.executable, "-c", "pass"])
    try:
        wait_for(lambda: proc_state(gone.pid) == "Z", "a zombie")
        for pid in (gone.pid, dead.pid):
            locked_by(pid)
            line = ports.stale_link(str(link))
            assert line == (f"{link}: its fap-emulator is gone (pid {pid}): start it again")
            with pytest.raises(PortError) as refused:
                open_port(str(link))
            assert str(refused.value) == line
    finally:
        gone.wait()
    locked_by(dead.pid, before_link=5)  # socat's link at the path since: the clocks decide
    assert ports.stale_link(str(link)) is None
    locked_by("")  # an emulator between its lock and its pid: the clocks decide
    assert ports.stale_link(str(link)) is None


@pytest.mark.pty
def test_the_link_of_an_emulator_killed_with_sigkill_is_refused(tmp_path) -> None:
    link = tmp_path / "board"
    emu = subprocess.Popen(
        [sys.executable, "-m", "emulator", "--pty", str(link), "--baud", "0"],
        stdin=subprocess.DEVNULL,
        stdout=subprocess.DEVNULL,
    )
    try:
        lock = tmp_path / "board.lock"
        wait_for(lambda: link.exists() and lock.read_text() != "", "the emulator's link")
        open_port(str(link), share=True).close()
    finally:
        emu.kill()
        emu.wait()
    with pytest.raises(PortError) as refused:
        open_port(str(link))
    assert str(refused.value) == (
        f"{link}: its fap-emulator is gone (pid {emu.pid}): start it again"
    )


def proc_state(pid: int) -> str:
    return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
