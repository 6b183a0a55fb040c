"""Events the client emits, stamped by its injectable wall clock (unix seconds).

Small frozen dataclasses, one module (as wsproto's events.py). A view drains
them in batches (`BoardClient.events_since`), never one call per byte.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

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


ClientEvent = Traffic | Problem | ControlChanged | LinkChanged | ArmChanged
