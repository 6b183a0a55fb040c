"""The board's firmware as a sans-I/O model: request bytes in at a time, reply frames out.

`Firmware.receive(data, now)` takes bytes as they reach the board (after crossing
the wire) and returns the reply frames the board sends at that moment;
`next_deadline()` / `poll(now)` drive the one timer the firmware has. Nothing here
reads a clock, sleeps or starts a thread: the caller says what time it is.

Behaviour (decided in issue 2):
- `0x00..0x03 V AA` sets servo 1-4 and is echoed byte for byte; `0x05 a b c AA`
  sets servos 1-3 and is echoed byte for byte. In MANUAL (the safety pilot has
  control) both are refused with `FF FE AA` and change nothing.
- `0x04 I AA` answers `04 VALUE AA` (I > 3: `FF FF AA`); `0x06 x x x AA` answers
  `06 v1 v2 v3 AA`. Reads return the sticks in MANUAL and the last values the
  autopilot commanded in AUTO (0 at power-up).
- An unknown command byte is a 3-byte frame answered `FF FF AA` (general error).
- A servo command that `damaged()` says came damaged (a noisy line: the `noise`
  fault) is answered `FF FD AA` and changes nothing, as a bad checksum is.
- Checksum errors and resync: the RequestDecoder steps one byte past a false start
  and reports each run of skipped bytes as one `Skipped` event. Every byte can start
  a request, so a skipped run is always a bad checksum, and the firmware answers
  ONE `FF FD AA` per run (not one per false start). A run ends when a valid frame
  follows it, or on an idle gap: when bytes are pending and none has arrived for
  `idle_gap` seconds (3 byte-times at the baud; 5 ms at baud 0), the firmware
  flushes the decoder and answers the flushed run with one checksum error. So a
  lone `00 3A 00` gets exactly `FF FD AA`, and a good request after it is served.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable
from enum import StrEnum

from fap_console.protocol import (
    FIXED_AA,
    SERVO_COUNT,
    ChecksumPolicy,
    ErrorCode,
    ErrorReply,
    Event,
    FastRead,
    FastReadReply,
    FastWrite,
    InvalidRequest,
    ReadIn,
    ReadInReply,
    RequestDecoder,
    ServoRange,
    SetServo,
    Skipped,
    echo_of,
)

from .defects import Defects
from .sticks import Sticks

DEFAULT_IDLE_GAP = 0.005
"""Idle gap (seconds) that ends a pending partial request when the baud is 0."""


def idle_gap_for(baud: int) -> float:
    """The firmware's idle gap at `baud`: three byte-times, or 5 ms for an instant wire."""
    return 3 * 10.0 / baud if baud else DEFAULT_IDLE_GAP


REQUEST_LOG = 4096
"""Requests the firmware remembers (the oldest go first)."""


class RequestLog:
    """Every request the board decoded, in order, as its bytes; positions count from power-up."""

    def __init__(self, size: int = REQUEST_LOG) -> None:
        self._frames: deque[bytes] = deque(maxlen=size)
        self.total = 0
        """Requests decoded since power-up: a mark for `since`."""

    def add(self, frame: bytes) -> None:
        self._frames.append(frame)
        self.total += 1

    def since(self, mark: int = 0) -> list[bytes]:
        """The requests decoded after the first `mark` ones (those still remembered)."""
        first = self.total - len(self._frames)
        return list(self._frames)[max(0, mark - first) :]


class Mode(StrEnum):
    """Who drives the servos: the autopilot (our console) or the safety pilot."""

    AUTO = "auto"
    MANUAL = "manual"


class Firmware:
    """Four servo outputs, a safety-pilot switch and sticks, behind the request decoder."""

    def __init__(
        self,
        *,
        mode: Mode | str = Mode.AUTO,
        rc: tuple[int, ...] | None = None,
        idle_gap: float = DEFAULT_IDLE_GAP,
        ranges: tuple[ServoRange, ...] | None = None,
        checksum: ChecksumPolicy = FIXED_AA,
    ) -> None:
        self.mode = Mode(mode)
        self.sticks = Sticks(rc)
        self.defects = Defects()
        self.idle_gap = idle_gap
        self.ranges = ranges if ranges is not None else (ServoRange(),) * SERVO_COUNT
        if len(self.ranges) != SERVO_COUNT:
            raise ValueError(f"need {SERVO_COUNT} servo ranges, got {len(self.ranges)}")
        self._checksum = checksum
        self._decoder = RequestDecoder(checksum)
        self._commanded = [0] * SERVO_COUNT
        self._last_rx: float | None = None
        self.counters = {"requests": 0, "refused": 0, "general_errors": 0, "checksum_errors": 0}
        self.log = RequestLog()
        """What the board received: tests assert on it (the failsafe frames came first)."""
        self.damaged: Callable[[], bool] = lambda: False
        """Whether the servo command arriving now came damaged (the model's `noise` fault)."""

    # -- state -----------------------------------------------------------------------
    @property
    def commanded(self) -> tuple[int, ...]:
        """The last value the autopilot commanded for each servo (0 at power-up)."""
        return tuple(self._commanded)

    def outputs(self, now: float) -> tuple[int, ...]:
        """What each servo is driven to at `now`: sticks in MANUAL, commands in AUTO."""
        if self.mode is Mode.MANUAL:
            return self.defects.inputs(self.sticks.at(now), now)
        return self.commanded

    def angles(self, now: float) -> tuple[float, ...]:
        """Servo output angles in degrees at `now`, over each servo's permitted range."""
        return tuple(r.angle(v) for r, v in zip(self.ranges, self.outputs(now), strict=True))

    def set_mode(self, mode: Mode | str) -> None:
        """Flip the safety pilot's switch (a stuck switch never takes over)."""
        mode = Mode(mode)
        self.mode = Mode.AUTO if self.defects.stuck_switch else mode

    # -- bytes in, frames out ------------------------------------------------------------
    def receive(self, data: bytes, now: float) -> list[bytes]:
        """Bytes reaching the board at `now`; returns the reply frames it sends at `now`."""
        if data:
            self._last_rx = now
        return [self._answer(event, now) for event in self._decoder.feed(data)]

    def next_deadline(self) -> float | None:
        """When the idle-gap timer fires (bytes pending), or None if nothing waits."""
        if self._decoder.pending and self._last_rx is not None:
            return self._last_rx + self.idle_gap
        return None

    def poll(self, now: float) -> list[bytes]:
        """Run the idle-gap timer: once it has fired, pending bytes are one checksum error."""
        deadline = self.next_deadline()
        if deadline is None or now < deadline:
            return []
        return [self._answer(event, now) for event in self._decoder.flush()]

    def reset_input(self) -> None:
        """Forget a partial request (a new connection starts clean)."""
        self._decoder.flush()

    def power_up(self) -> None:
        """A reset: commanded values back to 0 and no partial request (the switch and the
        sticks are outside the board and stay as they are)."""
        self._decoder.flush()
        self._last_rx = None
        self._commanded = [0] * SERVO_COUNT

    def _error(self, code: ErrorCode) -> bytes:
        return ErrorReply(code).encode(self._checksum)

    def _answer(self, event: Event, now: float) -> bytes:
        if isinstance(event, Skipped):
            self.counters["checksum_errors"] += 1
            return self._error(ErrorCode.CHECKSUM)
        if isinstance(event, SetServo | FastWrite) and self.damaged():
            self.counters["checksum_errors"] += 1
            return self._error(ErrorCode.CHECKSUM)
        self.counters["requests"] += 1
        if isinstance(event, SetServo | FastWrite | ReadIn | FastRead):
            self.log.add(event.encode(self._checksum))
        if isinstance(event, SetServo | FastWrite):
            if self.mode is Mode.MANUAL:
                self.counters["refused"] += 1
                return self._error(ErrorCode.SAFETY_PILOT)
            if isinstance(event, SetServo):
                self._commanded[event.servo - 1] = event.value
                wrong = self.defects.echo(event.servo, event.value)
                if wrong != event.value:
                    return SetServo(event.servo, wrong).encode(self._checksum)
            else:
                self._commanded[: len(event.values)] = event.values
            return echo_of(event).encode(self._checksum)
        if isinstance(event, ReadIn):
            return ReadInReply(self.outputs(now)[event.index]).encode(self._checksum)
        if isinstance(event, FastRead):
            outputs = self.outputs(now)
            return FastReadReply((outputs[0], outputs[1], outputs[2])).encode(self._checksum)
        if isinstance(event, InvalidRequest):
            self.counters["general_errors"] += 1
            return self._error(ErrorCode.GENERAL)
        # The decoder only yields the events above; anything else is a bug here.
        raise AssertionError(f"unexpected decoder event {event!r}")
