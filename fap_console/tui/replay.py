"""ReplayApp: the console's own screens driven by a capture (a Player) instead of a port.

Read-only: no port is opened, the keys that would drive the board are refused with
one line in the log, space does nothing but say so. A REPLAY badge with the
capture's time sits on the mode bar, and a line below it shows where the replay is,
how fast it goes and the marks (errors, control changes, arming, disarming) along the capture.
"""

from __future__ import annotations

import bisect
import time
import weakref
from collections.abc import Callable, Iterator
from dataclasses import replace
from typing import Any, ClassVar

from rich.table import Table
from rich.text import Text
from textual.app import ComposeResult
from textual.binding import Binding, BindingType
from textual.containers import VerticalScroll
from textual.message import Message
from textual.widget import Widget
from textual.widgets import Static

from .. import collector
from ..capture.records import shown
from ..events import ClientEvent, Traffic
from ..replay.player import Mark, MarkKind, Player, span_text
from ..state import Snapshot
from .app import ConsoleApp
from .format import clock_time
from .keys import KeyHelp
from .screens.help import HelpScreen
from .session import Opener, Session
from .widgets.mode import ModeBar
from .widgets.slider import ServoSlider

TICK_HZ = 20.0

SEEKING_SAID_AFTER = 0.05
"""Seconds a seek is under way before the timeline says `seeking...` (at the next tick):
a seek done sooner shows its new moment with no frame of `seeking...` between, a frame
that only flickered and held the seek's thread up while it was drawn."""

REPLAY_KEYS: tuple[KeyHelp, ...] = (
    KeyHelp("enter", "play / pause", "Replay"),
    KeyHelp("+ or = / -", "faster / slower (x0.25 to x64)", "Replay"),
    KeyHelp("left/right", "back / on 1 s", "Replay"),
    KeyHelp("shift+left/right, pgdn/pgup", "back / on 10 s", "Replay"),
    KeyHelp("home/end", "the start / the end", "Replay"),
    KeyHelp("e / E", "next / previous error", "Replay"),
    KeyHelp("n / N", "next / previous control change", "Replay"),
    KeyHelp("1-4, up/down", "select a servo", "Screen"),
    KeyHelp("t", "traffic pane on/off", "Screen"),
    KeyHelp("ctrl+l", "clear the log", "Screen"),
    KeyHelp("?", "this help (escape closes)", "Screen"),
    KeyHelp("q, ctrl+c", "quit (at once, even while indexing)", "Screen"),
    KeyHelp("space", "nothing: no port is open, nothing to STOP", "Screen"),
    KeyHelp("a, f, r, p, m, o, c", "refused with a note: a replay drives no board", "Screen"),
)

REFUSED = "replay: {} refused (a replay drives no board; no port is open)"


def markdown_table() -> str:
    """The replay's keys as Markdown, for the README."""
    rows = ["| Key | What it does |", "| :- | :- |"]
    rows += [f"| `{k.keys}` | {k.what} |" for k in REPLAY_KEYS]
    return "\n".join(rows)


_GLYPHS: tuple[tuple[MarkKind, str, str], ...] = (
    ("control", "◆", "yellow"),
    ("disarm", "▼", "bold"),
    ("arm", "▲", "bold"),
    ("error", "!", "red"),
)
"""Each mark kind's glyph and style, each drawn over those before it in a cell: an arming
over the control change it brings (the board's first echo: AUTOPILOT, in the same cell),
which hid it; a disarm (a STOP, a loss) apart from an arming."""


class _MarkTimes:
    """A player's marks' times by kind, sorted, as far as they are read (the list only
    grows, while indexing): where each falls on a bar of any width is then a few
    bisections a cell, not a pass over every mark."""

    def __init__(self, marks: list[Mark]) -> None:
        self.marks = marks
        self.read = 0
        self.times: dict[str, list[float]] = {kind: [] for kind, _, _ in _GLYPHS}
        self.bar: tuple[tuple[object, ...], list[tuple[str, str]]] | None = None
        """The last bar drawn, as runs of (cells, style), and what it was drawn for."""

    def update(self) -> None:
        end = len(self.marks)
        if end == self.read:
            return
        had = {kind: len(times) for kind, times in self.times.items()}
        for m in self.marks[self.read : end]:
            times = self.times.get(m.kind)
            if times is not None:
                times.append(m.t)
        self.read = end
        for kind, times in self.times.items():
            new = range(max(had[kind] - 1, 0), len(times) - 1)
            if any(times[i] > times[i + 1] for i in new):
                times.sort()  # a capture's time may run back; the cells are the same

    def cells(self, kind: str, cells: int, start: float, span: float) -> Iterator[int]:
        """The cells of a `cells`-wide bar holding a mark of `kind`: each mark at
        `int((t - start) / span * cells)`, within the bar (a cell index grows with the
        time, so each next cell is a bisection away)."""
        times = self.times[kind]
        if not times:
            return
        if span <= 0:
            yield 0
            return

        def place(t: float) -> float:
            return (t - start) / span * cells

        j = 0
        while j < len(times):
            i = min(cells - 1, max(0, int(place(times[j]))))
            yield i
            if i >= cells - 1:
                return
            j = bisect.bisect_left(times, float(i + 1), lo=j + 1, key=place)


_MARK_TIMES: weakref.WeakKeyDictionary[Player, _MarkTimes] = weakref.WeakKeyDictionary()
"""Each player's marks' times, as read so far."""


def timeline(player: Player, width: int, *, seeking: bool | None = None) -> Text:
    """`playing x4 ──!──◆──●──── 0:12.3/1:05.0`: state, speed, marks, where the replay is;
    `seeking...` while a seek is under way (`seeking`: whether to say so, if not simply
    while the player is seeking), `indexing 43 %` while the file is read."""
    if seeking is None:
        seeking = player.seeking
    state = "seeking..." if seeking else ("playing" if player.playing else "paused")
    head = f"{state} x{player.speed:g} "
    span = player.end - player.start
    tail = f" {span_text(player.position - player.start)}/{span_text(span)}"
    indexing = player.indexing
    if indexing is not None:
        tail += f" indexing {int(indexing * 100)} %"
    elif player.failure is not None:
        tail += " (index failed)"
    if not player.closed:
        tail += " (still written or ended early)" if width >= 100 else " (open)"
    cells = max(width - len(head) - len(tail), 4)

    def cell(t: float) -> int:
        return 0 if span <= 0 else min(cells - 1, max(0, int((t - player.start) / span * cells)))

    # The marks' times are sorted once (and those added while indexing as they come),
    # not laid out at each of the twenty repaints a second (an hour's 10,000 control
    # changes took 0.2 s a repaint; a seek changes the bar's width twice).
    marks = player.marks
    times = _MARK_TIMES.get(player)
    if times is None or times.marks is not marks or times.read > len(marks):
        times = _MARK_TIMES[player] = _MarkTimes(marks)
    times.update()
    here = cell(player.position)
    # Drawn again only when a cell can change: the ticks, twenty a second, mostly find
    # the bar they drew last (placing an hour's marks took 0.3 ms a tick, paused too).
    key = (cells, player.start, span, times.read, here)
    if times.bar is None or times.bar[0] != key:
        times.bar = key, _bar(times, cells, player.start, span, here)
    text = Text(head)
    for run, style in times.bar[1]:
        text.append(run, style=style)
    text.append(tail)
    return text


def _bar(
    times: _MarkTimes, cells: int, start: float, span: float, here: int
) -> list[tuple[str, str]]:
    """The bar's cells as runs of one style: a run is one span (a span a cell was 60
    to make, and to render at every repaint)."""
    bar = ["─"] * cells
    styles = [""] * cells
    for kind, mark, style in _GLYPHS:
        for i in times.cells(kind, cells, start, span):
            bar[i], styles[i] = mark, style
    bar[here], styles[here] = "●", "bold reverse"
    runs, first = [], 0
    for i in range(1, cells + 1):
        if i == cells or styles[i] != styles[first]:
            runs.append(("".join(bar[first:i]), styles[first] or "dim"))
            first = i
    return runs


def flaws_text(player: Player) -> str | None:
    """What the replay skipped or had to mend in the file, in one line (None: nothing)."""
    index, parts = player.index, []
    if player.failure is not None:
        e = player.failure
        parts.append(f"indexing stopped at line {index.line}: internal error: "
                     f"{type(e).__name__}: {shown(str(e), 120)}")  # fmt: skip
    bad = sum(index.bad.values())
    if bad:
        why = "; ".join(f"{k} x{n}" for k, n in index.bad.most_common(2))
        parts.append(f"skipped {bad} bad line{'s' if bad != 1 else ''} of {player.source.path.name}"
                     f", the first line {index.first_bad} ({why})")  # fmt: skip
    if index.backs:
        parts.append(
            f"time goes backwards {index.backs}x, first at line {index.first_back} "
            "(shown at the time before it)"
        )
    return "; ".join(parts) or None


class ReplayLine(Widget):
    """The timeline under the mode bar: one line, repainted (never laid out) as it moves,
    twenty times a second while playing."""

    DEFAULT_CSS = "ReplayLine { height: 1; }"

    def __init__(self, id: str | None = None) -> None:  # noqa: A002 - textual's name
        super().__init__(id=id)
        self._text = Text()

    def show(self, text: Text) -> None:
        if text != self._text:
            self._text = text
            self.refresh()

    def render(self) -> Text:
        return self._text


class ReplayClient:
    """What the console's screens read from a client, answered by the player; refuses intents."""

    capture_path = None
    """The console names no capture of its own."""
    capture_failure = None
    capture_records = 0
    fault = None

    def __init__(self, player: Player) -> None:
        self.player = player
        self._seq = 0
        self._key: tuple[int, int] | None = None

    def snapshot(self) -> Snapshot:
        snap = self.player.snapshot()
        key = (self.player.epoch, snap.seq)
        if key != self._key:
            self._key = key
            self._seq += 1
        return replace(snap, seq=self._seq)

    def events_since(self, cursor: int) -> tuple[int, list[ClientEvent]]:
        return self.player.events_since(cursor)

    def start(self) -> None:
        pass

    def open_capture(self) -> None:
        pass

    def close(self) -> None:
        return None

    # A replay drives no board: every intent is refused (the app's keys say so first).
    def arm(self) -> None:
        pass

    def disarm(self) -> None:
        pass

    def stop(self) -> None:
        pass

    def set_servo(self, servo: int, value: int) -> bool:
        return False

    def set_fast_write(self, on: bool) -> None:
        pass

    def read_once(self) -> None:
        pass

    def set_polling(self, on: bool) -> None:
        pass

    def watch_operator(self, seconds: float) -> None:
        pass  # no board: no dead-man

    def operator(self) -> None:
        pass


class ReplayHelp(HelpScreen):
    # A replay has nothing to STOP: space is no key to offer in the footer here.
    BINDINGS: ClassVar[list[BindingType]] = [
        Binding("space", "app.stop", "STOP", show=False),
    ]

    def compose_dialog(self) -> ComposeResult:
        table = Table(box=None, show_header=False, pad_edge=False, expand=True)
        for column, style in (("group", "dim"), ("key", "bold"), ("what", "")):
            table.add_column(column, style=style, no_wrap=column != "what")
        group = None
        for key in REPLAY_KEYS:
            table.add_row(key.group if key.group != group else "", key.keys, key.what)
            group = key.group
        with VerticalScroll(id="help-box") as box:
            box.border_title = "Replay keys (escape closes)"
            box.can_focus = False
            yield Static(table)


class ReplayApp(ConsoleApp):
    """The console's screens over a Player; see the module docstring."""

    MOTOR_LOCK = False  # a replay drives nothing: no throttle lock to show or to open
    DRIVES = False

    BINDINGS: ClassVar[list[BindingType]] = [
        Binding("space", "stop", "STOP", show=False, priority=True),
        # Nothing to copy in a replay: ctrl+c quits, as a user at a terminal expects.
        Binding("ctrl+c", "quit", "Quit", show=False, priority=True),
        Binding("t", "traffic", "Traffic", show=False),
        Binding("enter", "play", "Play", priority=True),
        Binding("left", "step(-1)", "-1s", show=False, priority=True),
        Binding("right", "step(1)", "+1s", show=False, priority=True),
        Binding("shift+left,pagedown", "step(-10)", "-10s", show=False, priority=True),
        Binding("shift+right,pageup", "step(10)", "+10s", show=False, priority=True),
        Binding("home", "seek_start", "Start", show=False, priority=True),
        Binding("end", "seek_end", "End", show=False, priority=True),
        Binding("plus", "faster", "Faster", priority=True),
        Binding("equals_sign", "faster", "Faster", show=False, priority=True),
        Binding("minus", "slower", "Slower", priority=True),
        Binding("e", "jump('error', True)", "Error", priority=True),
        Binding("E", "jump('error', False)", "Prev error", show=False, priority=True),
        Binding("n", "jump('control', True)", "Control", priority=True),
        Binding("N", "jump('control', False)", "Prev control", show=False, priority=True),
        Binding("a", "refuse('arming')", show=False, priority=True),
        Binding("f", "refuse('fast write')", show=False, priority=True),
        Binding("r", "refuse('read')", show=False, priority=True),
        Binding("p", "refuse('polling')", show=False, priority=True),
        Binding("m", "refuse('the emulator switch')", show=False, priority=True),
        Binding("o", "refuse('picking a port')", show=False, priority=True),
        Binding("c", "refuse('servo to centre')", show=False, priority=True),
    ]

    def __init__(
        self,
        player: Player,
        label: str,
        *,
        play: bool = False,
        clock: Callable[[], float] = time.monotonic,
        **kwargs: Any,
    ) -> None:
        self.player = player
        self._clock_of_play = clock
        """Real seconds for playing (a test freezes it to hold the replay still)."""
        self._play_at_start = play
        """Start playing once the first seek is done (`--at`, `--speed`)."""
        client = ReplayClient(player)
        session = Session(client, label, label, emulator=False)
        opener = Opener(player.config, record=False)
        # The console's own log lines are stamped with the capture's time, not today's.
        super().__init__(session, opener, wall_clock=lambda: player.position, **kwargs)
        self._epoch = player.epoch
        self._traffic_epoch = player.traffic_epoch
        self.seek_clock: Callable[[], float] = time.monotonic
        """Real seconds, to tell a seek that takes a while (a test moves it by hand)."""
        self._seek_asked: float | None = None
        """When the seek under way was asked for (`seek_clock`), None once it is done."""
        self._flaws_told = False
        self._last_tick = self._clock_of_play()

    def compose(self) -> ComposeResult:
        for widget in super().compose():
            yield widget
            if isinstance(widget, ModeBar):
                yield ReplayLine(id="replay-line")

    def on_mount(self) -> None:
        super().on_mount()
        badge = self.query_one("#emulator-badge", Static)
        badge.display = True
        self._badge = badge
        self._line = self.query_one(ReplayLine)
        self._badge_text = ""
        # A finished seek repaints at once, not at the next tick (posted: thread-safe,
        # and it never waits on an app that is closing).
        self.player.on_seeked = self._seeked
        self._modebar.lost_hint = ""  # no port to pick in a replay
        # A seek's new moment repaints the badges, never lays the screen out for them.
        self._modebar.hold_badge_widths()
        # The log's column for its scrollbar kept, shown or not: a seek that fills the log
        # (or empties it) shows (or hides) the bar, and the log was wrapped again at the
        # new width inside the layout that followed (5-7 ms of a seek to the end).
        self._errorlog.styles.scrollbar_gutter = "stable"
        self.note(
            f"replay of {self.player.source.path.name} (read-only: nothing is sent); "
            "enter plays, ? lists the keys"
        )
        self.show_position()
        self.set_interval(1 / TICK_HZ, self.tick)
        self.call_after_refresh(self.player.go)  # index and seek once the screen is up

    class Seeked(Message):
        """The player's thread finished a seek."""

    def _seeked(self) -> None:
        self.post_message(self.Seeked())

    def on_replay_app_seeked(self, _: ReplayApp.Seeked) -> None:
        self.show_position()
        # The traffic from before the seek's checkpoint, once this moment is on the
        # screen: played meanwhile, it shared the interpreter with drawing the moment.
        self.call_after_refresh(self.player.request_traffic)

    # -- the clock --------------------------------------------------------------------
    def tick(self) -> None:
        now = self._clock_of_play()
        dt, self._last_tick = now - self._last_tick, now
        p = self.player
        if not self._flaws_told and p.index.done:
            self._flaws_told = True
            # What is alive now (the index: marks, checkpoints, log events; the screens)
            # stays: out of the collector's sight, a full collection no longer walks it
            # all (40-150 ms of the UI thread here, a seek's whole margin when it fell in one).
            collector.settle()
            flaws = flaws_text(p)
            if flaws is not None:
                self.note(f"replay: {flaws}")
        if self._play_at_start and not p.seeking:
            self._play_at_start = False
            p.playing = True
            dt = 0.0
        p.tick(dt)
        self.show_position()

    def show_position(self) -> None:
        """Badge, timeline line and panes at the player's position."""
        p = self.player
        badge = f" REPLAY {clock_time(p.position, millis=False)} "
        if badge != self._badge_text:
            # A Static's update lays the screen out again, unless told its width stays.
            layout = len(badge) != len(self._badge_text)
            self._badge_text = badge
            self._badge.update(badge, layout=layout)
        self._line.show(timeline(p, self._line.size.width or 80, seeking=self._say_seeking()))
        self.refresh_from_client()

    def _say_seeking(self) -> bool:
        if not self.player.seeking:
            self._seek_asked = None
            return False
        now = self.seek_clock()
        if self._seek_asked is None:  # a seek not asked by a key here (`--at`, a tick)
            self._seek_asked = now
        return now - self._seek_asked >= SEEKING_SAID_AFTER

    def _seek(self, t: float) -> None:
        """Ask the player for the moment `t` (on its thread)."""
        if self._seek_asked is None:
            self._seek_asked = self.seek_clock()
        self.player.request_seek(t)

    def refresh_from_client(self) -> None:
        if self.player.epoch != self._epoch:
            # Replayed from a checkpoint (a seek): the log and traffic start again too, the
            # log's lines replaced in one go (cleared first, its size went to nothing and
            # back: a layout of the whole screen at every seek).
            self._epoch = self.player.epoch
            self._traffic_epoch = self.player.traffic_epoch
            self._cursor, events = self.client.events_since(0)
            self._errorlog.restart(events)
            self._trafficpane.reset()
            self._trafficpane.add_events(events)
            self._seq, self._shown_readbacks = None, None
        elif self.player.traffic_epoch != self._traffic_epoch:
            # The seek's traffic from before its checkpoint came (`Player.complete_traffic`):
            # the traffic pane again, the log as it is.
            epoch = self.player.traffic_epoch
            self._drain_events()
            total, events = self.client.events_since(0)
            if total and total == self._cursor:  # else the player was busy: next refresh
                self._traffic_epoch = epoch
                self._trafficpane.reset()
                self._trafficpane.add_events(e for e in events if isinstance(e, Traffic))
        super().refresh_from_client()

    def _check_deadman(self, snapshot: Snapshot) -> None:
        pass  # nobody is driving anything: no dead-man

    # -- replay keys ------------------------------------------------------------------
    # Seeks run on the player's own thread (`seeking...` shows if it takes a while); the keys aim
    # from where the last one asked to go, so three presses of right go on 3 s.
    def action_play(self) -> None:
        p = self.player
        if not p.playing and p.aim >= p.end and p.closed:
            self._seek(p.start)  # at the end: play again from the start
        p.playing = not p.playing
        self._last_tick = self._clock_of_play()
        self.show_position()

    def action_step(self, seconds: float) -> None:
        self._seek(self.player.aim + seconds)
        self.show_position()

    def action_seek_start(self) -> None:
        self._seek(self.player.start)
        self.show_position()

    def action_seek_end(self) -> None:
        self._seek(self.player.end)
        self.show_position()

    def action_faster(self) -> None:
        self.player.faster()
        self.show_position()

    def action_slower(self) -> None:
        self.player.slower()
        self.show_position()

    def action_jump(self, kind: str, forward: bool) -> None:
        mark = self.player.find(kind, forward, self.player.aim)  # type: ignore[arg-type]  # a binding's str
        if mark is None:
            which = "error" if kind == "error" else "control change"
            self.note(f"replay: no {which} {'after' if forward else 'before'} this point")
        else:
            self._seek(mark.t)
        self.show_position()

    async def action_quit(self) -> None:
        self.player.close()  # at once, even while the file is being indexed
        await super().action_quit()

    def on_unmount(self) -> None:
        self.player.close()
        super().on_unmount()

    # -- what a replay refuses ----------------------------------------------------------
    def action_refuse(self, what: str) -> None:
        self.note(REFUSED.format(what))

    def action_stop(self) -> None:
        self.note("replay: space does nothing here (no port is open, nothing to STOP)")

    def action_arm(self) -> None:
        self.action_refuse("arming")

    def action_fast_write(self) -> None:
        self.action_refuse("fast write")

    def action_read_once(self) -> None:
        self.action_refuse("read")

    def action_polling(self) -> None:
        self.action_refuse("polling")

    def action_flip_mode(self) -> None:
        self.action_refuse("the emulator switch")

    def action_pick_port(self) -> None:
        self.action_refuse("picking a port")

    def action_help(self) -> None:
        if not isinstance(self.screen, HelpScreen):
            self.push_screen(ReplayHelp())

    def on_servo_slider_changed(self, event: ServoSlider.Changed) -> None:
        self.action_refuse(f"servo {event.slider.number} = {event.value}")
        event.slider.delivered()
        self._seq = None  # the slider shows the recorded value again at the next refresh

    def on_servo_slider_refused(self, event: ServoSlider.Refused) -> None:
        self.action_refuse(f"servo {event.slider.number} = {event.value}")

    def action_exact_value(self) -> None:
        self.action_refuse("typing a servo value")
