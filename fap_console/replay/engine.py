"""The replay engine: a capture's records fed through the client's own logic (a mirror core).

The core (`client.mirror.MirrorCore`) is driven as a passive mirror of the recorded
session. It is never armed and never asked for frames: every recorded sent frame is
put on its wire as it was sent (with the origin the capture names: poll, write,
failsafe, probe...), every received byte goes through its decoder and matching, and
deadlines expire when the link thread could first have noticed them. So values,
echoes, read-backs, control, timeouts, late replies and the error counts are the
core's own conclusions. What bytes cannot show comes from the client's notes in the
capture: the link going up and down, arming, STOP and its outcome, and the console's
refusals; those are taken as recorded.

An engine keeps only the latest events (`History`: what the console's log and traffic
pane can show), so an hour-long capture plays in flat memory; `checkpoint` and
`restore` take it to a moment without playing what lies before it.
"""

from __future__ import annotations

import dataclasses
import math
from collections import deque
from collections.abc import Callable, Iterable
from functools import lru_cache
from typing import TypeGuard

from ..capture.records import CaptureRecord, expect_codes, link_loss, shown
from ..client.matching import parse_raw
from ..client.mirror import MirrorCore
from ..client.scheduler import Origin, Outgoing
from ..config import ConsoleConfig
from ..errors import LossKind
from ..events import (
    ArmChanged,
    ClientEvent,
    FailsafeNews,
    LinkChanged,
    Problem,
    Subject,
    Traffic,
)
from ..protocol import ErrorCode, FastRead, FastWrite, ReadIn, Request, SetServo, frame_length
from ..state import ArmState, ErrorKind, LinkState, Snapshot

_ORIGINS = {o.value: o for o in Origin}
_UP = (LinkState.CONNECTED, LinkState.NO_RESPONSE)

LOG_KEPT = 500
"""Log events (all but traffic) an engine keeps: as many as the console's log shows."""
TRAFFIC_KEPT = 200
"""Traffic events an engine keeps: the traffic pane's screenful many times over (a seek
replays at least this many, so it costs little to keep it small)."""


def is_trouble(event: object) -> TypeGuard[Problem]:
    """A Problem worth an error mark: not the console's own refusals or capture trouble,
    and not the link closing when the console closed it."""
    if not isinstance(event, Problem) or event.kind in (ErrorKind.REFUSED, ErrorKind.CONSOLE):
        return False
    if event.expected:  # the answer the request was sent to get (check's bad frames)
        return False
    return event.loss is not LossKind.CLOSED


def judged_by(r: CaptureRecord, t: float) -> tuple[float, bool]:
    """The time deadlines were judged by before received bytes `r` (fed at `t`), and
    whether strictly before it: by their time, or by when the console last judged them
    before reading them if it noted that one had passed since (its "judged": the bytes
    were waiting at the port when it judged next, so they came in time)."""
    judged = r.extra.get("judged")
    if type(judged) is float and judged < t:
        return judged, False  # the console's service then judged them at that time too
    return t, True


def split_frames(data: bytes, count: int) -> list[bytes] | None:
    """`data` cut into `count` frames by their command bytes; None if it does not cut so."""
    parts, i = [], 0
    while i < len(data):
        n = frame_length(data[i])
        parts.append(data[i : i + n])
        i += n
    return parts if len(parts) == count and i == len(data) else None


@lru_cache(maxsize=4096)
def _frame(data: bytes) -> Request | None:
    # A capture repeats a few hundred distinct frames; frames are immutable values.
    return parse_raw(data)


_Sent = tuple[tuple[bytes, Request | None, Origin, frozenset[ErrorCode]], ...]
_SENT: dict[tuple[bytes, tuple[object, ...] | None, tuple[object, ...] | None], _Sent] = {}
"""What each distinct sent record put on the wire (frames, origins and what each was sent
to get are values)."""


def _sent_frames(data: bytes, names: object, expect: object = None) -> _Sent:
    """The frames a sent record's bytes hold, with why each went out and the error answers
    each was sent to get (its `expect` member, aligned with `origin`)."""
    parts = None
    if isinstance(names, list) and names and all(type(n) is str and n in _ORIGINS for n in names):
        parts = split_frames(data, len(names))
    if parts is None:
        parts = split_frames(data, len(data) // 3 or 1)
        names = None
        if parts is None or any(_frame(p) is None for p in parts):
            parts = [data]
    if not (isinstance(names, list) and isinstance(expect, list) and len(expect) == len(parts)):
        expect = [None] * len(parts)
    out = []
    for i, part in enumerate(parts):
        frame = _frame(part)
        origin = _ORIGINS[names[i]] if isinstance(names, list) else _guess_origin(frame)
        out.append((part, frame, origin, expect_codes(expect[i])))
    return tuple(out)


def sent_frames(data: bytes, extra: dict[str, object]) -> _Sent:
    """What a sent record (its bytes, its other keys) put on the wire: each frame's bytes,
    the frame, why it went and the error answers it was sent to get; remembered."""
    names, expect = extra.get("origin"), extra.get("expect")
    plain = isinstance(names, list) and all(type(n) is str for n in names)
    plain = plain and (
        expect is None or (isinstance(expect, list) and all(type(e) is str for e in expect))
    )
    key: tuple[bytes, tuple[object, ...] | None, tuple[object, ...] | None] = (
        data,
        tuple(names) if plain else None,  # type: ignore[arg-type]  # a list
        tuple(expect) if plain and expect is not None else None,  # type: ignore[arg-type]  # a list
    )
    frames = _SENT.get(key) if plain or names is None else None
    if frames is None:
        frames = _sent_frames(data, names, expect)
        if (plain or names is None) and len(_SENT) < 4096:  # a few hundred distinct sends
            _SENT[key] = frames
    return frames


def _guess_origin(frame: object) -> Origin:
    """For a capture made before sent records named their origin."""
    if isinstance(frame, FastRead | ReadIn):
        return Origin.POLL
    if isinstance(frame, SetServo | FastWrite):
        return Origin.WRITE
    return Origin.EXPLICIT


def _failsafe_news(
    note: dict[str, object],
) -> tuple[FailsafeNews | None, Subject | None, bool | None, tuple[int, ...]]:
    """What an arm note says of the failsafe (none in a capture from before it did): the
    news, whose round, and for an outcome whether it was confirmed and who refused."""
    news = _NEWS.get(str(note.get("failsafe")))
    subject = Subject.__members__.get(str(note.get("round")))
    confirmed, said = note.get("confirmed"), note.get("refused")
    refused = (
        tuple(n - 1 for n in said if type(n) is int and n > 0) if isinstance(said, list) else ()
    )
    return news, subject, confirmed if type(confirmed) is bool else None, refused


_NEWS = {n.value: n for n in FailsafeNews}


class History:
    """The latest events, numbered in the order they came: the last LOG_KEPT log events
    and the last TRAFFIC_KEPT traffic events (what a view of the console can show;
    `kept` says other numbers)."""

    def __init__(
        self,
        total: int = 0,
        log: Iterable[tuple[int, ClientEvent]] = (),
        kept: tuple[int, int] = (LOG_KEPT, TRAFFIC_KEPT),
    ) -> None:
        self.total = total
        """Events emitted so far (kept or not)."""
        self.log: deque[tuple[int, ClientEvent]] = deque(log, maxlen=kept[0])
        self.traffic: deque[tuple[int, ClientEvent]] = deque(maxlen=kept[1])

    def append(self, event: ClientEvent) -> None:
        (self.traffic if isinstance(event, Traffic) else self.log).append((self.total, event))
        self.total += 1

    def prepend_traffic(self, older: Iterable[tuple[int, ClientEvent]]) -> None:
        """Traffic events numbered before the kept ones put before them, as playing from
        further back would have kept them (a seek's traffic from before its checkpoint);
        the newest kept as ever."""
        first = self.traffic[0][0] if self.traffic else self.total
        merged = [ne for ne in older if ne[0] < first]
        merged.extend(self.traffic)
        self.traffic = deque(merged, maxlen=self.traffic.maxlen)

    def since(self, cursor: int) -> list[ClientEvent]:
        """The kept events numbered `cursor` or later, in order."""
        merged = self._after(self.log, cursor) + self._after(self.traffic, cursor)
        merged.sort(key=lambda numbered: numbered[0])
        return [e for _, e in merged]

    @staticmethod
    def _after(kept: deque[tuple[int, ClientEvent]], cursor: int) -> list[tuple[int, ClientEvent]]:
        held = list(kept)  # one step under the GIL: a seek thread may be appending
        if not held or held[-1][0] < cursor:
            return []
        if held[0][0] >= cursor:
            return held
        return [ne for ne in held if ne[0] >= cursor]

    def events(self) -> list[ClientEvent]:
        """Every kept event, in order."""
        return self.since(0)


@dataclasses.dataclass(frozen=True)
class EngineState:
    """An engine at a moment but for its mirror core's bytes (`ReplayEngine.checkpoint`):
    what a checkpoint holds in memory, its core's bytes kept apart (checkpoints.py)."""

    arm: ArmState
    fault: str | None
    now: float
    last: float
    fed: int
    ended: bool
    events: int
    """Events emitted before this moment."""


class ReplayEngine:
    """One pass through a capture, forward only; `advance(t)` plays it up to time `t`.

    Events go to `sink` if one is given (the indexer's), else to `history`; `on_sent`
    is told of every frame sent, with why it went."""

    def __init__(
        self,
        config: ConsoleConfig,
        port: str = "",
        capture_path: str = "",
        sink: Callable[[ClientEvent], None] | None = None,
        on_sent: Callable[[float, Origin, Request | None], None] | None = None,
        kept: tuple[int, int] = (LOG_KEPT, TRAFFIC_KEPT),
    ) -> None:
        self.config = dataclasses.replace(config, poll_hz=0.0, probe_hz=0.0)
        self.shown_config = config
        self.capture_path = capture_path
        self.kept = kept
        self.history = History(kept=kept)
        self._sink = sink
        self._on_sent = on_sent
        """Told of every frame sent (the plots' commanded values)."""
        # A mirror waits for nothing: a boot read in the capture is one more recorded frame.
        mirror = dataclasses.replace(self.config, boot_wait=0.0)
        self._core = MirrorCore(mirror, self._emit, port, recorded_polling=config.poll_hz > 0)
        self.arm = ArmState.DISARMED
        self.fault: str | None = None
        self.now = -math.inf
        """Capture time played up to."""
        self._last = -math.inf
        """Time of the last record fed (records are fed in time order)."""
        self.fed = 0
        """Records fed so far."""
        self.ended = False
        self.emitted = 0
        """Events emitted so far."""
        self._closing = False

    def _emit(self, event: ClientEvent) -> None:
        if self._closing and isinstance(event, Problem):
            return  # the console closed the port: no error to log (the link's change is)
        self.emitted += 1
        if self._sink is not None:
            self._sink(event)
        else:
            self.history.append(event)

    @property
    def port(self) -> str:
        return self._core.port

    # -- checkpoints ----------------------------------------------------------------------
    def checkpoint(self) -> tuple[bytes, EngineState]:
        """The mirror core's bytes, and the rest of the engine."""
        return self._core.checkpoint(), EngineState(
            self.arm,
            self.fault,
            self.now,
            self._last,
            self.fed,
            self.ended,
            self.emitted,
        )

    def restore(
        self, core: bytes, state: EngineState, log: Iterable[tuple[int, ClientEvent]] = ()
    ) -> None:
        """Be the engine `checkpoint` gave `core` and `state` of; `log` the log events
        before it, numbered."""
        self._core = MirrorCore.restore(core, self._emit)
        self.arm, self.fault, self.now, self._last = state.arm, state.fault, state.now, state.last
        self.fed, self.ended, self.emitted = state.fed, state.ended, state.events
        self.history = History(state.events, log, self.kept)

    # -- feeding ----------------------------------------------------------------------
    def feed(self, records: Iterable[CaptureRecord]) -> None:
        for record in records:
            self.feed_one(record)

    def feed_one(self, r: CaptureRecord) -> None:
        t = max(r.t, self._last)  # a note stamped a moment before the bytes it follows
        self.fed += 1
        core = self._core
        if r.data:
            if core.link is LinkState.CONNECTING:
                core.link_up(t)  # a capture with no link notes (an older console's)
            if r.dir == "tx":
                core.expire_until(t, strict=False)  # service() runs before every write
                self._sent(r, t)
            else:
                core.expire_until(*judged_by(r, t))
                core.received(r.data, t)
        else:
            core.expire_until(t)
            self._noted(r, t)
        self._last = self.now = t

    def advance(self, t: float, ahead: CaptureRecord | None = None) -> None:
        """Play on to time `t` with no record: deadlines that fall due expire, but those the
        next record (`ahead`) says were judged only after it came (`judged_by`)."""
        if t > self.now:
            until = t
            if ahead is not None and ahead.data and ahead.dir == "rx":
                until = min(t, judged_by(ahead, max(ahead.t, self._last))[0])
            # As strict as before a record: seek and play agree.
            self._core.expire_until(until, strict=until == t)
            self.now = t

    def _sent(self, r: CaptureRecord, t: float) -> None:
        core = self._core
        for data, frame, origin, expected in sent_frames(r.data, r.extra):
            core.put_on_wire(Outgoing(origin, frame, data, expect=expected), t)
            if self._on_sent is not None:
                self._on_sent(t, origin, frame)
        core.sent(r.data, t)

    def _noted(self, r: CaptureRecord, t: float) -> None:
        # What a note says reaches the screen: its control characters as escapes.
        core, note = self._core, r.extra.get("note")
        if note == "link":
            state, detail = r.extra.get("state"), shown(str(r.extra.get("detail", "")))
            if isinstance(r.extra.get("port"), str) and not core.port:
                core.name_port(shown(r.extra["port"]))
            if state == LinkState.CONNECTED and core.link not in _UP:
                core.link_up(t)
            elif (loss := link_loss(r.extra)) is LossKind.CLOSED:
                self._closing = True
                try:
                    core.closed_down(t)
                finally:
                    self._closing = False
            elif loss is not None:
                core.link_down(detail, t, loss)
            elif state == LinkState.FAULT:
                self.fault = detail
                self._emit(LinkChanged(t, LinkState.FAULT, detail))
        elif note == "arm":
            self.arm = ArmState.ARMED if r.extra.get("state") == "ARMED" else ArmState.DISARMED
            reason = shown(str(r.extra.get("reason", "")))
            self._emit(ArmChanged(t, self.arm, reason, *_failsafe_news(r.extra)))
            core.changed()
        elif note == "problem":
            kind = ErrorKind.__members__.get(str(r.extra.get("kind")), ErrorKind.CONSOLE)
            core.noted_problem(t, kind, shown(str(r.extra.get("message", "")), 400))

    def close(self) -> None:
        """The capture's closing record: the client stopped polling as it closed."""
        self.ended = True
        self._core.recorded_polling(False, self.now)
        self._core.changed()

    # -- observation ------------------------------------------------------------------
    def quiet_before(self, r: CaptureRecord) -> bool:
        """Is no exchange under way just before `r` (not fed yet) is? The deadlines due by
        then expire, as feeding it would expire them. A capture cut there replays with
        no reply that answers nothing."""
        if r.data and r.dir == "rx":
            at, strict = judged_by(r, max(r.t, self._last))
            return self.quiet_at(at, sending=not strict)
        return self.quiet_at(r.t, sending=bool(r.data) and r.dir == "tx")

    def quiet_at(self, t: float, sending: bool = False, late: bool = True) -> bool:
        """Is no exchange under way at `t` (after what was fed)? The deadlines due by then
        expire (at `t` too if a request is `sending` then, as the client's service does);
        `late` False: a late reply that may still come does not count. A capture cut
        there neither opens on a reply to nothing nor closes on a request still
        awaiting its reply."""
        t = max(t, self._last)
        self._core.expire_until(t, strict=not sending)
        return self._core.quiet(t, late)

    def readbacks(self) -> list[tuple[float, int | None]]:
        """(when last read, value) of each servo's read-back."""
        core = self._core
        return list(zip(core.readback_times(), core.readback, strict=True))

    @property
    def tx_frames(self) -> int:
        return self._core.tx_frames

    @property
    def rx_frames(self) -> int:
        return self._core.rx_frames

    def error_counts(self) -> dict[ErrorKind, int]:
        return self._core.errors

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
