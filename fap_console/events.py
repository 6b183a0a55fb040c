"""Events the client emits, stamped by its injectable wall clock (unix seconds).

Small frozen dataclasses, one module (as wsproto's events.py). A view drains
them in batches (`BoardClient.events_since`), never one call per byte.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum, auto
from typing import Literal

from .errors import LossKind
from .protocol import Event as FrameEvent
from .state import ArmState, Control, ErrorKind, LinkState


@dataclass(frozen=True)
class Traffic:
    """Bytes that crossed the wire, with the frame they made when one was decoded."""

    t: float
    dir: Literal["tx", "rx"]
    data: bytes
    frame: FrameEvent | None = None


@dataclass(frozen=True)
class Problem:
    """A counted error: a board error frame, a timeout, a mismatch, garbage, ..."""

    t: float
    kind: ErrorKind
    message: str
    expected: bool = False
    """The board gave the error answer the request was sent to get (the check's deliberate
    bad frames, the pre-flight's probes in MANUAL): counted apart, not the board's fault."""
    loss: LossKind | None = None
    """Why the link went down, for a DISCONNECT (CLOSED: the client closed it)."""


@dataclass(frozen=True)
class ControlChanged:
    t: float
    old: Control
    new: Control


@dataclass(frozen=True)
class LinkChanged:
    t: float
    state: LinkState
    detail: str = ""
    loss: LossKind | None = None
    """Why the link went down, for DISCONNECTED (CLOSED: the client closed it): the value
    to decide on; `detail` is the words to show."""


@dataclass(frozen=True)
class ArmChanged:
    """The console armed or disarmed; `reason` says why, in one line.

    Also emitted with an unchanged `state` to report how the failsafe values an
    arm, a STOP or a close sent turned out, once all four are answered: e.g.
    "STOP: failsafe confirmed by the board", "STOP: failsafe NOT confirmed by the
    board (no answer for servo 1, 2, 3, 4)", "arming: failsafe refused by the
    safety pilot (0xFE): the servos are where the safety pilot put them".
    """

    t: float
    state: ArmState
    reason: str
    failsafe: FailsafeNews | None = None
    """What `reason` says of the failsafe, as a value a caller can ask (None: nothing)."""
    round: Subject | None = None
    """Whose failsafe round an OUTCOME line reports (arming, STOP, closing ...)."""
    confirmed: bool | None = None
    """For an OUTCOME: the board echoed every frame of the round (None: no OUTCOME, or a
    capture from before it was noted)."""
    refused: tuple[int, ...] = ()
    """For an OUTCOME: the servo indexes whose frame the safety pilot refused (0xFE)."""


class Subject(Enum):
    """Whose failsafe a round is, as its report line names it."""

    ARMING = auto()
    STOP = auto()
    DISARM = auto()
    CLOSING = auto()
    LINK_BACK = auto()
    """Owed after a link lost while armed (or with a debt), sent on the new link."""
    AGAIN = auto()
    """Owed frames sent again: after NO RESPONSE while armed, or not echoed before."""


class FailsafeNews(Enum):
    """What an `ArmChanged` line says of the failsafe."""

    SENDING = "sending"
    """A round starts (arming, STOP, a disarm, a close, the debt again)."""
    OUTCOME = "outcome"
    """A round's outcome line: every frame of it answered (confirmed, refused, NOT confirmed)."""
    NOT_SENT = "not sent"
    """None went out: the port was not open (STOP, closing)."""

    @property
    def final(self) -> bool:
        """The last word on the round a STOP started: how it went, or that none went."""
        return self is not FailsafeNews.SENDING


ClientEvent = Traffic | Problem | ControlChanged | LinkChanged | ArmChanged
