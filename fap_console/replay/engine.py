"""The replay engine: a capture's records fed through the client's own logic (ClientCore).

This is the one module of the replay that imports the client's internals, so that
a change to them is fixed here only.

The core is driven as a passive mirror of the recorded session. It is never armed
and never asked for frames: every recorded sent frame is put on its wire as it was
sent (with the origin the capture names: poll, write, failsafe, probe...), every
received byte goes through its decoder and matching, and deadlines expire when the
link thread could first have noticed them. So
values, echoes, read-backs, control, timeouts, late replies and the error counts
are the core's own conclusions. What bytes cannot show comes from the client's
notes in the capture: the link going up and down, arming, STOP and its outcome, and
the console's refusals; those are taken as recorded.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterable
from typing import TypeGuard

from ..capture import CaptureRecord
from ..client.core import ClientCore
from ..client.matching import Pending as _Pending
from ..client.matching import parse_raw
from ..config import ConsoleConfig
from ..events import ArmChanged, ClientEvent, LinkChanged, Problem
from ..protocol import FastRead, FastWrite, ReadIn, Request, SetServo, frame_length
from ..scheduler import Origin, Outgoing
from ..state import ArmState, ErrorKind, LinkState, Snapshot

_ORIGINS = {o.value: o for o in Origin}
_UP = (LinkState.CONNECTED, LinkState.NO_RESPONSE)


def is_trouble(event: object) -> TypeGuard[Problem]:
    """A Problem worth an error mark: not the console's own refusals or capture trouble,
    and not the link closing when the console closed it."""
    if not isinstance(event, Problem) or event.kind in (ErrorKind.REFUSED, ErrorKind.CONSOLE):
        return False
    return not (event.kind is ErrorKind.DISCONNECT and event.message == "closed")


def split_frames(data: bytes, count: int) -> list[bytes] | None:
    """`data` cut into `count` frames by their command bytes; None if it does not cut so."""
    parts, i = [], 0
    while i < len(data):
        n = frame_length(data[i])
        parts.append(data[i : i + n])
        i += n
    return parts if len(parts) == count and i == len(data) else None


def _guess_origin(frame: object) -> Origin:
    """For a capture made before sent records named their origin."""
    if isinstance(frame, FastRead | ReadIn):
        return Origin.POLL
    if isinstance(frame, SetServo | FastWrite):
        return Origin.WRITE
    return Origin.EXPLICIT


class ReplayEngine:
    """One pass through a capture, forward only; `advance(t)` plays it up to time `t`."""

    def __init__(self, config: ConsoleConfig, port: str = "", capture_path: str = "") -> None:
        self.config = dataclasses.replace(config, poll_hz=0.0, probe_hz=0.0)
        self.shown_config = config
        self.capture_path = capture_path
        self.events: list[ClientEvent] = []
        # A mirror waits for nothing: a boot read in the capture is one more recorded frame.
        mirror = dataclasses.replace(self.config, boot_wait=0.0)
        self._core = ClientCore(mirror, self.events.append, port, polling=False)
        self._core.polling = config.poll_hz > 0
        self.arm = ArmState.DISARMED
        self.fault: str | None = None
        self.now = -math.inf
        """Capture time played up to."""
        self._last = -math.inf
        """Time of the last record fed (records are fed in time order)."""
        self.fed = 0
        """Records fed so far."""
        self.ended = False
        self.sent: list[tuple[float, Origin, Request | None]] = []
        """(time, origin, frame) of every frame sent, for the plots."""

    @property
    def port(self) -> str:
        return self._core.port

    # -- feeding ----------------------------------------------------------------------
    def feed(self, records: Iterable[CaptureRecord]) -> None:
        for record in records:
            self._feed(record)

    def _feed(self, r: CaptureRecord) -> None:
        t = max(r.t, self._last)  # a note stamped a moment before the bytes it follows
        self.fed += 1
        if r.data and self._core.link is LinkState.CONNECTING:
            self._core.link_up(t, t)  # a capture with no link notes (an older console's)
        if r.data and r.dir == "tx":
            self._expire(t, strict=False)  # service() runs before every write
            self._sent(r, t)
        elif r.data:
            self._expire(t)
            self._core.received(r.data, t, t)
        else:
            self._expire(t)
            self._noted(r, t)
        self._last = self.now = t

    def advance(self, t: float) -> None:
        """Play on to time `t` with no record: deadlines that fall due expire."""
        if t > self.now:
            self._expire(t)  # as strict as before a record: seek and play agree
            self.now = t

    def _expire(self, t: float, strict: bool = True) -> None:
        """Expire the deadlines before `t` (`strict` False: at `t` too), each at its time.

        The live link thread noticed a deadline at its next wake-up, up to its read
        timeout later; replaying it at the deadline itself keeps the quiet guard after
        it no longer than it was live, so a reply the live console matched is matched.
        """
        core = self._core
        while core.in_flight:
            deadline = core.in_flight[0].deadline
            if deadline > t or (strict and deadline == t):
                return
            core._expire(deadline, deadline)

    def _sent(self, r: CaptureRecord, t: float) -> None:
        core = self._core
        names = r.extra.get("origin")
        parts = None
        if isinstance(names, list) and names and all(n in _ORIGINS for n in names):
            parts = split_frames(r.data, len(names))
        if parts is None:
            parts = split_frames(r.data, len(r.data) // 3 or 1)
            names = None
            if parts is None or any(parse_raw(p) is None for p in parts):
                parts = [r.data]
        for i, data in enumerate(parts):
            frame = parse_raw(data)
            origin = _ORIGINS[names[i]] if names else _guess_origin(frame)
            out = Outgoing(origin, frame, data)
            self.sent.append((t, origin, frame))
            if origin in (Origin.WRITE, Origin.FAILSAFE) and isinstance(frame, SetServo):
                core.commanded[frame.servo - 1] = frame.value
                if origin is Origin.WRITE and frame.servo <= 3:
                    core.fast_write = False
            elif origin is Origin.WRITE and isinstance(frame, FastWrite):
                core.commanded[:3] = list(frame.values)
                core.fast_write = True
            deadline = t + core.auto_timeout(out, ahead=len(core.in_flight))
            core.in_flight.append(_Pending(out, t, deadline))
            core._unsent.append(out)
        core.sent(r.data, t, t)

    def _noted(self, r: CaptureRecord, t: float) -> None:
        core, note = self._core, r.extra.get("note")
        if note == "link":
            state, detail = r.extra.get("state"), str(r.extra.get("detail", ""))
            if isinstance(r.extra.get("port"), str) and not core.port:
                core.port = r.extra["port"]
            if state == LinkState.CONNECTED and core.link not in _UP:
                core.link_up(t, t)
            elif state == LinkState.DISCONNECTED:
                core.link_down(detail, t, t)
            elif state == LinkState.FAULT:
                self.fault = detail
                self.events.append(LinkChanged(t, LinkState.FAULT, detail))
        elif note == "arm":
            self.arm = ArmState.ARMED if r.extra.get("state") == "ARMED" else ArmState.DISARMED
            self.events.append(ArmChanged(t, self.arm, str(r.extra.get("reason", ""))))
            core.seq += 1
        elif note == "problem":
            kind = ErrorKind.__members__.get(str(r.extra.get("kind")), ErrorKind.CONSOLE)
            core._problem(t, kind, str(r.extra.get("message", "")))

    def close(self) -> None:
        """The capture's closing record: the client stopped polling as it closed."""
        self.ended = True
        self._core.polling = False
        self._core.seq += 1

    # -- observation ------------------------------------------------------------------
    def readbacks(self) -> list[tuple[float, int | None]]:
        """(when last read, value) of each servo's read-back."""
        core = self._core
        return list(zip(core._readback_at, core.readback, strict=True))

    def snapshot(self) -> Snapshot:
        """The state the live console showed at `now`."""
        now = self.now if self.now > -math.inf else 0.0
        snap = self._core.snapshot(now, self.capture_path or None)
        shown = [
            dataclasses.replace(s, name=c.name, range=c.range, failsafe=c.failsafe)
            for s, c in zip(snap.servos, self.shown_config.servos, strict=True)
        ]
        snap = dataclasses.replace(
            snap, arm=self.arm, servos=tuple(shown), poll_hz=self.shown_config.poll_hz
        )
        if self.fault is not None:
            snap = dataclasses.replace(snap, link=LinkState.FAULT, link_detail=self.fault)
        return snap
