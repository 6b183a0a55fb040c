"""The auto window: how many frames to keep in flight, from the echoes as they come back.

Sans-I/O: the caller numbers each frame as it hands it over (`sent`), sends, times
and judges; `observe` is told each echo's number, its round trip and whether it came
back in order, on time and clean, and returns the window for the next frame. The
rule (issue 19):

- start at 1 (stop-and-wait: a board whose buffer or wiring cannot take more is
  never sent more before it has answered once);
- the window the link needs is the round trip over the time one frame takes on the
  wire, plus one (bandwidth x delay: a 23 ms round trip at 3.1 ms a frame wants
  about 8 in flight); the first clean echo has measured that round trip, so the
  window goes to it at once: growing by one an echo, over a 16 ms latency timer, the
  wire ran part idle for three more round trips (28 ms, 4 % of a 193-frame sweep);
- after a drop it goes at once only to half the window it was dropped from (that
  many frames in flight may have been the trouble), and from there by one for each
  echo, up to what the link needs;
- it follows the link's delay down: a shorter round trip wants fewer in flight;
- it grows only on an echo that came back in order, on time and without error, of
  a frame sent since the last drop (the echoes of frames still in flight from before
  it say nothing about the window after it);
- never more frames than fit in `max_in_flight_bytes` (32 by default: half of an
  ATmega's 64-byte receive buffer);
- back to 1 on any error, timeout, reply out of order or late reply (after a late
  one the link's delay is measured again: it may have changed).

A reply is late when its round trip is more than LATE_FACTOR times what the window
explains: the shortest round trip seen (the link's own delay) plus one frame's wire
time for each frame ahead of it in flight. `on_time` says that for a caller.
"""

from __future__ import annotations

import math

LATE_FACTOR = 2.0
"""A round trip over this many times the expected one is late (the link got slower)."""

LATE_SLACK = 0.005
"""Seconds every expected round trip may also run over: a shared machine's scheduling,
which says nothing about the link."""

DEFAULT_MAX_IN_FLIGHT_BYTES = 32


def frame_seconds(frame_bytes: int, baud: int) -> float:
    """Seconds one frame takes on the wire at `baud` (8N1: 10 bits a byte); 0 unpaced."""
    return frame_bytes * 10 / baud if baud > 0 else 0.0


class AutoWindow:
    """The window policy of the module docstring; `size` is the window now."""

    def __init__(
        self,
        frame_bytes: int,
        baud: int,
        max_in_flight_bytes: int = DEFAULT_MAX_IN_FLIGHT_BYTES,
    ) -> None:
        if frame_bytes < 1:
            raise ValueError(f"frame_bytes must be >= 1, got {frame_bytes}")
        if max_in_flight_bytes < frame_bytes:
            raise ValueError(
                f"max_in_flight_bytes {max_in_flight_bytes} cannot hold one "
                f"{frame_bytes}-byte frame"
            )
        self.frame_bytes = frame_bytes
        self.frame_time = frame_seconds(frame_bytes, baud)
        self.limit = max_in_flight_bytes // frame_bytes
        """The most frames in flight the byte cap allows."""
        self.size = 1
        self.peak = 1
        """The largest window used so far."""
        self.base: float | None = None
        """The shortest round trip seen: the link's own delay, no queue on the wire."""
        self.jump = self.limit
        """The most the window goes to at once on a clean echo: the cap until a drop,
        then half the window dropped from."""
        self._sent = 0
        self._fresh_from = 0
        """The number of the first frame sent since the last drop."""

    def sent(self) -> int:
        """The number of the frame handed over now, for `observe` with its echo."""
        self._sent += 1
        return self._sent - 1

    @property
    def max_in_flight_bytes(self) -> int:
        """Bytes the window may have in flight now (`size` frames)."""
        return self.size * self.frame_bytes

    @property
    def wanted(self) -> int:
        """Frames in flight that keep the sending wire busy over the round trip, capped."""
        if self.base is None:
            return 1
        if self.frame_time <= 0:
            return self.limit  # unpaced: no wire time to fill, only the cap
        return max(1, min(self.limit, math.ceil(self.base / self.frame_time) + 1))

    def expected(self, ahead: int) -> float | None:
        """The round trip a reply with `ahead` frames before it in flight should take."""
        if self.base is None:
            return None
        return self.base + ahead * self.frame_time

    def on_time(self, rtt: float, ahead: int) -> bool:
        """Whether a round trip of `rtt` with `ahead` frames before it is not late."""
        expected = self.expected(ahead)
        return expected is None or rtt <= LATE_FACTOR * expected + LATE_SLACK

    def observe(self, frame: int, rtt: float, in_order: bool, on_time: bool, error: bool) -> int:
        """The echo (or its failure) of the frame `sent` numbered `frame`: the window for
        the next frame."""
        if not on_time:
            self.base = None  # the link got slower: measure its delay again, from 1
        if error or not in_order or not on_time or not math.isfinite(rtt) or rtt < 0:
            if self.size > 1:  # a failure at 1 says nothing of how many fit in flight
                self.jump = max(1, self.size // 2)
            self.size = 1
            self._fresh_from = self._sent
            return self.size
        if frame < self._fresh_from:
            return self.size  # sent before the drop: no news about the window since
        self.base = rtt if self.base is None else min(self.base, rtt)
        self.size = min(self.wanted, max(self.jump, self.size + 1))
        self.peak = max(self.peak, self.size)
        return self.size
