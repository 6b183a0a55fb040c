"""ConsoleApp, the Textual console, and `create_app`, the factory the CLI and tests call.

The app is a view of a BoardClient: it reads `client.snapshot()` and drains
`client.events_since()` when the client says something it shows changed
(`BoardClient.watch_changes`, at most `refresh_hz` times a second) and on a slow tick
for the throttled figures (the read-backs, the status line's round trip and wire
share, the sparklines: one screen update for all of them); a client that cannot say
(a replay's) is read by a timer instead. Each pane repaints only its own changed
slice, and keys become client intents (all non-blocking). The app never touches the
port.
"""

from __future__ import annotations

import collections
import contextlib
import os
import sys
import threading
import time
from collections.abc import Callable, Iterable
from typing import TYPE_CHECKING, Any, ClassVar

from textual import events
from textual.app import ComposeResult, SystemCommand
from textual.binding import Binding, BindingType
from textual.command import CommandPalette
from textual.containers import Horizontal, Vertical
from textual.message import Message
from textual.screen import Screen
from textual.widgets import Input

from .. import collector
from ..config import ConsoleConfig
from ..state import ArmState, LinkState, Snapshot
from .containment import contain
from .job_control import JobControl
from .palette import console_commands
from .port_switch import PortSwitching
from .screens.confirm import ArmConfirm, UnlockConfirm
from .screens.dialog import Dialog, held_for_a_dialog, typed_before_it
from .screens.help import HelpScreen
from .screens.main import MainScreen, TooSmall
from .screens.value_entry import ValueEntry
from .session import Opener, Session
from .suspension import Suspending
from .terminal_guard import TerminalGuard
from .textual_compat import UnhandledExceptionHook
from .throttle_lock import UNLOCK_KEY, ThrottleLock
from .widgets.errorlog import ErrorLog
from .widgets.footer import ConsoleFooter
from .widgets.mode import ModeBar, debt_text
from .widgets.readback import ReadbackPane
from .widgets.servos import ServoPane
from .widgets.slider import ServoSlider
from .widgets.status import VOLATILE_PERIOD, StatusLine, status_fields
from .widgets.traffic import TrafficPane

if TYPE_CHECKING:
    from textual.timer import Timer

    from ..client import ClientView

STOP_KEY = "space"
KEYS_WHEN_TOO_SMALL = frozenset({STOP_KEY, "q", "escape", "ctrl+c", "ctrl+q"})
"""The keys that act while the terminal is too small for the panes: what stops, quits or
closes, never what moves or arms (see `ConsoleApp._unseen`)."""
ACTIONS_WHEN_TOO_SMALL = frozenset({"stop", "quit"})
"""The console's own actions offered then (the footer lists only these)."""
REFRESH_HZ = 20.0
"""At most this many mirrors of the client a second (bounded at 30): the client says when it
has news (`BoardClient.watch_changes`); news coming faster waits for the next one."""
READBACK_HZ = 2.0
"""Read-back repaints per second: a stick moves them at the poll rate, and every
repaint costs bytes on a slow SSH link; two a second is what a person can read."""
SPARK_HZ = 1.0
"""Sparkline samples per second: each sample shifts the whole line."""
WIDE = 110
"""From this many columns the traffic pane opens beside the log instead of below it."""
TALL = 22
"""Below this many rows an open traffic pane takes the read-back pane's rows (the tracks
still show each read-back as ▲): at 60x16 the log and the traffic had none at all."""
MOVE_YIELD = 0.015
"""Seconds the screen's mirror of the client waits after a servo move was handed to it:
the slider shows the move already, and the link thread is writing its frame meanwhile
(a mirror at once held the interpreter while the link thread waited to write)."""
TICK_SLACK = 0.02
"""Seconds a slow tick may come early (timer jitter) and still count as due."""
PALETTE_PROMPT = "Search for a command… (space is STOP here too)"
OPERATOR_INPUT = (events.Key, events.MouseDown, events.MouseScrollDown, events.MouseScrollUp)
"""What the person at the terminal does; the dead-man counts only these (and pastes)."""
__all__ = ["ConsoleApp", "create_app"]


class ConsoleApp(PortSwitching, Suspending, UnhandledExceptionHook):
    """The console. Build it with `create_app`; it starts its client on mount, closes it on exit."""

    class ClientChanged(Message):
        """The client has news for the screen (posted from its link thread)."""

    CSS_PATH = "app.tcss"
    TITLE = "fap-console"
    DRIVES: ClassVar[bool] = True
    """This console drives a board (False: the replay, which names no key to arm)."""
    MOTOR_LOCK: ClassVar[bool] = True
    """Hold the motors LOCKED once armed until their own yes (False: a view that drives
    nothing, as the replay, has no lock to show or to open)."""
    HORIZONTAL_BREAKPOINTS = [(0, "-narrow"), (WIDE, "-wide")]
    VERTICAL_BREAKPOINTS = [(0, "-short"), (TALL, "-tall")]
    BINDINGS: ClassVar[list[BindingType]] = [
        Binding(STOP_KEY, "stop", "STOP", priority=True),
        Binding("a", "arm", "Arm"),
        Binding("a", "disarm", "Disarm"),  # a arms or disarms: the footer names which
        Binding(UNLOCK_KEY, "unlock", "Unlock"),
        Binding("f", "fast_write", "Fast"),
        Binding("r", "read_once", "Read"),
        Binding("p", "polling", "Poll"),
        Binding("t", "traffic", "Traffic"),
        Binding("m", "flip_mode", "Switch", show=False),
        Binding("o", "pick_port", "Port"),
        Binding("P", "preflight", "Pre-flight", show=False),
        Binding("ctrl+l", "clear_log", "Clear log", show=False),
        Binding("question_mark", "help", "Help"),
        Binding("q", "quit", "Quit"),
    ]

    def __init__(
        self,
        session: Session,
        opener: Opener,
        *,
        wall_clock: Callable[[], float] = time.time,
        refresh_hz: float = REFRESH_HZ,
        spark_hz: float = SPARK_HZ,
        animations: bool = True,
        blink_cursors: bool = True,
        status_period: float = VOLATILE_PERIOD,
        readback_hz: float = READBACK_HZ,
    ) -> None:
        # NO_COLOR (as textual reads it: set at all): the terminal's own colours, which
        # textual then strips, so every cell is its foreground on its background, bold
        # and reverse kept. (Without this, textual greys every colour instead, and the
        # log's lines came out 237 on 234.)
        super().__init__(ansi_color=True if "NO_COLOR" in os.environ else None)
        self.session = session
        self._sessions = [session]
        """Every session this console had, for `capture_paths`."""
        self.stopped_since: int | None = None
        """The client's event cursor just before the last STOP (None: no STOP yet), so
        what was running when it came (the pre-flight) reports it rather than STOP again."""
        self._opener = opener
        self._wall_clock = wall_clock
        self._refresh_hz = min(refresh_hz, 30.0)
        self._spark_hz = spark_hz
        self.blink_cursors = blink_cursors
        """Text fields in dialogs blink their cursor (off: a screenshot is the same every time)."""
        self._status_period = status_period
        self._readback_period = 1 / readback_hz if readback_hz > 0 else 0.0
        self._cursor = 0
        self._seq: int | None = None
        self._mirrored: Snapshot | None = None
        """The snapshot `refresh_from_client` mirrored last (the client hands out the same
        object until something changes)."""
        self._shown_readbacks: tuple[int | None, ...] | None = None
        self._next_readback = float("-inf")
        self._refreshed_at = float("-inf")
        self._moved_at = float("-inf")
        self._wake_posted = False
        """A ClientChanged is on its way and not yet handled (the client's news coalesce)."""
        self._due: Timer | None = None
        """The one-shot refresh `refresh_hz` held back, if one is waiting."""
        self._watching = False
        """The client tells of its changes (`watch_changes`); else a timer reads it."""
        self._ticks = 0
        self._spark_every = 0
        """Slow ticks per sparkline sample (0: the sparklines have a timer of their own)."""
        self._session_closed = False
        self._close_lock = threading.Lock()
        self.throttle = ThrottleLock(opener.config, enabled=self.MOTOR_LOCK)
        """The motors' own lock, once armed (the console's gate: see throttle_lock.py)."""
        self._unlock_offered = False
        """Whether the footer was last told that u works (see check_action)."""
        self._armed_shown = False
        """Whether the footer was last told that a disarms (see check_action)."""
        self._key_time: float | None = None
        """When the key being handled was typed (textual's event clock), None between keys."""
        self._typed_after: collections.deque[events.Key] = collections.deque()
        """Keys a closed dialog held as typed after its answer, not handed on yet; keys
        typed meanwhile queue behind them."""
        self.crash_message: str | None = None
        """After an internal error: the one line to print once the terminal is restored."""
        self.close_outcome: str | None = None
        """After the console closed while armed: where the failsafe went and whether the
        board confirmed it (for the CLI to print once the screen is gone)."""
        self.exit_signal: int | None = None
        """The signal (SIGTERM, SIGHUP, SIGINT) that ended the console, if one did; then
        `return_code` is 128 + its number, as a shell reports a signalled process."""
        self._job_control: JobControl | None = None
        """On a real terminal (`run`): SIGTSTP and SIGCONT, taken from textual's driver on mount."""
        if not animations:
            self.animation_level = "none"

    @property
    def client(self) -> ClientView:
        return self.session.client

    @property
    def config(self) -> ConsoleConfig:
        return self._opener.config

    # -- layout ---------------------------------------------------------------------
    def get_default_screen(self) -> Screen:
        return MainScreen()

    def compose(self) -> ComposeResult:
        snapshot = self.client.snapshot()
        yield ModeBar(
            snapshot,
            emulator=self.session.emulator,
            port_label=self.session.label,
            aliases=self.session.aliases,
        )
        yield TooSmall("", id="too-small", markup=False)
        yield ServoPane(snapshot, arms=self.DRIVES, id="servos")
        yield ReadbackPane(snapshot, id="readback")
        log = ErrorLog(id="log")
        with Horizontal(id="panes"):
            with Vertical(id="log-pane"):
                yield log.title_line
                yield log
            yield TrafficPane(id="traffic")
        # Steady (snapshot tests): every change shows at once, none waits for the throttle.
        yield StatusLine(period=self._status_period, id="status")
        yield ConsoleFooter(compact=True)

    def on_mount(self) -> None:
        self._modebar = self.query_one(ModeBar)
        self._servopane = self.query_one(ServoPane)
        self._readbackpane = self.query_one(ReadbackPane)
        self._errorlog = self.query_one(ErrorLog)
        self._trafficpane = self.query_one(TrafficPane)
        self._statusline = self.query_one(StatusLine)
        self._trafficpane.set_open(False)
        self._servopane.guard(self.throttle.guarded, self.throttle.hint)
        for slider in self._servopane.sliders:
            slider.mover = self.on_servo_slider_changed  # at once: see ServoSlider.mover
        self._errorlog.aliases = self.session.aliases
        self._servopane.sliders[0].focus()
        self._note_capture()
        self._start_client()
        self.refresh_from_client()
        if not self._watching:
            self.set_interval(1 / self._refresh_hz, self.refresh_from_client)
        # The slow tick: the throttled figures shown together, one screen update for all.
        tick = self._readback_period or self._status_period
        if self._watching and tick > 0:
            self.set_interval(tick, self._tick)
            if self._spark_hz > 0:
                every = round(1 / self._spark_hz / tick)
                if every >= 1 and abs(every * tick - 1 / self._spark_hz) < 1e-6:
                    self._spark_every = every
        if self._spark_hz > 0 and not self._spark_every:
            self.set_interval(1 / self._spark_hz, self.sample_sparklines)
        if self._job_control is not None:
            self.take_job_control(self._job_control)
        # Start-up's objects frozen and collection back once the first frame is drawn.
        self.call_after_refresh(collector.release)

    def _start_client(self) -> None:
        """Start the session's client with the dead-man standing behind it (ticked on its
        link thread: a UI blocked on a terminal nobody reads still STOPs at the deadline)."""
        self.client.watch_operator(self.config.deadman)
        self._watch_client()
        self.client.start()

    def _watch_client(self) -> None:
        """Have the client say when the screen has news: every change while the traffic
        pane is open or the status line shows every figure at once, else all but the
        traffic's figures and, throttled, the read-backs (the slow tick shows those)."""
        watch = getattr(self.client, "watch_changes", None)
        self._watching = watch is not None
        if watch is not None:
            every = self._status_period <= 0 or self._trafficpane.is_open
            # Throttled read-backs show on the slow tick: a new value alone is no news.
            watch(self._client_changed, every=every, readbacks=not self._readback_period)

    def _client_changed(self) -> None:
        # The client's thread, under its lock: hand the news to the loop, once.
        if self._wake_posted:
            return
        self._wake_posted = True
        # Never raises into the client's thread (there it would be the link's own
        # internal error): a loop already gone means the console is closing anyway.
        with contextlib.suppress(Exception):
            self.post_message(self.ClientChanged())

    def on_console_app_client_changed(self, _message: ClientChanged) -> None:
        self._wake_posted = False  # news from here on is news again
        due = max(self._refreshed_at + 1 / self._refresh_hz, self._moved_at + MOVE_YIELD)
        wait = due - time.monotonic()
        if wait <= 0:
            self.refresh_from_client()
        elif self._due is None:
            self._due = self.set_timer(wait, self._due_refresh)

    def _due_refresh(self) -> None:
        self._due = None
        self.refresh_from_client()

    def _tick(self) -> None:
        """The slow tick: the read-backs, the status line's figures, the sparklines."""
        self._ticks += 1
        if self._spark_every and self._ticks % self._spark_every == 0:
            self.sample_sparklines()
        self._mirror(tick=True)

    def sample_sparklines(self) -> None:
        """Advance every read-back sparkline by one sample (the timer calls this)."""
        self._readbackpane.sample()

    def refresh_from_client(self) -> None:
        """Mirror the client once: panes take the new snapshot, the log takes new events."""
        self._mirror(tick=False)

    def _mirror(self, *, tick: bool) -> None:
        """`refresh_from_client`; `tick`: the slow tick's call. While the client tells of
        its changes, throttled read-backs show only on the tick, so they repaint together
        with the status line's figures and the sparklines."""
        if self._session_closed or not self.screen_stack:
            return  # closed, or the app is ending: a timer's last tick found no screen
        now = time.monotonic()
        self._refreshed_at = now
        snapshot = self.client.snapshot()
        if self.throttle.observe(snapshot.arm):
            self._throttle_changed()
        elif (
            self.throttle.can_unlock(snapshot.arm) != self._unlock_offered
            or (snapshot.arm is ArmState.ARMED) != self._armed_shown
        ):
            self.refresh_bindings()  # u comes and goes with arming, a says Arm or Disarm
        readbacks = tuple(s.readback for s in snapshot.servos)
        if (
            snapshot is self._mirrored
            and snapshot.seq == self._seq
            and not self._statusline.deferred
            and readbacks == self._shown_readbacks
        ):
            # The client's snapshot is the one mirrored last and nothing was held back
            # for later: no pane has anything to do (issue 19: no work per refresh when
            # nothing changed).
            self._drain_events()
            return
        self._mirrored = snapshot
        if snapshot.seq != self._seq:
            self._seq = snapshot.seq
            self._modebar.show(snapshot)
            self._servopane.show(snapshot)
            self._readbackpane.show(snapshot)
            self._errorlog.show(snapshot)
        self._modebar.warn(snapshot.deadman_warning)
        # While the client tells of its changes, the slow tick is the read-backs' throttle.
        due = tick if self._watching and self._readback_period else now >= self._next_readback
        if readbacks != self._shown_readbacks and due:
            # readback_hz 0: no throttle, each read-back shows at the next refresh.
            self._next_readback = now + self._readback_period
            self._shown_readbacks = readbacks
            self._servopane.show_readback(snapshot)
            self._readbackpane.show_readback(snapshot)
        self._statusline.show(snapshot, now, slack=TICK_SLACK if tick else 0.0)
        self._drain_events()

    def shows(self, snapshot: Snapshot) -> bool:
        """True when every pane shows `snapshot` (read-backs and the status line too) and
        the log holds every client event so far, scrolled to the newest: what a pilot test
        settles on
        (`fap_console.testing.settle`)."""
        return (
            self._seq == snapshot.seq
            and self._shown_readbacks == tuple(s.readback for s in snapshot.servos)
            and self._cursor == self.client.events_since(self._cursor)[0]
            and self._statusline.fields == status_fields(snapshot)
            and self._errorlog.caught_up
        )

    def _drain_events(self) -> None:
        self._cursor, events = self.client.events_since(self._cursor)
        if events:
            self._errorlog.add_events(events)
            self._trafficpane.add_events(events)

    def note(self, message: str) -> None:
        """A line in the log from the console itself, after every client event before it
        (the log stays in the order things happened)."""
        if not self._session_closed:
            self._drain_events()
        self._errorlog.note(self._wall_clock(), message)

    def on_descendant_focus(self, event: events.DescendantFocus) -> None:
        # Every text field, textual's own too (the command palette's), stops blinking
        # when blink_cursors is off: a blink between two reads of the screen would make
        # a screenshot, or a test comparing the terminal with a full render, differ.
        if not self.blink_cursors and isinstance(event.widget, Input):
            event.widget.cursor_blink = False

    async def on_event(self, event: events.Event) -> None:
        # Space is STOP on every screen, even where a text field would type it (the
        # value entry, the port URL, the command palette): textual hands printable
        # keys to a focused Input before any binding, priority or not.
        if isinstance(event, (*OPERATOR_INPUT, events.Paste)) and not event.is_forwarded:
            self.client.operator()
        if isinstance(event, events.Key) and not event.is_forwarded and event.key == STOP_KEY:
            self.action_stop()
            return
        if isinstance(event, events.Key) and not event.is_forwarded and self._unseen(event):
            return
        if isinstance(event, events.Key) and not event.is_forwarded and self._typed_after:
            self._typed_after.append(event)  # after keys a dialog held: in their turn
            return
        await self._dispatch_key(event)

    def _unseen(self, event: events.Key) -> bool:
        """True if `event` is refused because the terminal is too small to show what it
        would act on: below the panes' size the servos, their values and any question are
        not on the screen, and a key there moved a servo, or armed, blind. STOP, q (and
        textual's quit keys) and escape still act; the log says why the rest did not."""
        if event.key in KEYS_WHEN_TOO_SMALL:
            return False
        small = self._too_small()
        if small is None:
            return False
        width, height = small.size
        self.note(
            f"terminal too small ({width}x{height}): only space (STOP) and q act until it is "
            "large enough for the panes"
        )
        return True

    def _too_small(self) -> Screen[Any] | None:
        """The screen saying the terminal is too small for its panes, if one does."""
        return next((s for s in self.screen_stack if s.has_class("-too-small")), None)

    async def _dispatch_key(self, event: events.Event) -> None:
        if typed_before_it(self, event):
            assert isinstance(event, events.Key)
            await self._as_typed(event)
            return
        if held_for_a_dialog(self, event):
            return
        if not isinstance(event, events.Key):
            await super().on_event(event)
            return
        self._key_time = event.time  # a dialog this key opens knows what was typed before
        try:
            await super().on_event(event)
        finally:
            self._key_time = None

    async def _as_typed(self, event: events.Key) -> None:
        """Run the console's binding for `event`, a key typed on the main screen before a
        key that opened a dialog overtook it (its priority binding ran first)."""
        for binding in self.BINDINGS:
            if not isinstance(binding, Binding) or binding.priority:
                continue
            if event.key in binding.key.split(",") and self.check_action(binding.action, ()):
                await self.run_action(binding.action)
                return

    def pop_screen(self) -> Any:
        """As textual's; the keys a dialog held as typed after its answer (`1=99`, Enter,
        `2` in one burst) go on to the screen now on top, ahead of any typed later."""
        top = self.screen_stack[-1] if self.screen_stack else None
        popped = super().pop_screen()
        if isinstance(top, Dialog) and (keys := top.keys_after()):
            if not self._typed_after:
                # After the dialog's result callback, which textual calls next as well.
                self.call_next(self._hand_on_typed_after)
            # Ahead of any waiting: those were typed after every key the dialog took.
            self._typed_after.extendleft(reversed(keys))
        return popped

    async def _hand_on_typed_after(self) -> None:
        # A STOP in between (on_event takes it at once) clears what is left.
        while self._typed_after:
            await self._dispatch_key(self._typed_after.popleft())

    def push_screen(self, screen: Any, *args: Any, **kwargs: Any) -> Any:
        if isinstance(screen, Dialog):
            key = self._key_time
            screen.opened_after = time.monotonic() if key is None else key
        return super().push_screen(screen, *args, **kwargs)

    # -- intents ----------------------------------------------------------------------
    def action_stop(self) -> None:
        """STOP: failsafe values ahead of anything queued, then disarm; every dialog closes
        with no answer (a value typed before STOP is not sent after it), and the main
        screen shows what STOP did."""
        self.stopped_since = self.client.events_since(0)[0]
        self.client.stop()
        if self.throttle.lock():
            self._throttle_changed()
        while len(self.screen_stack) > 1:
            self.screen.dismiss(None)
        self._typed_after.clear()  # typed before STOP: not acted on after it
        self.refresh_from_client()

    def action_disarm(self) -> None:
        if self.client.snapshot().arm is ArmState.ARMED:
            self.client.disarm()
            if self.throttle.lock():
                self._throttle_changed()

    def action_arm(self) -> None:
        snapshot = self.client.snapshot()
        if snapshot.arm is ArmState.ARMED:
            self.action_disarm()  # armed since the footer said Arm: a still disarms
            return
        if snapshot.link is LinkState.DISCONNECTED:
            # No board to send the failsafe values to: refuse now, not after the question.
            self.note("cannot arm: the link is DISCONNECTED (o: pick a port)")
            return
        if snapshot.link is LinkState.FAULT:
            self.client.arm()  # refused by the client, which logs why in one line
            return
        if isinstance(self.screen, ArmConfirm):
            return

        def answered(yes: bool | None) -> None:
            if yes:
                self.client.arm()
            elif yes is not None:  # None: STOP closed the question
                self.note("arming cancelled (only y arms)")

        self.push_screen(ArmConfirm(self.config), answered)

    def action_unlock(self) -> None:
        """Unlock the motors (the throttle) for this arming, after their own `y`."""
        if not self.throttle.can_unlock(self.client.snapshot().arm) or isinstance(
            self.screen, UnlockConfirm
        ):
            return

        def answered(yes: bool | None) -> None:
            # Armed still? A STOP or a disarm while the question was up answers it no.
            if yes and self.throttle.can_unlock(self.client.snapshot().arm):
                self.throttle.unlock()
                self._throttle_changed()
                self.note(f"{' and '.join(self.throttle.names)} unlocked until STOP or disarm")
            elif yes is not None:
                self.note(f"{' and '.join(self.throttle.names)} still LOCKED (only y unlocks)")

        self.push_screen(UnlockConfirm(self.config, self.throttle.motors), answered)

    def _throttle_changed(self) -> None:
        self._servopane.guard(self.throttle.guarded, self.throttle.hint)
        for slider in self._servopane.sliders:
            slider.mover = self.on_servo_slider_changed  # at once: see ServoSlider.mover
        self.refresh_bindings()

    def check_action(self, action: str, parameters: tuple[object, ...]) -> bool | None:
        if action not in ACTIONS_WHEN_TOO_SMALL and self._too_small() is not None:
            return False  # nothing it acts on is on the screen (see `_unseen`)
        if action == "unlock":  # in the footer only when there is a lock to open
            self._unlock_offered = self.throttle.can_unlock(self.client.snapshot().arm)
            return self._unlock_offered
        if action in ("arm", "disarm"):  # one of the two, so a key never does nothing
            self._armed_shown = self.client.snapshot().arm is ArmState.ARMED
            return self._armed_shown == (action == "disarm")
        return True

    def action_fast_write(self) -> None:
        on = not self.client.snapshot().fast_write
        self.client.set_fast_write(on)
        self.note("fast write 0x05 for servos 1-3" if on else "single servo commands")

    def action_read_once(self) -> None:
        self.client.read_once()

    def action_polling(self) -> None:
        self.client.set_polling(not self.client.snapshot().polling)

    def action_traffic(self) -> None:
        self._trafficpane.set_open(not self._trafficpane.is_open)
        self._trafficpane.screen.set_class(self._trafficpane.is_open, "-traffic-open")
        self._watch_client()  # open, it shows every frame: every change is news

    def action_flip_mode(self) -> None:
        board = self.session.board()
        if board is None:
            self.note("m flips the safety pilot's switch on the built-in emulator only")
            return
        new = "manual" if str(board.mode) == "auto" else "auto"
        board.set_mode(new)
        # Armed, probes and writes show it; disarmed, a read-back that leaves the values
        # the board is known to hold (the sticks), or the failsafe still owed going again.
        snapshot = self.client.snapshot()
        if snapshot.arm is ArmState.ARMED or snapshot.failsafe_owed:
            self.note(f"emulator: switch set to {new}; the board's answers will show it")
        else:
            self.note(
                f"emulator: switch set to {new}; the read-backs show it once the board "
                "holds values the console knows (after arming or a STOP)"
            )

    def action_preflight(self) -> None:
        """The guided pre-flight check, with its report (it runs on the current port)."""
        # Imported here: the check's screen and its steps are a twentieth of a second of
        # every start (the replay's first paint too) for a screen most sessions never open.
        from .screens.preflight import PreflightScreen

        if not isinstance(self.screen, PreflightScreen):
            self.push_screen(PreflightScreen())

    def action_clear_log(self) -> None:
        self._errorlog.clear()

    def action_help(self) -> None:
        if not isinstance(self.screen, HelpScreen):
            self.push_screen(HelpScreen())

    async def action_quit(self) -> None:
        """Quit; the client sends failsafe values first if armed."""
        self.close_session()
        self.exit()

    def on_unmount(self) -> None:
        self.close_session()

    def run(self, *, headless: bool = False, **kwargs: Any) -> None:
        """Run on the terminal, guarded: a signal (SIGTERM, SIGHUP, SIGINT) or the terminal
        going away ends the console with the failsafe, even while the screen cannot be
        written (see terminal_guard.py). Headless (tests) runs unguarded."""
        if headless:
            return super().run(headless=True, **kwargs)
        # COLUMNS and LINES exported by a shell (or a test runner: xdist's workers have
        # 80 and 24) are a size the terminal once had; textual asks shutil, which prefers
        # them to the terminal's own, so the console drew at that size on any terminal
        # and never followed a resize.
        for name in ("COLUMNS", "LINES"):
            os.environ.pop(name, None)
        if self.console.color_system == "standard":
            # 16 colours (TERM=xterm, many SSH setups): the terminal's own ANSI colours.
            # Converted to the theme's truecolour first and back to 16, red came out
            # magenta (the arm lines' colour) and yellow bright red.
            self.ansi_color = True
        guard = TerminalGuard(self.close_session, self._exit_on_signal).start()
        self._job_control = job = JobControl()
        try:
            return super().run(**kwargs)
        finally:
            job.restore()
            guard.stop()
            if self.crash_message is not None:
                with contextlib.suppress(OSError, ValueError):  # the terminal may be gone
                    print(self.crash_message, file=sys.stderr)

    def _exit_on_signal(self, code: int) -> None:
        # The guard's thread, after the failsafe: exit as `q` does, restoring the terminal.
        self.exit_signal = code - 128
        self.exit(return_code=code)

    def on_unhandled_exception(self, error: Exception) -> None:
        contain(self, error)

    def close_session(self) -> str | None:
        """Close the client (failsafe first if armed or still owed), once, from any thread;
        the line on where the failsafe went, if one was sent (also kept in `close_outcome`)."""
        with self._close_lock:
            if not self._session_closed:
                self._session_closed = True
                self.close_outcome = self.session.close()
            return self.close_outcome

    @property
    def failsafe_owed(self) -> str:
        """After closing: the failsafe still owed, in words (empty: nothing owed)."""
        return debt_text(self.client.snapshot())

    # -- messages from the panes ---------------------------------------------------------
    def on_servo_slider_changed(self, event: ServoSlider.Changed) -> None:
        event.slider.delivered()  # the next refresh may mirror the client's value again
        if self.throttle.holds(event.slider.number):
            self._held(event.slider)  # a move that beat the lock's repaint: never sent
            return
        # Refused only in a race with a disarm; the client logs and counts that itself.
        self._moved_at = time.monotonic()
        self.client.set_servo(event.slider.number, event.value)

    def on_servo_slider_refused(self, event: ServoSlider.Refused) -> None:
        if self.client.snapshot().arm is ArmState.ARMED and self.throttle.holds(
            event.slider.number
        ):
            self._held(event.slider)
            return
        # Through the client all the same, so the refusal is logged and counted in one place.
        self.client.set_servo(event.slider.number, event.value)

    def _held(self, slider: ServoSlider) -> None:
        self.note(
            f"servo {slider.number} ({slider.servo_name}) is LOCKED: {self.throttle.hint} "
            "(a motor: its failsafe is 0); nothing sent"
        )

    def action_exact_value(self) -> None:
        """`=`: the exact-value entry for the selected servo, opened at once (the pane's
        priority binding runs this in the app's loop), so keys typed behind `=` reach it."""
        slider = self._servopane.selected

        def entered(value: int | None) -> None:
            if value is not None:
                slider.request(value)

        self.push_screen(
            ValueEntry(slider.number, slider.servo_name, slider.servo_range, slider.value), entered
        )

    # -- command palette -------------------------------------------------------------------
    def action_command_palette(self) -> None:
        """The palette, saying in its prompt what space does there: STOP, as everywhere
        (a search cannot hold a space; the entries need none)."""
        open_already = any(isinstance(s, CommandPalette) for s in self.screen_stack)
        if self.use_command_palette and not open_already:
            self.push_screen(CommandPalette(id="--command-palette", placeholder=PALETTE_PROMPT))

    def get_system_commands(self, screen: Screen) -> Iterable[SystemCommand]:
        # Ours only: see palette.py for why none of textual's.
        yield from console_commands(self, self._servopane)


# The factory is its own module; importing it from here keeps `tui.app.create_app`.
from .factory import create_app  # noqa: E402

__all__ = ["ConsoleApp", "create_app"]
