"""`PATH.lock`: which live `fap-emulator --pty PATH` owns the link at PATH.

The lock file holds the owner's pid and an flock(2) for as long as it serves.
The kernel drops the flock when the owner dies, even by kill -9, so a lock
nobody holds is stale and is taken over; a held one means "refuse".
"""

from __future__ import annotations

import contextlib
import os

try:
    import fcntl
except ImportError:  # pragma: no cover - Windows, which serves no pty (see serve.PtyTransport)
    fcntl = None  # type: ignore[assignment]  # LinkLock refuses before using it


class LinkBusy(OSError):
    """Another live emulator serves this link."""


class LinkLock:
    """An exclusive, non-blocking lock on `LINK.lock`; `release()` removes the file."""

    def __init__(self, link: str) -> None:
        if fcntl is None:  # pragma: no cover - Windows
            raise OSError("link locks need flock(2): Linux or macOS")
        self.path = f"{link}.lock"
        self._fd: int | None = None
        self._acquire()

    def _acquire(self) -> None:
        while True:
            fd = os.open(self.path, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o644)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                pid = _read_pid(fd)
                os.close(fd)
                who = f"another fap-emulator (pid {pid})" if pid else "another fap-emulator"
                raise LinkBusy(f"{who} is serving it") from None
            except BaseException:
                os.close(fd)
                raise
            # The owner before us may have removed the file between our open and our
            # flock: then we locked an orphan inode, and must lock the file at the path.
            try:
                same = os.path.samestat(os.fstat(fd), os.stat(self.path))
            except FileNotFoundError:
                same = False
            if same:
                break
            os.close(fd)
        try:
            os.ftruncate(fd, 0)
            os.write(fd, f"{os.getpid()}\n".encode())
        except BaseException:
            os.close(fd)
            raise
        self._fd = fd

    def release(self) -> None:
        """Remove the lock file and let go (harmless twice)."""
        if self._fd is None:
            return
        with contextlib.suppress(OSError):
            if os.path.samestat(os.fstat(self._fd), os.stat(self.path)):
                os.unlink(self.path)
        os.close(self._fd)
        self._fd = None


def _read_pid(fd: int) -> int | None:
    try:
        text = os.pread(fd, 32, 0).decode("ascii", errors="replace").strip()
    except OSError:
        return None
    return int(text) if text.isdigit() else None
