"""Where a replay index's checkpoints keep their bytes: in a file, not in memory.

A checkpoint's mirror core is ~4.6 KB of compressed pickle, one every half second of
capture time: 33 MB an hour, 260 MB for a day's capture. Held in memory, the replay grew
with the capture; here they go to an anonymous temporary file (unlinked as it is made, so
nothing is left behind even when the process is killed), and a checkpoint keeps only
where its bytes are (`Ref`: offset and length). A cached index's checkpoints are read
straight from its cache file, on a descriptor held open (`opened`).

Appends (the index's thread) and reads (a seek's thread) may come at once: both hold the
store's lock, which also keeps a read off a descriptor that `close` has given back (the
number could be another file's by then). A read is a `pread` of a few KB: microseconds.

When no temporary file can be made (no writable temporary directory, a full disk), the
bytes are held in memory instead: the replay as it was, rather than none.
"""

from __future__ import annotations

import os
import tempfile
import threading
import zlib
from collections.abc import Sequence
from pathlib import Path
from typing import BinaryIO

Ref = tuple[int, int]
"""Where a checkpoint's bytes are: offset from the start of the store's region, length."""

CHUNK = 1 << 20
"""Bytes read at a time when the whole region is copied or checked."""


class StoreClosed(RuntimeError):
    """The store was closed (its player closed) while a thread still used it."""


class CheckpointStore:
    """Bytes put once and read back by `Ref`; see the module docstring.

    `dirs`: the directories to try, in order, for the temporary file (None: the system's
    temporary directory); none of them usable, the bytes stay in memory. `file`: the
    file to write to instead (the store owns it)."""

    def __init__(
        self,
        dirs: Sequence[Path | None] = (None,),
        *,
        file: BinaryIO | None = None,
        region: tuple[int, int, int] | None = None,
    ) -> None:
        self._dirs = tuple(dirs)
        self._lock = threading.Lock()
        self._file: BinaryIO | None = file
        """The file the region is in (a temporary one made at the first `put`)."""
        base, length, crc = region or (0, 0, 0)
        self._base = base
        """Where the region starts in it."""
        self._memory: bytearray | None = None
        """The region, when no file could hold it."""
        self._length = length
        self._crc = crc
        """CRC-32 of the region so far (a cache file's region is checked against it)."""
        self._writable = region is None
        """False: a region that is already there (`opened`), read only."""
        self._closed = False

    @classmethod
    def opened(cls, file: BinaryIO, base: int, length: int, crc: int) -> CheckpointStore:
        """The store whose region is `length` bytes of `file` from `base`, read only; it
        owns `file` from now on. ValueError (and `file` closed) if the file does not hold
        that region, byte for byte (cut short, or other bytes)."""
        store = cls((), file=file, region=(base, length, crc))
        try:
            store.verify()
        except BaseException:
            store.close()
            raise
        return store

    def verify(self) -> None:
        """ValueError unless the file holds the region it was opened with, byte for byte
        (its length, and its CRC-32)."""
        if self._file is not None:
            if os.fstat(self._file.fileno()).st_size != self._base + self._length:
                raise ValueError("the checkpoints' region is not the length the index says")
            if self._checksum() != self._crc:
                raise ValueError("the checkpoints' region is not the one the index was saved with")

    @property
    def length(self) -> int:
        """Bytes in the region."""
        return self._length

    @property
    def crc(self) -> int:
        return self._crc

    @property
    def closed(self) -> bool:
        return self._closed

    @property
    def in_memory(self) -> bool:
        """The bytes are held in memory (no temporary file could be made or written)."""
        return self._memory is not None

    def put(self, data: bytes) -> Ref:
        with self._lock:
            if self._closed:
                raise StoreClosed("checkpoint store closed")
            if not self._writable:
                raise ValueError("a cached index's checkpoints are read only")
            at = self._length
            if self._memory is None and self._file is None:
                self._file = self._temporary()
                if self._file is None:
                    self._memory = bytearray()
            if self._memory is None:
                try:
                    self._write(at, data)
                except OSError:  # a full disk: the rest in memory, and what came before
                    self._spill()
            if self._memory is not None:
                self._memory += data
            self._length = at + len(data)
            self._crc = zlib.crc32(data, self._crc)
            return at, len(data)

    def get(self, ref: Ref) -> bytes:
        at, n = ref
        with self._lock:
            if self._closed:
                raise StoreClosed("checkpoint store closed")
            if at < 0 or n < 0 or at + n > self._length:
                raise ValueError(f"no checkpoint at {ref}")
            if self._memory is not None:
                return bytes(self._memory[at : at + n])
            assert self._file is not None
            return self._read(at, n)

    def copy_to(self, out: BinaryIO) -> None:
        """Write the region as it is now to `out` (at its position); a chunk at a time
        under the lock, so that a seek meanwhile waits for one chunk, not the whole."""
        length = self._length
        for at in range(0, length, CHUNK):
            with self._lock:
                if self._closed:
                    raise StoreClosed("checkpoint store closed")
                n = min(CHUNK, length - at)
                if self._memory is not None:
                    chunk = bytes(self._memory[at : at + n])
                else:
                    chunk = self._read(at, n)
            out.write(chunk)

    def close(self) -> None:
        """Give the file back (a temporary one vanishes); idempotent. A `get` or `put`
        after it raises StoreClosed."""
        with self._lock:
            self._closed = True
            self._memory = None
            file, self._file = self._file, None
        if file is not None:
            file.close()

    # -- the file ---------------------------------------------------------------------------
    def _temporary(self) -> BinaryIO | None:
        for where in self._dirs:
            try:
                if where is not None:
                    where.mkdir(parents=True, exist_ok=True)
                return tempfile.TemporaryFile(dir=where)  # noqa: SIM115 - closed by close()
            except OSError:
                continue
        return None

    def _write(self, at: int, data: bytes) -> None:
        assert self._file is not None
        fd, view = self._file.fileno(), memoryview(data)
        while view:
            done = os.pwrite(fd, view, self._base + at)
            view, at = view[done:], at + done

    def _read(self, at: int, n: int) -> bytes:
        assert self._file is not None
        data = os.pread(self._file.fileno(), n, self._base + at)
        if len(data) != n:  # only a file changed under it (the region was checked)
            raise OSError(f"checkpoint store: {n} bytes at {at} read as {len(data)}")
        return data

    def _spill(self) -> None:
        """Bring what the file holds into memory, and let the file go."""
        assert self._file is not None
        held = bytearray()
        for at in range(0, self._length, CHUNK):
            held += self._read(at, min(CHUNK, self._length - at))
        self._file.close()
        self._file, self._memory = None, held

    def _checksum(self) -> int:
        crc = 0
        for at in range(0, self._length, CHUNK):
            crc = zlib.crc32(self._read(at, min(CHUNK, self._length - at)), crc)
        return crc
