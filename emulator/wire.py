"""One direction of the serial cable: bytes go in at a time and come out paced at the baud."""

from __future__ import annotations

from collections import deque

BITS_PER_BYTE = 10
"""8N1: a start bit, eight data bits and a stop bit."""


def byte_time(baud: int) -> float:
    """Seconds one byte occupies the line at `baud` (0 = an instant wire)."""
    if baud < 0:
        raise ValueError(f"baud must be >= 0, got {baud}")
    return BITS_PER_BYTE / baud if baud else 0.0


class Wire:
    """A serial line: one byte at a time, each costing `byte_time`; sans-I/O (time is an argument).

    A byte is "out" of the wire once its stop bit has crossed: a byte sent at t on
    an idle 9600-baud line arrives at t + 1.04 ms, and a byte sent while the line
    is busy waits for it.
    """

    def __init__(self, baud: int) -> None:
        self.byte_time = byte_time(baud)
        self._bytes: deque[tuple[float, int]] = deque()
        self._free_at = float("-inf")

    def send(self, data: bytes, now: float, gap: float = 0.0) -> None:
        """Put `data` on the line at `now`, with `gap` seconds of silence between its bytes."""
        start = max(now, self._free_at)
        for i, b in enumerate(data):
            if i:
                start += gap
            start += self.byte_time
            self._bytes.append((start, b))
        if data:
            self._free_at = start

    def next_arrival(self) -> float | None:
        """When the next byte comes out, or None if the line carries nothing."""
        return self._bytes[0][0] if self._bytes else None

    def take(self, now: float) -> bytes:
        """Every byte that has come out by `now`."""
        out = bytearray()
        q = self._bytes
        while q and q[0][0] <= now:
            out.append(q.popleft()[1])
        return bytes(out)

    def take_next(self) -> tuple[float, bytes]:
        """The next arrival time and every byte arriving at exactly that time."""
        t = self._bytes[0][0]
        out = bytearray()
        q = self._bytes
        while q and q[0][0] == t:
            out.append(q.popleft()[1])
        return t, bytes(out)

    def __len__(self) -> int:
        """Bytes still on the line."""
        return len(self._bytes)

    def clear(self) -> None:
        """Drop whatever is on the line (a cable pulled, a new connection)."""
        self._bytes.clear()
        self._free_at = float("-inf")
