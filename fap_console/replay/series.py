"""The data behind a plot: per servo, what was commanded, echoed and read back, over time;
who had control when; where the errors and the link's gaps were. Taken from one replay
of the capture, streamed, so the values are the client's own conclusions (a read reply
is the servo's whose read it answered).

Each series is reduced to what an image `columns` wide can show as it is read: per
column of time its first, lowest, highest and last point (drawn, that is the same
picture as every point), so a plot's memory does not grow with the capture. Every
control change is kept; errors are kept one per column.
"""

from __future__ import annotations

import math
import os
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, cast

from ..capture.records import (
    END_KEY,
    BadLine,
    CaptureRecord,
    RecordBlock,
    Said,
    TimeBack,
    is_closing,
    link_loss,
    shown,
)
from ..client import messages
from ..client.control import refusal_counted_apart
from ..client.latency import EXCESS, SAMPLES, LatencyAdvisor, usb_device, wire_time
from ..client.matching import Matcher, reply_length
from ..client.scheduler import Origin, Outgoing
from ..config import ConsoleConfig
from ..errors import LossKind
from ..events import ClientEvent, ControlChanged, LinkChanged, Problem, Traffic
from ..protocol import (
    SERVO_COUNT,
    ErrorCode,
    ErrorReply,
    FastRead,
    FastReadReply,
    FastWrite,
    FastWriteEcho,
    ReadIn,
    ReadInReply,
    ReplyDecoder,
    Request,
    ServoEcho,
    SetServo,
    echo_of,
)
from ..state import Control, ErrorKind, LinkState
from .engine import ReplayEngine, is_trouble, sent_frames
from .source import CaptureSource

COMMANDING = (Origin.WRITE, Origin.FAILSAFE, Origin.EXPLICIT)
"""Frames that command a value; a probe only re-sends one the board holds."""

COLUMNS = 1000
"""Columns of time a plot is reduced to (a 10-inch figure at 100 dpi)."""

VECTORISED = True
"""The lean pass takes runs of plain exchanges at once with numpy, where numpy is there
(the tests run it both ways: the same data)."""

_POINT = tuple[float, int]


class Series:
    """Points (seconds from the start, value) reduced to per-column first, low, high and
    last as they come; the columns widen (two merged into one) as the capture grows."""

    def __init__(self, columns: int = COLUMNS, width: float = 0.001) -> None:
        self.columns = columns
        self.width = width
        """Seconds of time a column holds."""
        self._cells: dict[int, list[_POINT]] = {}
        self.count = 0
        """Points added (before the reduction)."""

    def add(self, t: float, v: int) -> None:
        self.count += 1
        key = int(t // self.width)
        cell = self._cells.get(key)
        if cell is None:
            self._cells[key] = [(t, v), (t, v), (t, v), (t, v)]
            if len(self._cells) > 2 * self.columns:
                self._widen()
            return
        cell[3] = (t, v)
        if v < cell[1][1]:
            cell[1] = (t, v)
        if v > cell[2][1]:
            cell[2] = (t, v)

    def extend(self, points: list[_POINT]) -> None:
        """`add` each of `points` in turn (the same cells, in a tighter loop)."""
        self.count += len(points)
        cells, width, most = self._cells, self.width, 2 * self.columns
        at, cell = None, None
        for p in points:
            key = int(p[0] // width)
            if key != at:
                cell = cells.get(key)
                if cell is None:
                    cells[key] = [p, p, p, p]
                    at = None  # (the next point looks its cell up)
                    if len(cells) > most:
                        self._widen()
                        cells, width = self._cells, self.width
                    continue
                at = key
            assert cell is not None
            v = p[1]
            cell[3] = p
            if v < cell[1][1]:  # (the lowest is never above the highest: one or neither)
                cell[1] = p
            elif v > cell[2][1]:
                cell[2] = p

    def extend_arrays(self, t: Any, v: Any) -> None:
        """`add` each point of `t` and `v` (numpy arrays of seconds and values, `t` in time
        order, after every point added before) in turn: the same cells and width, each
        column's first, lowest, highest and last found with numpy.

        The columns the points fill are counted at the width the adds would end at (the
        narrowest width, doubled from this one, that holds the cells already kept and the
        new ones in 2 x `columns`): a point's column at twice the width is its column at
        the width halved (floor division is exact), so adding at the narrower width and
        merging gives these cells."""
        import numpy as np

        n = len(t)
        if not n:
            return
        cells = self._cells
        keys = np.floor_divide(t, self.width).astype(np.int64)
        top = max(cells) if cells else None
        if top is not None and int(keys[0]) < top:
            for p in zip(t.tolist(), v.tolist(), strict=True):  # (never in time order here)
                self.add(*p)
            return
        most = 2 * self.columns
        while True:
            distinct = 1 + int(np.count_nonzero(keys[1:] != keys[:-1]))
            if distinct + len(cells) - (top == int(keys[0])) <= most:
                break
            self._halve()
            cells, top = self._cells, max(self._cells) if self._cells else None
            keys = np.floor_divide(t, self.width).astype(np.int64)
        self.count += n
        starts = np.flatnonzero(np.concatenate(([True], keys[1:] != keys[:-1])))
        ends = np.append(starts[1:], n) - 1
        low = np.minimum.reduceat(v, starts)
        high = np.maximum.reduceat(v, starts)
        sizes = np.diff(np.append(starts, n))
        # The first point of each column at its lowest (highest) value, as `add` keeps it.
        at_low = np.flatnonzero(v == np.repeat(low, sizes))
        at_high = np.flatnonzero(v == np.repeat(high, sizes))
        lows = at_low[np.searchsorted(at_low, starts)]
        highs = at_high[np.searchsorted(at_high, starts)]
        picked = np.concatenate((starts, lows, highs, ends))
        points = list(zip(t[picked].tolist(), v[picked].tolist(), strict=True))  # (Python's types)
        m = len(starts)
        for key, first, low_p, high_p, last in zip(
            keys[starts].tolist(), points[:m], points[m : 2 * m], points[2 * m : 3 * m],
            points[3 * m :], strict=True,
        ):  # fmt: skip
            cell = cells.get(key)
            if cell is None:
                cells[key] = [first, low_p, high_p, last]
                continue
            cell[3] = last
            if low_p[1] < cell[1][1]:
                cell[1] = low_p
            if high_p[1] > cell[2][1]:
                cell[2] = high_p

    def _widen(self) -> None:
        while len(self._cells) > 2 * self.columns:
            self._halve()

    def _halve(self) -> None:
        """Twice the width: each two columns merged into one."""
        self.width *= 2
        merged: dict[int, list[_POINT]] = {}
        for key in sorted(self._cells):
            cell = self._cells[key]
            into = merged.get(key // 2)
            if into is None:
                merged[key // 2] = cell
                continue
            into[3] = cell[3]
            if cell[1][1] < into[1][1]:
                into[1] = cell[1]
            if cell[2][1] > into[2][1]:
                into[2] = cell[2]
        self._cells = merged

    def points(self) -> list[_POINT]:
        """The kept points in time order (each at most once)."""
        out: list[_POINT] = []
        for key in sorted(self._cells):
            for p in sorted(set(self._cells[key])):
                out.append(p)
        return out

    @property
    def t(self) -> list[float]:
        return [p[0] for p in self.points()]

    @property
    def v(self) -> list[int]:
        return [p[1] for p in self.points()]


@dataclass
class ServoSeries:
    number: int
    name: str
    commanded: Series = field(default_factory=Series)
    echoed: Series = field(default_factory=Series)
    readback: Series = field(default_factory=Series)


@dataclass(frozen=True)
class Band:
    start: float
    end: float
    control: Control


@dataclass
class PlotData:
    path: str
    port: str
    start: float
    """Unix time of the first record; the series count seconds from it."""
    seconds: float
    servos: list[ServoSeries]
    bands: list[Band]
    errors: list[tuple[float, str]]
    gaps: list[tuple[float, float]] = field(default_factory=list)
    """(from, to) seconds the link was down: no line is drawn across them."""
    bad: Counter[str] = field(default_factory=Counter)
    """Lines skipped, by why."""
    backs: int = 0
    """Records stamped before the record above them."""
    first_back: int | None = None


class _Collect:
    """Takes the engine's events and sent frames as the capture plays."""

    def __init__(self, servos: list[ServoSeries], start: float) -> None:
        self.servos = servos
        self.start = start
        self.control, self.since = Control.UNKNOWN, 0.0
        self.bands: list[Band] = []
        self.errors: dict[int, tuple[float, str]] = {}
        self.error_width = 0.001
        self.gaps: list[tuple[float, float]] = []
        self.down_since: float | None = None
        self.read_reply = False
        self.bad: Counter[str] = Counter()
        self.backs = 0
        self.first_back: int | None = None

    def event(self, ev: ClientEvent) -> None:
        t = ev.t - self.start
        if isinstance(ev, Traffic):
            if ev.dir != "rx":
                return
            frame = ev.frame
            if isinstance(frame, ServoEcho):
                self.servos[frame.servo - 1].echoed.add(t, frame.value)
            elif isinstance(frame, FastWriteEcho):
                for i, v in enumerate(frame.values):
                    self.servos[i].echoed.add(t, v)
            elif isinstance(frame, ReadInReply | FastReadReply):
                self.read_reply = True
        elif isinstance(ev, ControlChanged):
            if t > self.since:
                self.bands.append(Band(self.since, t, self.control))
            self.control, self.since = ev.new, t
        elif isinstance(ev, Problem) and is_trouble(ev):
            self._error(t, ev.message)
        elif isinstance(ev, LinkChanged):
            if ev.state is LinkState.DISCONNECTED and self.down_since is None:
                self.down_since = t
            elif ev.state is LinkState.CONNECTED and self.down_since is not None:
                self.gaps.append((self.down_since, t))
                self.down_since = None

    def finish(self, end: float) -> tuple[list[Band], list[tuple[float, str]]]:
        """Close what is open at the capture's `end` (a link down, the last control band);
        the bands and the errors, in time order."""
        if self.down_since is not None and end > self.down_since:
            self.gaps.append((self.down_since, end))  # down to the capture's end
        if end > self.since or not self.bands:
            self.bands.append(Band(self.since, max(end, self.since), self.control))
        return self.bands, [self.errors[k] for k in sorted(self.errors)]

    def flaw(self, item: BadLine | TimeBack) -> None:
        """A bad line (one cut off mid-write at the file's end is no flaw) or time going back."""
        if isinstance(item, BadLine):
            if not (item.cut_off and item.looks_like_record):
                self.bad[item.why] += 1
        else:
            self.backs += 1
            self.first_back = self.first_back or item.number

    def _error(self, t: float, message: str) -> None:
        key = int(t // self.error_width)
        self.errors.setdefault(key, (t, message))
        if len(self.errors) > 2 * COLUMNS:
            self.error_width *= 2
            merged: dict[int, tuple[float, str]] = {}
            for k in sorted(self.errors):
                merged.setdefault(k // 2, self.errors[k])
            self.errors = merged

    def sent(self, t: float, origin: Origin, frame: Request | None) -> None:
        if origin not in COMMANDING:
            return
        t -= self.start
        if isinstance(frame, SetServo):
            self.servos[frame.servo - 1].commanded.add(t, frame.value)
        elif isinstance(frame, FastWrite):
            for i, v in enumerate(frame.values):
                self.servos[i].commanded.add(t, v)


def plot_data(source: CaptureSource, config: ConsoleConfig) -> PlotData:
    """The plot of `source`: from the lean pass (`lean_plot_data`), or, where it meets what
    only the mirror core can say, from a replay through the core (`core_plot_data`)."""
    try:
        return lean_plot_data(source, config)
    except NotPlain:
        return core_plot_data(source, config)


def core_plot_data(source: CaptureSource, config: ConsoleConfig) -> PlotData:
    """Replay `source` once, streamed, sampling every servo value as the console learnt it."""
    servos = [ServoSeries(i + 1, config.servos[i].name) for i in range(SERVO_COUNT)]
    start = source.start
    collect = _Collect(servos, start)
    engine = ReplayEngine(
        config, capture_path=os.fspath(source.path), sink=collect.event, on_sent=collect.sent
    )
    seen = [t for t, _ in engine.readbacks()]
    last = start
    for item in source.lines(final=True):
        if isinstance(item, CaptureRecord):
            if is_closing(item):
                break
            engine.feed_one(item)
            last = item.t
            if collect.read_reply:
                collect.read_reply = False
                for i, (t, value) in enumerate(engine.readbacks()):
                    if t != seen[i] and value is not None:
                        seen[i] = t
                        servos[i].readback.add(t - start, value)
        elif isinstance(item, BadLine | TimeBack):
            collect.flaw(item)
    end = last - start
    bands, errors = collect.finish(end)
    port = engine.port.split("?", 1)[0]
    return PlotData(
        str(Path(source.path)), port, start, end, servos, bands, errors, collect.gaps,
        collect.bad, collect.backs, collect.first_back,
    )  # fmt: skip


# -- the lean pass ------------------------------------------------------------------------
class NotPlain(Exception):
    """The lean pass met what only the mirror core can say: a deadline passed (a timeout),
    bytes that made no frame, a reply that is not the oldest request's own answer (late,
    unmatched, lost ones, a wrong echo, a sync's error frame), raw bytes sent."""


_NEVER = math.inf
_WRITE, _READ_IN, _FAST_READ = 0, 1, 2
"""What a request on the wire wants: its echo, a 0x04 reply, a 0x06 reply."""
_ECHO, _READ, _ERROR, _OTHER = 0, 1, 2, 3
"""What a reply is: an echo, a read's reply, an error frame, skipped bytes."""

_Request = tuple[Outgoing, int, object, tuple[tuple[int, int], ...], int, int, float, float]
"""One frame of a sent record: (the frame as the core puts it on the wire, what it wants,
the echo's bytes it wants or the servo index it reads, the values it commands as
(servo index, value), its bytes, its reply's bytes, its timeout alone on the wire, the
wire time of it and its reply as the latency advisor counts it)."""
_Reply = tuple[int, tuple[tuple[int, int], ...], object, object]
"""One reply: (what it is, the (servo index, value) it says, its bytes (an echo) or
value (a 0x04 reply), the decoder's event)."""


def _request(
    part: bytes, frame: Request | None, origin: Origin, expect: Any, timeouts: Matcher
) -> _Request | None:
    commands: tuple[tuple[int, int], ...] = ()
    want: object = None
    if isinstance(frame, SetServo | FastWrite):
        kind, want = _WRITE, echo_of(frame).encode()
        commands = (
            ((frame.servo - 1, frame.value),)
            if isinstance(frame, SetServo)
            else tuple(enumerate(frame.values))
        )
    elif isinstance(frame, ReadIn):
        kind, want = _READ_IN, frame.index
    elif isinstance(frame, FastRead):
        kind = _FAST_READ
    else:
        return None  # raw bytes: any reply answers them
    out = Outgoing(origin, frame, part, expect=expect)
    alone = timeouts.auto_timeout(out)  # the deadline the core gives it, alone on the wire
    if origin not in COMMANDING:
        commands = ()
    size, reply = len(part), reply_length(frame)
    wire = wire_time(size, reply, timeouts.baud) if timeouts.baud > 0 else 0.0
    return (out, kind, want, commands, size, reply, alone, wire)


def _requests(data: bytes, extra: dict[str, Any], timeouts: Matcher) -> tuple[_Request, ...] | None:
    """The frames of a sent record as the lean pass takes them; None for raw bytes."""
    out = []
    for part, frame, origin, expect in sent_frames(data, extra):
        request = _request(part, frame, origin, expect, timeouts)
        if request is None:
            return None
        out.append(request)
    return tuple(out)


def _reply(ev: object) -> _Reply:
    if isinstance(ev, ServoEcho):
        return (_ECHO, ((ev.servo - 1, ev.value),), ev.encode(), ev)
    if isinstance(ev, FastWriteEcho):
        return (_ECHO, tuple(enumerate(ev.values)), ev.encode(), ev)
    if isinstance(ev, ReadInReply):
        return (_READ, (), ev.value, ev)
    if isinstance(ev, FastReadReply):
        return (_READ, tuple(enumerate(ev.values)), None, ev)
    if isinstance(ev, ErrorReply):
        return (_ERROR, (), None, ev)
    return (_OTHER, (), None, ev)


def lean_plot_data(source: CaptureSource, config: ConsoleConfig) -> PlotData:
    """What `core_plot_data` makes of `source`, in one pass that takes each record as the
    mirror core takes it on its plain path: each request answered in order by its own
    reply before its deadline (the one the core gives it), the control word from the
    echoes, the refusals and the read-backs (a hand-back adopts them), the latency
    advisor's line, the link's notes and the noted problems. Anything off that path
    raises NotPlain (the caller plays the capture through the core instead); a property
    test holds the two to the same data. The common record (bytes received, fewer than
    a frame) costs a few steps; what an empty decoder makes of a run of bytes is
    remembered."""
    servos = [ServoSeries(i + 1, config.servos[i].name) for i in range(SERVO_COUNT)]
    start = source.start
    collect = _Collect(servos, start)
    event = collect.event
    baud = config.baud
    timeouts = Matcher(baud)
    advisor = LatencyAdvisor(baud, usb_device(""))  # the mirror's core has no port
    streak = 0
    advising = baud > 0
    """Round trips in a row the advisor holds as over the wire (its SAMPLES at most)."""
    # Points are handed to the series a block at a time (`Series.extend`).
    commanded: list[list[tuple[float, int]]] = [[] for _ in servos]
    echoed: list[list[tuple[float, int]]] = [[] for _ in servos]
    readback: list[list[tuple[float, int]]] = [[] for _ in servos]
    pending = [
        (points, series)
        for lists, kind in ((commanded, "commanded"), (echoed, "echoed"), (readback, "readback"))
        for points, series in zip(lists, (getattr(s, kind) for s in servos), strict=True)
    ]

    fast: list[list[tuple[Any, Any]]] = [[] for _ in pending]
    """Points of the plain exchanges taken at once (`_Exchanges.take`), as numpy arrays of
    times and values, per series (`pending`'s order), after that series' points above."""
    fast_sizes = [0] * len(pending)

    def fast_points(k: int, t: Any, v: Any) -> None:
        """Points `t`, `v` (arrays) for the series `pending[k]`, after those held for it."""
        points = pending[k][0]
        if points:
            fast[k].append(_arrays(points))
            points.clear()
        fast[k].append((t, v))
        fast_sizes[k] += len(t)

    def hand_over(final: bool = False) -> None:
        for k, (points, series) in enumerate(pending):
            parts = fast[k]
            if parts:
                if points:
                    parts.append(_arrays(points))
                    points.clear()
                if final or fast_sizes[k] >= _HAND_OVER:  # (a few hand-overs an hour)
                    series.extend_arrays(*_joined(parts))
                    parts.clear()
                    fast_sizes[k] = 0
            elif points:
                series.extend(points)
                points.clear()

    seen = [-math.inf] * SERVO_COUNT
    rb_t = [-math.inf] * SERVO_COUNT
    rb_v: list[int | None] = [None] * SERVO_COUNT
    expected: list[int | None] = [None] * SERVO_COUNT
    """The value the board holds as the last echo said (None: not known)."""
    adopt: set[int] = set()
    """Servos whose next read-back is adopted (control came back from the safety pilot)."""
    link_state, link_detail, port = LinkState.CONNECTING, "", ""
    ctl = known = Control.UNKNOWN
    """Who has control; the last of it but UNKNOWN (a hand-back can go through UNKNOWN)."""
    flight: list[tuple[float, float, bool, _Request]] = []
    """(deadline, sent at, alone on the wire, the request) of each request on the wire,
    oldest first."""
    oldest = _NEVER
    """The deadline of the oldest request on the wire."""
    decoder = ReplyDecoder()
    held = bytearray()
    """Bytes received and not yet fed: fewer than the decoder wants (fed, no event)."""
    want = decoder.wanted
    empty = True
    """The decoder holds nothing."""
    memo: dict[bytes, list[_Reply]] = {}
    """What an empty decoder makes of each distinct run of bytes that leaves it empty."""
    ahead: dict[tuple[int, int, int], float] = {}
    code_of: dict[int, int] = {}
    """Each distinct `said` of the reader's blocks, by its id: its number here."""
    what_by_code: list[object] = []
    """What each of them is (`what_of`): bytes received, a sent record's requests, a note."""
    kept: list[Said] = []
    """Those `said`s, kept: an id stays its own."""
    exchanges = _Exchanges.made(timeouts.baud)
    """The plain exchanges of a block, found at once (None without numpy)."""
    last = start
    up = False
    """The core's link is no longer CONNECTING (never again once it is up)."""

    def control(t: float, new: Control) -> None:
        """ControlRules.set_control, as far as the plot can tell."""
        nonlocal ctl, known
        old = ctl
        if new is old:
            return
        before = known
        if new is not Control.UNKNOWN:
            known = new
        ctl = new
        event(ControlChanged(t, old, new))
        if before is Control.SAFETY_PILOT and new is Control.AUTOPILOT:
            adopt.update(range(SERVO_COUNT))  # control came back: adopt what the board reports

    def link(t: float, new: LinkState, detail: str, loss: LossKind | None = None) -> None:
        nonlocal link_state, link_detail
        if new is not link_state or detail != link_detail:
            link_state, link_detail = new, detail
            event(LinkChanged(t, new, detail, loss))

    def link_up(t: float) -> None:
        nonlocal decoder, want, empty
        decoder, want, empty = ReplyDecoder(), 3, True
        held.clear()
        link(t, LinkState.CONNECTED, "")

    def link_down(t: float, detail: str, loss: LossKind) -> None:
        nonlocal oldest, known, decoder, want, empty
        flight.clear()
        oldest = _NEVER
        decoder, want, empty = ReplyDecoder(), 3, True
        held.clear()
        adopt.clear()
        for i in range(SERVO_COUNT):
            expected[i] = None
        control(t, Control.UNKNOWN)
        known = Control.UNKNOWN
        if link_state is not LinkState.DISCONNECTED and loss is not LossKind.CLOSED:
            event(Problem(t, ErrorKind.DISCONNECT, detail, loss=loss))
        link(t, LinkState.DISCONNECTED, detail, loss)

    def noted(t: float, extra: dict[str, Any]) -> None:
        nonlocal port
        note = extra.get("note")
        if note == "link":
            new, detail = extra.get("state"), shown(str(extra.get("detail", "")))
            if isinstance(extra.get("port"), str) and not port:
                port = shown(extra["port"])
            if new == LinkState.CONNECTED and link_state not in _LINK_UP:
                link_up(t)
            elif (loss := link_loss(extra)) is LossKind.CLOSED:
                link_down(t, LossKind.CLOSED.value, loss)
            elif loss is not None:
                link_down(t, detail, loss)
        elif note == "problem":
            kind = ErrorKind.__members__.get(str(extra.get("kind")), ErrorKind.CONSOLE)
            event(Problem(t, kind, shown(str(extra.get("message", "")), 400)))

    def sent(t: float, requests: tuple[_Request, ...]) -> None:
        nonlocal oldest
        tt = t - start
        for request in requests:
            out, _, _, commands, size, reply, timeout, _ = request
            if flight:
                key = (size, reply, len(flight))  # all the core's deadline depends on
                known_timeout = ahead.get(key)
                if known_timeout is None:
                    known_timeout = ahead[key] = timeouts.auto_timeout(out, len(flight))
                timeout = known_timeout
            flight.append((t + timeout, t, not flight, request))
            for i, v in commands:
                commanded[i].append((tt, v))
        oldest = flight[0][0]

    def answered(t: float, replies: list[_Reply]) -> None:
        """Act on `replies` (fed at `t`) as the core's matching and rules do."""
        nonlocal oldest, streak
        tt = t - start
        read = False
        for what, pairs, said, ev in replies:
            if what == _OTHER or not flight:
                raise NotPlain  # skipped bytes; a reply with nothing on the wire
            p = flight[0]
            request = p[3]
            if what == _ECHO:
                if request[1] != _WRITE or request[2] != said:
                    raise NotPlain  # not the oldest request's echo
                for i, v in pairs:
                    echoed[i].append((tt, v))
            elif what == _READ:
                if said is not None:  # a 0x04 reply
                    if request[1] != _READ_IN:
                        raise NotPlain
                    pairs = ((cast(int, request[2]), cast(int, said)),)  # (servo index, value)
                elif request[1] != _FAST_READ:
                    raise NotPlain
                read = True
            else:
                out = request[0]
                # It answers the oldest request, but a sync's (it could be a late one's),
                # and a 0xFE only a servo command's (nothing else is refused).
                assert isinstance(ev, ErrorReply)
                refused = ev.kind is ErrorCode.SAFETY_PILOT
                if out.origin is Origin.SYNC or (refused and request[1] != _WRITE):
                    raise NotPlain
                del flight[0]
                oldest = flight[0][0] if flight else _NEVER
                board_error(t, out, ev)
                continue
            del flight[0]
            oldest = flight[0][0] if flight else _NEVER
            if p[2] and advisor.note is None and baud > 0:  # alone: the advisor's sample
                rtt = t - p[1]
                over = rtt - request[7] > EXCESS
                if over or streak:  # else it would clear what it holds: nothing
                    streak = min(streak + 1, SAMPLES) if over else 0
                    advice = advisor.add(rtt, request[4], request[5])
                    if advice is not None:
                        event(Problem(t, ErrorKind.SLOW, advice))
            if what == _ECHO:
                for i, v in pairs:
                    expected[i] = v
                if adopt:
                    adopt.difference_update(i for i, _ in pairs)
                if ctl is not Control.AUTOPILOT:
                    control(t, Control.AUTOPILOT)
            else:
                for i, v in pairs:
                    rb_t[i], rb_v[i] = t, v
                    if i in adopt and ctl is Control.AUTOPILOT:
                        adopt.discard(i)
                        expected[i] = v
                    elif expected[i] is not None and v != expected[i]:
                        # In AUTO a read-back is what the board holds: the stick moved it.
                        control(t, Control.SAFETY_PILOT)
        if read:
            for i in range(SERVO_COUNT):
                value = rb_v[i]
                if rb_t[i] != seen[i] and value is not None:
                    seen[i] = rb_t[i]
                    readback[i].append((rb_t[i] - start, value))

    def board_error(t: float, out: Outgoing, reply: ErrorReply) -> None:
        """ControlRules.board_error: the board's error answer to `out`."""
        kind = _ERROR_KINDS.get(reply.kind, ErrorKind.UNKNOWN_CODE)
        asked = messages.what(out.frame, out.data)
        expected = reply.kind in out.expect
        if reply.kind is not ErrorCode.SAFETY_PILOT:
            event(Problem(t, kind, messages.board_error(reply.label, asked), expected))
            return
        if not refusal_counted_apart(out.origin, ctl):
            whose = "failsafe " if out.origin is Origin.FAILSAFE else ""
            event(Problem(t, kind, messages.refused(whose, asked), expected))
        control(t, Control.SAFETY_PILOT)

    def feed(chunk: bytes) -> list[_Reply]:
        """What the decoder makes of `chunk` (as many bytes as it wants, or more)."""
        nonlocal want, empty
        was_empty = empty
        replies = [_reply(ev) for ev in decoder.feed(chunk)]
        empty = decoder.pending == 0
        want = decoder.wanted
        if was_empty and empty and len(memo) < 4096:
            memo[chunk] = replies
        return replies

    def one(t: float, said: Said, requests: tuple[_Request, ...] | None) -> None:
        """A record the slow way (a note, a sent record before the link is up, a record
        read on its own line)."""
        direction, data, extra = said
        if data:
            if link_state is LinkState.CONNECTING:
                link_up(t)
            if direction == "tx":
                if t >= oldest:
                    raise NotPlain
                if requests is None:
                    requests = _requests(data, extra, timeouts)
                    if requests is None:
                        raise NotPlain  # raw bytes sent
                sent(t, requests)
                return
            if t > oldest:
                raise NotPlain
            held.extend(data)
            if len(held) >= want:
                chunk = bytes(held)
                held.clear()
                replies = memo.get(chunk) if empty else None
                if replies is None:
                    replies = feed(chunk)
                if replies:
                    answered(t, replies)
            return
        if t > oldest:
            raise NotPlain
        noted(t, extra)

    def what_of(said: Said) -> object:
        """What the lean pass takes a block's `said` for: bytes received, the requests of a
        sent record, or a note."""
        direction, data, extra = said
        if not data:
            return _NOTE
        what = data if direction == "rx" else _requests(data, extra, timeouts)
        if what is None:
            raise NotPlain  # raw bytes sent
        return what

    def code(said: Said) -> int:
        """A number for a `said` not seen before (`what_by_code`'s index)."""
        what = what_of(said)
        kept.append(said)
        what_by_code.append(what)
        if exchanges is not None:
            exchanges.add(said, what)
        return len(what_by_code) - 1

    lines = source.lines(final=True)
    closed = False
    with lines.open() as f:
        for item in lines.read_blocks(f):
            if type(item) is RecordBlock:
                # A block's records are in time order, from the time of the last record
                # read on: none is read at an earlier record's time.
                ts, saids = item.t, item.said
                maybe = list(map(code_of.get, map(id, saids)))
                if None in maybe:
                    for i, known_code in enumerate(maybe):
                        if known_code is None:
                            said = saids[i]
                            known_code = code_of.get(id(said))
                            if known_code is None:
                                known_code = code_of[id(said)] = code(said)
                            maybe[i] = known_code
                codes = cast(list[int], maybe)
                n = len(ts)
                found = exchanges.find(codes, ts) if exchanges else None
                sent_at = [] if found is None else found.sent_at
                units = len(sent_at)
                u = pos = 0
                while pos < n:
                    if u < units and pos == sent_at[u]:
                        assert found is not None
                        advised = advising and advisor.note is None
                        if (
                            up and not flight and not held and empty and want == 3
                            and ctl is Control.AUTOPILOT and not (advised and streak)
                        ):  # fmt: skip
                            # Plain exchanges from here, as the common record's path below
                            # takes each of them: at once.
                            r = found.run_end(u, advised)
                            if r >= u:
                                pos = found.take(u, r, start, fast_points, expected, adopt)
                                last = ts[pos - 1]
                                u = r + 1
                                continue
                        stop = found.done_at[u] + 1  # this one the record's way
                        u += 1
                    else:
                        stop = sent_at[u] if u < units else n
                    for t, what, said in zip(
                        ts[pos:stop], map(what_by_code.__getitem__, codes[pos:stop]),
                        saids[pos:stop], strict=True,
                    ):  # fmt: skip
                        if not up:  # the core's link comes up with the first bytes or note
                            if not said[1] and END_KEY in said[2]:
                                closed = True
                                break  # the closing record
                            one(t, said, what if type(what) is tuple else None)
                            up = link_state is not LinkState.CONNECTING
                        elif type(what) is bytes:
                            # The common record: bytes received. Fewer than the decoder
                            # wants are only held; whether a deadline passed before them is
                            # asked at the next record that is more (times only grow here).
                            held += what
                            if len(held) >= want:
                                if t > oldest:
                                    raise NotPlain  # the oldest request timed out before them
                                chunk = bytes(held)
                                held.clear()
                                replies = memo.get(chunk) if empty else None
                                if replies is None:
                                    replies = feed(chunk)  # (an empty decoder's, remembered)
                                if len(replies) == 1 and flight:
                                    # The common answer: the one request's echo, its round
                                    # trip nothing the advisor keeps. As `answered` takes it.
                                    answer, pairs, echo, _ = replies[0]
                                    p = flight[0]
                                    request = p[3]
                                    if (
                                        answer == _ECHO
                                        and request[2] == echo
                                        and request[1] == _WRITE
                                        and not (p[2] and advising and advisor.note is None and (
                                            streak or t - p[1] - request[7] > EXCESS
                                        ))
                                    ):  # fmt: skip
                                        del flight[0]
                                        oldest = flight[0][0] if flight else _NEVER
                                        tt = t - start
                                        for i, v in pairs:
                                            echoed[i].append((tt, v))
                                            expected[i] = v
                                            if adopt:
                                                adopt.discard(i)
                                        if ctl is not Control.AUTOPILOT:
                                            control(t, Control.AUTOPILOT)
                                        last = t
                                        continue
                                if replies:
                                    answered(t, replies)
                        elif type(what) is tuple:
                            if t >= oldest:  # (also asks it for the bytes held before)
                                raise NotPlain
                            if flight or len(what) != 1:
                                sent(t, what)
                            else:  # the common sent record: one frame, nothing on the wire
                                request = what[0]
                                oldest = t + request[6]
                                flight.append((oldest, t, True, request))
                                tt = t - start
                                for i, v in request[3]:
                                    commanded[i].append((tt, v))
                        else:
                            if not said[1] and END_KEY in said[2]:
                                closed = True
                                break  # the closing record
                            if t > oldest:
                                raise NotPlain  # (for the bytes held before too)
                            noted(t, said[2])
                        last = t
                    if closed:
                        break
                    pos = stop
                if closed:
                    break
                hand_over()
                continue
            if isinstance(item, CaptureRecord):
                if is_closing(item):
                    break
                t = max(item.t, last)
                one(t, (item.dir, item.data, item.extra), None)
                up = link_state is not LinkState.CONNECTING
                last = t
            elif isinstance(item, BadLine | TimeBack):
                collect.flaw(item)
    if last > oldest:
        raise NotPlain  # bytes held came after a deadline: the core timed it out
    hand_over(final=True)
    # Bytes still held are what the core's decoder would hold: they make no event.
    end = last - start
    bands, errors = collect.finish(end)
    return PlotData(
        str(Path(source.path)), port.split("?", 1)[0], start, end, servos, bands, errors,
        collect.gaps, collect.bad, collect.backs, collect.first_back,
    )  # fmt: skip


_NOTE = 2
_HAND_OVER = 1 << 16
"""Points of plain exchanges gathered for a series before its cells take them."""


def _arrays(points: list[_POINT]) -> tuple[Any, Any]:
    import numpy as np

    return (
        np.array([p[0] for p in points], dtype=np.float64),
        np.array([p[1] for p in points], dtype=np.int64),
    )


def _joined(parts: list[tuple[Any, Any]]) -> tuple[Any, Any]:
    import numpy as np

    if len(parts) == 1:
        return parts[0]
    return np.concatenate([p[0] for p in parts]), np.concatenate([p[1] for p in parts])


@dataclass
class _Found:
    """A block's plain exchanges (`_Exchanges.find`), each a sent record at `starts[u]`
    and its echo complete at `ends[u]`, in order."""

    starts: Any
    ends: Any
    code: Any
    """Each one's sent record's number (`_Exchanges`' arrays)."""
    over: Any
    """Its round trip is more than EXCESS over the wire's time (the advisor keeps it)."""
    next_after: Any
    """Each one is followed at once (its sent record right after this one's echo) by
    the plain exchange after it, up to the one at this index."""
    times: Any
    owner: _Exchanges
    sent_at: list[int] = field(default_factory=list)
    done_at: list[int] = field(default_factory=list)
    """`starts` and `ends` as lists (read one at a time)."""

    def run_end(self, u: int, advised: bool) -> int:
        """The last exchange from `u` on, one right after another, that the plain path takes
        whole (none the advisor keeps, when it is `advised`); u - 1 when `u` is not one."""
        r = int(self.next_after[u])
        if advised:
            over = self.over[u : r + 1]
            if over.any():
                r = u + int(over.argmax()) - 1
        return r

    def take(
        self, u: int, r: int, start: float, points: Any, expected: list[int | None],
        adopt: set[int],
    ) -> int:  # fmt: skip
        """Exchanges `u` to `r` as the common record's path takes them, one by one: each
        servo command's point and its echo's, the value the board holds; the record after
        the last."""
        ex = self.owner
        sent, done, code = self.starts[u : r + 1], self.ends[u : r + 1], self.code[u : r + 1]
        sent_t = self.times[sent] - start
        echo_t = self.times[done] - start
        for i, t, v in _by_servo(ex.command_servo[code], sent_t, ex.command_value[code]):
            points(i, t, v)
        for i, t, v in _by_servo(ex.echo_servo[code], echo_t, ex.echo_value[code]):
            points(SERVO_COUNT + i, t, v)
            expected[i] = int(v[-1])
            adopt.discard(i)
        return int(done[-1]) + 1


def _by_servo(servo: Any, t: Any, v: Any) -> list[tuple[int, Any, Any]]:
    """(servo index, times, values) of each servo in `servo` (-1: none), in order."""
    low, high = int(servo.min()), int(servo.max())
    if low == high:  # (a sweep commands one servo at a time)
        return [] if low < 0 else [(low, t, v)]
    out = []
    for i in range(max(low, 0), high + 1):
        mine = servo == i
        if mine.any():
            out.append((i, t[mine], v[mine]))
    return out


class _Exchanges:
    """Finds the lean pass's most common run of records at once, with numpy: a sent
    record of one servo command (its echo three bytes), nothing else on the wire, then
    received records whose bytes are just its echo, before its deadline. Records are
    numbered by their `said` (`add`); this holds what each number is."""

    def __init__(self, np: Any, baud: int) -> None:
        self.np = np
        self.baud = baud
        self.received: list[bytes] = []
        """Each one's bytes received (none for the others)."""
        self.plain: list[bool] = []
        """It is such a sent record."""
        self.echo: list[bytes] = []
        self.timeout: list[float] = []
        self.wire: list[float] = []
        self.commands: list[tuple[int, int]] = []
        """The servo index and value it commands ((-1, 0): none)."""
        self.echoes: list[tuple[int, int]] = []
        self._arrays = 0
        """How many of them the arrays below hold."""

    @classmethod
    def made(cls, baud: int) -> _Exchanges | None:
        if not VECTORISED:
            return None
        try:
            import numpy as np
        except ImportError:  # (the `plot` extra brings it): record by record
            return None
        return cls(np, baud)

    def add(self, said: Said, what: object) -> None:
        """The next number's `said`, which the lean pass takes for `what`."""
        received = what if type(what) is bytes else b""
        plain, echo, timeout, wire = False, b"\0\0\0", 0.0, 0.0
        commands, echoes = (-1, 0), (-1, 0)
        if type(what) is tuple and len(what) == 1:
            request = cast(_Request, what[0])
            _, kind, want, pairs, _, _, alone, wire_t = request
            if kind == _WRITE and isinstance(want, bytes) and len(want) == 3 and len(pairs) <= 1:
                replies = [_reply(ev) for ev in ReplyDecoder().feed(want)]
                if len(replies) == 1 and replies[0][0] == _ECHO and replies[0][2] == want:
                    plain, echo, timeout, wire = True, want, alone, wire_t
                    commands = pairs[0] if pairs else (-1, 0)
                    (echoes,) = replies[0][1]
        self.received.append(received)
        self.plain.append(plain)
        self.echo.append(echo)
        self.timeout.append(timeout)
        self.wire.append(wire)
        self.commands.append(commands)
        self.echoes.append(echoes)

    def _arrays_now(self) -> None:
        if self._arrays == len(self.plain):
            return
        np = self.np
        self.is_plain = np.array(self.plain, dtype=bool)
        self.received_len = np.array([len(x) for x in self.received], dtype=np.int64)
        self.echo_bytes = np.frombuffer(b"".join(self.echo), dtype=np.uint8).reshape(-1, 3)
        self.timeouts = np.array(self.timeout, dtype=np.float64)
        self.wires = np.array(self.wire, dtype=np.float64)
        self.command_servo = np.array([c[0] for c in self.commands], dtype=np.int64)
        self.command_value = np.array([c[1] for c in self.commands], dtype=np.int64)
        self.echo_servo = np.array([c[0] for c in self.echoes], dtype=np.int64)
        self.echo_value = np.array([c[1] for c in self.echoes], dtype=np.int64)
        self._arrays = len(self.plain)

    def find(self, codes: list[int], times: list[float]) -> _Found | None:
        """The plain exchanges among records `codes` (numbers) at `times`: each sent
        record whose next received records (with nothing else between) hold just its
        echo's three bytes, the last of them by its deadline alone on the wire."""
        np = self.np
        self._arrays_now()
        c = np.array(codes, dtype=np.intp)
        sent = np.flatnonzero(self.is_plain[c])
        if not len(sent):
            return None
        n = len(c)
        size = self.received_len[c]
        before = np.zeros(n + 1, dtype=np.int64)  # bytes received in the records before
        np.cumsum(size, out=before[1:])
        others = np.zeros(n + 1, dtype=np.int64)  # records before that are no bytes received
        np.cumsum(size == 0, out=others[1:])
        at = before[sent]
        # The record after which three bytes came since the sent one (if just three).
        past = np.minimum(np.searchsorted(before, at + 3), n)
        ok = (before[past] == at + 3) & (others[past] == others[sent + 1])
        stream = np.frombuffer(b"".join(map(self.received.__getitem__, codes)), dtype=np.uint8)
        if len(stream) < 3:
            return None
        code = c[sent]
        echo = self.echo_bytes[code]
        first = np.minimum(at, len(stream) - 3)
        for k in range(3):
            ok &= stream[first + k] == echo[:, k]
        t = np.array(times, dtype=np.float64)
        done = past - 1
        ok &= ~(t[done] > t[sent] + self.timeouts[code])  # as the core's deadline is asked
        keep = np.flatnonzero(ok)
        if not len(keep):
            return None
        sent, done, code = sent[keep], done[keep], code[keep]
        over = (t[done] - t[sent]) - self.wires[code] > EXCESS
        # Runs of exchanges one right after another: each one's last in the run.
        gap = np.flatnonzero(sent[1:] != done[:-1] + 1)
        ends_at = np.append(gap, len(sent) - 1)
        next_after = ends_at[np.searchsorted(ends_at, np.arange(len(sent)))]
        return _Found(sent, done, code, over, next_after, t, self, sent.tolist(), done.tolist())


_LINK_UP = (LinkState.CONNECTED, LinkState.NO_RESPONSE)
_ERROR_KINDS: dict[ErrorCode | None, ErrorKind] = {
    ErrorCode.GENERAL: ErrorKind.GENERAL,
    ErrorCode.SAFETY_PILOT: ErrorKind.SAFETY_PILOT,
    ErrorCode.CHECKSUM: ErrorKind.CHECKSUM,
}
"""The kind each error answer counts as (control.py's)."""
