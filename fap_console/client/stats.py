"""Bounded link statistics: round-trip samples (last, mean, p99) and wire share.

Both keep a fixed amount of memory however long the console runs.
"""

from __future__ import annotations

import math
from collections import deque

from ..state import RoundTrip

RTT_WINDOW = 1000
"""Round trips kept for the mean and p99."""


class RttStats:
    """Request -> reply times over the last `window` replies."""

    def __init__(self, window: int = RTT_WINDOW) -> None:
        self._samples: deque[float] = deque(maxlen=window)
        self._sum = 0.0
        self._count = 0
        self._last: float | None = None
        self._view: RoundTrip | None = RoundTrip()

    def add(self, seconds: float) -> None:
        if len(self._samples) == self._samples.maxlen:
            self._sum -= self._samples[0]
        self._samples.append(seconds)
        self._sum += seconds
        self._count += 1
        self._last = seconds
        self._view = None

    def view(self) -> RoundTrip:
        """The figures as the snapshot shows them (computed once per new sample)."""
        if self._view is None:
            ordered = sorted(self._samples)
            # Nearest-rank p99: the smallest sample >= 99% of the window.
            rank = max(1, math.ceil(0.99 * len(ordered)))
            self._view = RoundTrip(
                last=self._last,
                mean=self._sum / len(ordered),
                p99=ordered[rank - 1],
                count=self._count,
            )
        return self._view


class WireMeter:
    """Bytes sent over the last second, in buckets, as a share of the wire at `baud`."""

    BUCKET = 0.01
    SPAN = 1.0

    def __init__(self, baud: int) -> None:
        self.baud = baud
        self._buckets: deque[list[float]] = deque()  # [bucket start, bytes]
        self._total = 0

    def add(self, now: float, nbytes: int) -> None:
        self._expire(now)
        if self._buckets and now - self._buckets[-1][0] < self.BUCKET:
            self._buckets[-1][1] += nbytes
        else:
            self._buckets.append([now, nbytes])
        self._total += nbytes

    def share(self, now: float) -> float:
        """Share of the sending wire used over the last second, 0.0-1.0 (0.0 unpaced)."""
        self._expire(now)
        if self.baud <= 0:
            return 0.0
        return min(1.0, self._total * 10 / self.baud / self.SPAN)

    def _expire(self, now: float) -> None:
        buckets = self._buckets
        while buckets and buckets[0][0] <= now - self.SPAN:
            self._total -= int(buckets.popleft()[1])
