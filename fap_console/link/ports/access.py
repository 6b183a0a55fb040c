"""Who may open a local device: other programs holding it, its group, exclusive access.

Linux answers through /proc and TIOCEXCL; elsewhere every function answers
with less (no holders, no exclusivity beyond pyserial's), never with an error.
"""

from __future__ import annotations

import contextlib
import functools
import os
import stat
from dataclasses import dataclass
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import serial

PROC = "/proc"


@dataclass(frozen=True)
class Holder:
    """A process that has a device open."""

    pid: int
    name: str


# How much later than its link a pty may have changed and still be the one the link was
# made for: socat with `perm=` or `user=` makes the link, then chmods and chowns the pty
# (strace: symlink, chmod, chown), which moves the pty's ctime a tick or, on a loaded
# machine, a scheduling delay past the link's. A reused number belongs to a pty made after
# the emulator that made the link died: seconds later in any session that used the board.
LINK_SETTLES_S = 1.0


def stale_link(device: str) -> str | None:
    """The one line to refuse `device` with when it is a symbolic link whose emulator is
    gone (else None): killed, nothing removed the link, and its pty's number may belong
    to another program's terminal by now, which the console would write servo frames
    into.

    A fap-emulator's link has `PATH.lock` beside it holding the emulator's pid
    (emulator/linklock.py): a dead pid is a gone emulator, whatever the clocks say. Any
    link (socat's too) to a pseudo-terminal made after it is stale: a running emulator
    makes its pty first and the link after, so a live link is never older than its pty
    by more than the pty's own setting-up (`LINK_SETTLES_S`)."""
    try:
        if not os.path.islink(device):
            return None
        real = os.path.realpath(device)
        if not real.startswith("/dev/pts/"):
            return None
        made = os.lstat(device).st_mtime_ns
        owner = _lock_owner(device, made)
        if owner is not None and not _alive(owner):
            return f"{device}: its fap-emulator is gone (pid {owner}): start it again"
        pty_changed = os.stat(real).st_ctime_ns
    except OSError:
        return None  # gone, or unreadable: opening it says why
    if pty_changed - made <= LINK_SETTLES_S * 1e9:
        return None
    return (
        f"{device} points to {real}, a pseudo-terminal made after the link: the emulator "
        "that made it is gone (start it again)"
    )


def _lock_owner(link: str, made: int) -> int | None:
    """The pid in a fap-emulator's `LINK.lock` if that emulator made the link (its pid
    written just before it made the link, at `made`, ns), else None: no lock (not an
    emulator's link), no pid yet (one being set up), or a lock left by a killed emulator
    beside a link another program made there since."""
    try:
        with open(f"{link}.lock", encoding="ascii", errors="replace") as lock:
            text = lock.read(32).strip()
            written = os.fstat(lock.fileno()).st_mtime_ns
    except OSError:
        return None
    if not text.isdigit() or int(text) <= 0:
        return None
    return int(text) if 0 <= made - written <= LINK_SETTLES_S * 1e9 else None


def _alive(pid: int, proc: str = PROC) -> bool:
    """Whether `pid` runs; a zombie (killed, its parent has not waited for it yet) does
    not: its descriptors, the pty's master among them, are closed."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        pass  # another user's process: it exists
    try:
        with open(os.path.join(proc, str(pid), "stat"), encoding="ascii") as stat:
            return stat.read().rsplit(")", 1)[1].split()[0] != "Z"
    except (OSError, IndexError):
        return True  # no /proc (macOS): it exists


def holders(device: str, proc: str = PROC) -> list[Holder]:
    """Other processes with `device` open (Linux /proc; best effort, unreadable ones skipped).

    The process that holds a pseudo-terminal's master (the emulator) is that
    device's other end, the board itself, not a competitor: it is not listed,
    whatever slave descriptors it keeps.
    """
    if not os.path.isdir(os.path.join(proc, "self", "fd")):
        return []  # no /proc (macOS, Windows): nothing to say
    real = os.path.realpath(device)
    if not _is_tty(real):
        return []  # /dev/null and friends are everyone's; only a serial line is a conflict
    base = os.path.basename(real)
    pty_index = int(base) if real.startswith("/dev/pts/") and base.isdigit() else None
    me = os.getpid()
    found = []
    try:
        pids = [int(e) for e in os.listdir(proc) if e.isdigit()]
    except OSError:
        return []
    for pid in sorted(pids):
        if pid == me:
            continue
        holds, master = _scan(proc, pid, real, pty_index)
        if holds and not master:
            found.append(Holder(pid, _process_name(proc, pid)))
    return found


def _is_tty(real: str) -> bool:
    """Whether `real` is a terminal device (a pty slave, or in sysfs's tty class)."""
    try:
        st = os.stat(real)
    except OSError:
        return False
    if not stat.S_ISCHR(st.st_mode):
        return False
    if real.startswith("/dev/pts/"):
        return True
    subsystem = f"/sys/dev/char/{os.major(st.st_rdev)}:{os.minor(st.st_rdev)}/subsystem"
    return os.path.basename(os.path.realpath(subsystem)) == "tty"


def _scan(proc: str, pid: int, real: str, pty_index: int | None) -> tuple[bool, bool]:
    """(has `real` open, holds the master of pty `pty_index`) for one process."""
    fd_dir = os.path.join(proc, str(pid), "fd")
    try:
        fds = os.listdir(fd_dir)
    except OSError:
        return False, False
    holds = master = False
    for fd in fds:
        try:
            target = os.readlink(os.path.join(fd_dir, fd))
        except OSError:
            continue
        if target == real:
            holds = True
        elif pty_index is not None and target in ("/dev/ptmx", "/dev/pts/ptmx"):
            master = master or _tty_index(proc, pid, fd) == pty_index
    return holds, master


def _tty_index(proc: str, pid: int, fd: str) -> int | None:
    try:
        with open(os.path.join(proc, str(pid), "fdinfo", fd), encoding="ascii") as f:
            for line in f:
                key, _, value = line.partition(":")
                if key == "tty-index":
                    return int(value)
    except (OSError, ValueError):
        pass
    return None


def _process_name(proc: str, pid: int) -> str:
    try:
        with open(os.path.join(proc, str(pid), "comm"), encoding="utf-8", errors="replace") as f:
            return f.read().strip() or "?"
    except OSError:
        return "?"


MODEMMANAGER = "ModemManager"


def busy_message(url: str, found: list[Holder], vid_pid: str = "") -> str:
    """One line: which programs have `url` open, and what to do about each."""
    real = os.path.realpath(url)
    shown = url if real == url else f"{url} ({real})"
    who = ", ".join(f"{h.name} (PID {h.pid})" for h in found)
    line = f"port {shown} is busy: already open in {who}; close it, or use --share"
    if any(h.name == MODEMMANAGER for h in found):
        ids = ""
        if vid_pid:
            vid, _, pid = vid_pid.partition(":")
            ids = f'ATTRS{{idVendor}}=="{vid}", ATTRS{{idProduct}}=="{pid}", '
        line += (
            "; ModemManager probes every new serial device: make it ignore this one with a "
            f'udev rule such as {ids}ENV{{ID_MM_DEVICE_IGNORE}}="1" in '
            "/etc/udev/rules.d/99-fap.rules (then: sudo udevadm control --reload)"
        )
    return line


# -- permission denied ----------------------------------------------------------------------
def permission_message(url: str) -> str:
    """One line for EACCES: the real device, its group, and how to join it."""
    real = os.path.realpath(url)
    shown = url if real == url else f"{url} (-> {real})"
    try:
        st = os.stat(real)
    except OSError:
        return f"permission denied on {shown}: check who may open it (ls -lL {url})"
    group = _group_name(st.st_gid)
    mode = stat.filemode(st.st_mode)
    if stat.S_ISCHR(st.st_mode) and st.st_mode & 0o060 == 0o060 and st.st_gid != 0:
        if st.st_gid in _session_groups():
            return (
                f"permission denied on {shown}: you are in its group {group} already, yet "
                f"{real} is {mode}; check who may open it (ls -l {real})"
            )
        if _listed_in_group(st.st_gid):
            return (
                f"permission denied on {shown}: it belongs to group {group}, which you joined "
                "after logging in; log out and in again (or run: newgrp "
                f"{group})"
            )
        return (
            f"permission denied on {shown}: it belongs to group {group}; add yourself to it "
            f"(sudo usermod -aG {group} $USER, then log out and in again)"
        )
    return (
        f"permission denied on {shown}: {real} is {mode}, group {group}; "
        f"check who may open it (ls -l {real})"
    )


def _group_name(gid: int) -> str:
    try:
        import grp
    except ImportError:  # pragma: no cover - Windows has no groups to name
        return str(gid)
    try:
        return grp.getgrgid(gid).gr_name
    except KeyError:
        return str(gid)


def _session_groups() -> set[int]:
    getgroups = getattr(os, "getgroups", None)
    if getgroups is None:  # pragma: no cover - Windows
        return set()
    with contextlib.suppress(OSError):
        return {*getgroups(), os.getegid()}
    return set()


def _listed_in_group(gid: int) -> bool:
    """Whether the group database lists this user in `gid` (as usermod -aG writes it)."""
    try:
        import grp
        import pwd
    except ImportError:  # pragma: no cover - Windows
        return False
    try:
        user = pwd.getpwuid(os.geteuid()).pw_name
        return user in grp.getgrgid(gid).gr_mem
    except (KeyError, OSError):
        return False


# -- exclusive access -------------------------------------------------------------------------
@functools.cache
def _exclusive_class() -> type[serial.Serial] | None:
    """A pyserial Serial that gives TIOCEXCL back on close, or None off POSIX.

    (Windows opens a COM port exclusively by itself.)
    """
    try:
        import fcntl
        import termios

        excl, nxcl = termios.TIOCEXCL, termios.TIOCNXCL
    except (ImportError, AttributeError):  # pragma: no cover - Windows
        return None
    import serial

    class ExclusiveSerial(serial.Serial):
        """Clears TIOCEXCL before closing: a tty someone else keeps open (an emulator's
        pty, a --share program) would otherwise stay exclusive, and refuse our next open."""

        def close(self) -> None:
            if self.is_open and self.fd is not None:
                with contextlib.suppress(OSError):
                    fcntl.ioctl(self.fd, nxcl)
            super().close()

        def claim(self) -> bool:
            """TIOCEXCL on the open port; False if the device does not take it."""
            if self.fd is None:
                return False
            try:
                fcntl.ioctl(self.fd, excl)
            except OSError:
                return False
            return True

    return ExclusiveSerial


def hold_exclusively(port: serial.Serial) -> None:
    """TIOCEXCL on an open local port: nobody but root can open it until we close it.

    pyserial's `exclusive=True` is flock(), which only programs that lock
    respect; TIOCEXCL is enforced by the kernel for every open(). The port
    becomes an `ExclusiveSerial` (same object, one more step in close()).
    """
    import serial

    exclusive = _exclusive_class()
    if exclusive is None or type(port) is not serial.Serial or not port.is_open:
        return
    port.__class__ = exclusive
    if not exclusive.claim(port):  # type: ignore[attr-defined]  # ExclusiveSerial's
        # Not a tty that takes it: the flock still stands.
        port.__class__ = serial.Serial
