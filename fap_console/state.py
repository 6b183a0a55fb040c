"""What the client reports: link/control/arm states and an immutable Snapshot.

Any UI is a view of these. The client builds a new Snapshot whenever something
changes (its `seq` grows), so a view repaints only when `seq` moved.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum, StrEnum, auto

from .protocol import ServoRange


class LinkState(StrEnum):
    CONNECTING = "CONNECTING"
    WAITING = "WAITING"
    """The port is open; the board has not answered the boot wait's read yet (it may be
    rebooting: boards that reset when the port opens take 1-2 s)."""
    CONNECTED = "CONNECTED"
    NO_RESPONSE = "NO RESPONSE"
    """The port is open but the board answers nothing (timeouts)."""
    DISCONNECTED = "DISCONNECTED"
    FAULT = "FAULT"
    """An internal error ended the link thread: the failsafe went out by the minimal
    path, nothing else will be sent until the console is restarted."""


class Control(StrEnum):
    """Who drives the servos, as inferred from the board's answers."""

    UNKNOWN = "UNKNOWN"
    AUTOPILOT = "AUTOPILOT"
    SAFETY_PILOT = "SAFETY PILOT"


class ArmState(StrEnum):
    DISARMED = "DISARMED"
    ARMED = "ARMED"


class ErrorKind(StrEnum):
    """Every kind of trouble the client counts."""

    GENERAL = "general error (0xFF)"
    SAFETY_PILOT = "safety pilot (0xFE)"
    CHECKSUM = "checksum (0xFD)"
    UNKNOWN_CODE = "unknown board error"
    TIMEOUT = "timeout"
    """No reply at all in time (or its reply was lost: the board answered a later request)."""
    CORRUPT_REPLY = "reply with bad checksum"
    """Bytes came back in time but made no valid frame (the board is answering)."""
    ECHO_MISMATCH = "echo mismatch"
    UNMATCHED = "unmatched reply"
    GARBAGE = "skipped garbage"
    DISCONNECT = "disconnect"
    REFUSED = "refused by console"
    """A servo intent the console itself did not send (disarmed)."""
    SLOW = "slow round trips"
    """Round trips far over the wire's time (a USB adapter's latency timer): said once."""
    CONSOLE = "console problem"
    """The console's own trouble, not the board's: its capture file cannot be written."""
    INTERNAL = "internal error"
    """A bug in the console itself (the link thread ended: FAULT); see the crash file."""


class Garble(Enum):
    """What came instead of a failsafe frame's echo: the board answered, and nothing says
    it applied the value."""

    CHECKSUM = auto()
    """0xFD: the board saw a bad checksum (the frame was damaged on the way)."""
    GENERAL = auto()
    """0xFF."""
    UNKNOWN_CODE = auto()
    """An error frame with a code the spec does not name."""
    WRONG_ECHO = auto()
    """An echo of another servo or value."""
    CORRUPT_REPLY = auto()
    """Bytes that made no valid frame."""


class Silence(Enum):
    """Why a failsafe frame that went out got no answer."""

    TIMEOUT = auto()
    LINK_LOST = auto()
    CLOSED = auto()
    """The console closed the port first."""


@dataclass(frozen=True)
class Echoed:
    """The board echoed the servo with its failsafe value: paid."""


@dataclass(frozen=True)
class Refused:
    """0xFE: the safety pilot has the aircraft (the board applied nothing)."""


@dataclass(frozen=True)
class Corrupted:
    """The board answered, but not with the echo (see `Garble`)."""

    why: Garble


@dataclass(frozen=True)
class Unanswered:
    """The frame went out and no answer came."""

    why: Silence


@dataclass(frozen=True)
class NotSent:
    """Owed, and not (yet) on the wire: the link was down, or it was withdrawn unsent."""


Outcome = Echoed | Refused | Corrupted | Unanswered | NotSent
"""What one failsafe frame got, as the safety table (client/safety.py) counts it: only
`Echoed` pays a servo's debt."""


@dataclass(frozen=True)
class ServoView:
    name: str
    range: ServoRange
    failsafe: int
    commanded: int | None = None
    """Latest value the user asked for (queued or sent)."""
    acknowledged: int | None = None
    """Latest value the board echoed."""
    readback: int | None = None
    """Latest value the board reported on a read (safety pilot's input in MANUAL)."""
    readback_old: bool = False
    """`readback` was not read again while the other servos were (its reads fail: a reply
    damaged or lost each time), so it is old news, whatever the link says."""


@dataclass(frozen=True)
class RoundTrip:
    """Request -> reply times in seconds; None until the first reply."""

    last: float | None = None
    mean: float | None = None
    p99: float | None = None
    count: int = 0


@dataclass(frozen=True)
class Counters:
    tx_bytes: int = 0
    rx_bytes: int = 0
    tx_frames: int = 0
    rx_frames: int = 0
    errors: dict[ErrorKind, int] = field(default_factory=dict)
    """Events of each kind, never bytes: one per board error frame, timeout,
    corrupted reply, echo mismatch, unmatched (or late) reply, skipped-garbage
    run, disconnect, refused intent and console problem. Kinds that never happened
    are absent."""
    garbage_bytes: int = 0
    """Bytes in all the skipped-garbage runs (so a UI can say "3 runs (132 bytes)"), and
    also the bytes of corrupted replies (counted once, as CORRUPT_REPLY, not as GARBAGE)."""
    probe_refusals: int = 0
    """0xFE answers to the client's own mode probes while control was already SAFETY
    PILOT: the expected confirmation of the mode, not an error, so no Problem and not
    in `errors` (a 0xFE to the user's command, or the one that reveals a takeover, is)."""
    expected: dict[ErrorKind, int] = field(default_factory=dict)
    """Error answers a request was sent to get (`Problem.expected`), by kind: not in
    `errors`, so a check's own bad frames do not read as a faulty board."""

    def error_count(self, kind: ErrorKind) -> int:
        return self.errors.get(kind, 0)


@dataclass(frozen=True)
class ControlChange:
    t: float
    """Wall-clock time (unix seconds, from the client's injectable wall clock)."""
    control: Control


@dataclass(frozen=True)
class Snapshot:
    seq: int
    port: str
    baud: int
    link: LinkState
    link_detail: str
    """One line saying why, when the link is not CONNECTED (empty otherwise)."""
    control: Control
    arm: ArmState
    servos: tuple[ServoView, ...]
    rtt: RoundTrip
    counters: Counters
    wire_share: float
    """Share of the sending wire in use over the last second, 0.0-1.0."""
    polling: bool
    poll_hz: float
    fast_write: bool
    """Servo 1-3 changes go out as one 0x05 frame instead of single commands."""
    capture_path: str | None
    control_timeline: tuple[ControlChange, ...] = ()
    readback_stale: bool = False
    """True when the `readback` values are from before the board stopped answering
    (link NO RESPONSE) or the link went down: show them marked as old. False again
    with the next read-back. (Control is UNKNOWN in those states, too.)"""
    capture_failed: str | None = None
    """Why the capture file could not be made or stopped, in a few words ("no space
    left"); None while it is fine or off. `capture_path` still names the file."""
    owed: tuple[tuple[int, Outcome], ...] = ()
    """The failsafe still owed: (servo index, what its latest frame got) for each servo
    the board has not echoed its failsafe value for. Empty: nothing owed."""
    control_seen: float | None = None
    """Set when `control` is old news: the wall time of the last answer that showed it
    (no answer since tells AUTO from MANUAL). None: `control` is current."""
    deadman_warning: str | None = None
    """The dead-man's countdown, while armed and no key for long (`deadman.Warn.text`)."""

    @property
    def failsafe_owed(self) -> bool:
        return bool(self.owed)
