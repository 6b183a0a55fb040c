"""PreflightScreen: the pre-flight check (key P), its steps, the prompt, and the live values.

The check runs on a worker thread against the app's client (the same runner as
`fap-console preflight`); this screen is its person: it shows each instruction
and question and hands back the key pressed. Space is STOP here as everywhere:
the app sends the failsafe and closes the screen, the run stops at once, and the
partial report is written (the log says where). On the built-in emulator the
person's hands are keys: `m` flips the switch, `w` moves the stick asked for.

The prompt and the live line sit at the bottom, above the footer, so that no
terminal size that fits the screen at all hides the step under way; the step
table scrolls above them.
"""

from __future__ import annotations

import contextlib
import queue
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any, ClassVar, cast

from rich.cells import cell_len
from rich.table import Table
from rich.text import Text
from textual import events
from textual.app import ComposeResult
from textual.binding import Binding, BindingType
from textual.containers import Vertical, VerticalScroll
from textual.message import Message
from textual.screen import Screen
from textual.widgets import Static

from ...capture.records import state_dir
from ...preflight import report as reports
from ...preflight.model import FAIL, PASS, STEPS, TITLES, Limits, Report, StepReport
from ...preflight.runner import Preflight, Stopped
from ...state import ArmState
from ..widgets.footer import ConsoleFooter
from .main import TooSmall, too_small_text

if TYPE_CHECKING:
    from ...config import ConsoleConfig
    from ..app import ConsoleApp

SHOW_EVERY = 0.1
"""Seconds between live-value repaints (a stick read-back changes at every sample)."""
COUNTDOWN_JOIN = " · "
"""What the check puts between what it measures and a wait's countdown."""
VERDICT_BEFORE = "Pre-flight "
"""The verdict line's words before its verdict (PASS, FAIL, INCOMPLETE)."""

STYLES = {
    PASS: "bold green",
    FAIL: "bold red",
    "running": "bold yellow",
    "INCOMPLETE": "bold yellow",
}
ANSWER_KEYS = {"y": "y", "Y": "y", "n": "n", "N": "n", "r": "r", "s": "s", "enter": ""}


class ScreenPerson:
    """The runner's person on the worker thread: every call reaches the screen on the UI."""

    def __init__(self, screen: PreflightScreen) -> None:
        self.screen = screen
        self.answers: queue.Queue[str] = queue.Queue()
        self.stopped: str | None = None
        self.stopped_since: int | None = None
        """The event cursor before the console's STOP that stopped the run, if one did."""
        self.console: ConsoleApp | None = None
        self.opened_at = 0
        """The console (set as the screen mounts), and its event cursor then: a STOP of
        its after that cursor stopped this run."""
        self._shown = 0.0

    def _ui(self, method: Any, *args: Any) -> None:
        self.check()
        with contextlib.suppress(RuntimeError):  # the app is closing
            self.screen.app.call_from_thread(method, *args)

    def tell(self, text: str, cue: str = "") -> None:
        self._ui(self.screen.prompt, text, "", cue)

    def ask(self, text: str, keys: str) -> str:
        while not self.answers.empty():  # keys typed before the question answer nothing
            self.answers.get_nowait()
        # Enter answers what has ENTER ("\n") among its keys; a plain [y/n] needs y or n.
        self._ui(self.screen.prompt, text, keys)
        while True:
            try:
                answer = self.answers.get(timeout=0.05)
            except queue.Empty:
                self.check()
                continue
            if (answer or "\n") in keys:
                self._ui(self.screen.prompt, "", "")
                return answer

    def show(self, text: str) -> None:
        self.check()
        now = time.monotonic()
        if now - self._shown >= SHOW_EVERY:
            self._shown = now
            # Posted, not called: the sampling loop must never wait for a busy screen (a
            # stick swept in 2.4 s crosses 36 counts in a 170 ms wait, and its top is missed).
            self.screen.post_message(PreflightScreen.Live(text))

    def begin(self, name: str) -> None:
        self._ui(self.screen.step_begin, name)

    def done(self, step: StepReport) -> None:
        self._ui(self.screen.step_done, step)

    def check(self) -> None:
        if self.stopped is None:
            self._stop_seen()
        if self.stopped is not None:
            raise Stopped(self.stopped, self.stopped_since)

    def check_stop(self) -> None:
        """The screen is gone: the run is stopped, by the console's STOP if it saw one."""
        self._stop_seen()
        self.stopped = self.stopped or "STOP"

    def _stop_seen(self) -> None:
        """The console's STOP, seen at once: it marks `stopped_since` before the client
        sends the failsafe, so what the failsafe makes the client refuse (a probe) finds
        the run stopped, not failed; the screen's removal comes a moment later."""
        since = self.console.stopped_since if self.console is not None else None
        if since is not None and since >= self.opened_at:
            self.stopped, self.stopped_since = "STOP", since


MIN_WIDTH = 40
"""Columns the check's screen needs: a step's name, its result and a few words of it."""
MIN_HEIGHT = 16
"""Rows it needs for the step under way and all of its prompt at MIN_WIDTH (36 columns
inside the box): border 2, state 2 (`control SAFETY PILOT   DISARMED` wraps), the step's
row 1, the longest prompt 7 (a stick asked once more, with the emulator's key; no blank
above it when SHORT), what is measured 2 and its countdown 1, the footer 1. Below it (or
MIN_WIDTH) only a line saying so, and the keys: at 40x12 the countdown was pushed out of
the box. Wider, the prompt takes fewer lines (60x16 has rows to spare)."""
SHORT = 20
"""Below this many rows the prompt has no blank line above it: its rows are the prompt's."""


def emulator_hint(cue: str) -> str:
    """The key that does what `cue` asks, on the built-in emulator (its hands are keys)."""
    if cue.startswith("mode "):
        return "built-in emulator: m flips the switch"
    if cue.startswith("stick "):
        return "built-in emulator: w moves the stick for you"
    return ""


class PreflightScreen(Screen[None]):
    """The check's screen; `limits` is what `fap-console preflight`'s defaults are."""

    limits: ClassVar[Limits] = Limits()
    DEFAULT_CSS = """
    PreflightScreen { overflow: hidden hidden; }
    PreflightScreen #preflight-box { border: round $accent; height: 1fr; padding: 0 1; }
    PreflightScreen #preflight-state { height: auto; }
    PreflightScreen #preflight-table { height: 1fr; min-height: 1; scrollbar-size-vertical: 1; }
    PreflightScreen .preflight-step { height: auto; }
    PreflightScreen #preflight-prompt {
        height: auto; min-height: 3; margin-top: 1; text-style: bold;
    }
    PreflightScreen.-short #preflight-prompt { margin-top: 0; }
    PreflightScreen #preflight-live { height: auto; }
    PreflightScreen #too-small { display: none; height: auto; text-style: bold; }
    PreflightScreen.-too-small #too-small { display: block; }
    PreflightScreen.-too-small #preflight-box { display: none; }
    """
    BINDINGS: ClassVar[list[BindingType]] = [
        Binding("space", "app.stop", "STOP"),
        Binding("y", "answer('y')", "yes"),
        Binding("n", "answer('n')", "no"),
        Binding("r", "answer('r')", "reversed"),
        Binding("s", "answer('s')", "skip"),
        Binding("enter", "answer('')", "go on"),
        Binding("m", "flip", "flip the switch"),
        Binding("w", "hand", "move the stick"),
        # Not asked for: the emulator's switch flipped mid-stick would be measured as a
        # stick moving (AUTO's values read back), so it waits for its prompt.
        Binding("m,w", "not_now", show=False),
        Binding("escape", "leave", "leave"),
        Binding("q", "quit_console", "Quit"),
        # Another port, arming, fast write, polling or the throttle's unlock under a
        # running check would pull the board from under it: the check does those itself.
        Binding("a,o,f,p,u", "blocked", show=False),
    ]

    _app: ConsoleApp
    """The app, kept by the worker thread (a screen STOP removed has no app of its own)."""

    class Live(Message):
        """What is being measured now (from the check's thread: post_message is safe)."""

        def __init__(self, text: str) -> None:
            super().__init__()
            self.text = text

    def on_preflight_screen_live(self, message: Live) -> None:
        self.live(message.text)

    def __init__(self, base: Path | None = None, *, autostart: bool = True) -> None:
        super().__init__()
        self.base = base
        self.autostart = autostart
        self.person = ScreenPerson(self)
        self.keys = ""
        """The keys the current question takes ("\\n" is Enter); empty when none is asked."""
        self.cue = ""
        """What the current instruction asks of the hands (the runner's cue), or ""."""
        self.results: dict[str, StepReport] = {}
        self.current: str | None = STEPS[0]
        self.text = ""
        self._verdict_shown = False
        """`text` is the verdict line (`_verdict_text`), whose verdict word is coloured."""
        self.report_path: Path | None = None
        self.verdict: str | None = None
        """PASS / FAIL / INCOMPLETE once the run has ended (the report may still be written)."""
        self._live = ""
        """What is being measured now, as the check said it (`live`)."""

    @property
    def console(self) -> ConsoleApp:
        return cast("ConsoleApp", self.app)  # the only app this screen is pushed on

    def compose(self) -> ComposeResult:
        yield TooSmall("", id="too-small", markup=False)
        with Vertical(id="preflight-box") as box:
            box.border_title = "Pre-flight check (space STOPs, escape leaves)"
            yield Static(id="preflight-state", markup=False)
            with VerticalScroll(id="preflight-table"):
                for name in STEPS:
                    yield Static(id=f"step-{name}", classes="preflight-step", markup=False)
            yield Static(id="preflight-prompt", markup=False)
            yield Static(id="preflight-live", markup=False)
        yield ConsoleFooter(compact=True, show_command_palette=False)

    def on_mount(self) -> None:
        self.person.console = self.console
        self.person.opened_at = self.console.client.events_since(0)[0]
        self._paint()
        self.show_state()
        self.set_interval(0.25, self.show_state)
        if self.autostart:
            self.run_worker(self._run, thread=True, exit_on_error=False, name="preflight")

    def on_unmount(self) -> None:
        if self.person.stopped is None:
            # Removed by the console's STOP (space, or escape here), which has sent the
            # failsafe already: the run reports how that went, and sends no other. Removed
            # any other way (the app exiting): the run STOPs itself.
            self.person.check_stop()

    def on_resize(self, event: events.Resize) -> None:
        self.call_after_refresh(self._live_again)  # split for the new width, or joined
        width, height = event.size
        small = width < MIN_WIDTH or height < MIN_HEIGHT
        if small != self.has_class("-too-small"):
            self.set_class(small, "-too-small")
            self.app.refresh_bindings()  # the footer: only what acts at this size
        self.set_class(height < SHORT, "-short")
        self.query_one(TooSmall).update(
            too_small_text(width, height, MIN_WIDTH, MIN_HEIGHT) + " (space STOPs, q quits)"
        )

    # -- what the runner shows ------------------------------------------------------
    def prompt(self, text: str, keys: str, cue: str = "") -> None:
        if text or not keys:
            self.text = text
            self._verdict_shown = False
            self.cue = cue
            board = self._board() if cue.startswith("stick ") else None
            if board is not None:
                # The built-in emulator's sticks drift until a hand takes them; a
                # transmitter's rest while its pilot reads the prompt. Drifting on (up to
                # 90 counts a second) until `w`, stick 1 went low before its sweep went high:
                # "reversed", a FAIL for a stick the person moved the right way.
                board.rest_sticks()
        self.keys = keys
        if keys:
            # A question waits for the person, not for a deadline: the last wait's
            # countdown stood still under it (`Did stick 1 ...? [y/n]` over `24 s left`).
            self.live(self._live.split(COUNTDOWN_JOIN)[0])
        self._paint()
        self.refresh_bindings()

    def live(self, text: str) -> None:
        self._live = text
        with contextlib.suppress(Exception):
            line = self.query_one("#preflight-live", Static)
            if cell_len(text) > line.size.width > 0:
                # Each part on a line of its own (`stick 1 ...: now 128, min 0, max 255 ·
                # 12 s left`): wrapped, the countdown was cut or split.
                text = text.replace(COUNTDOWN_JOIN, "\n")
            line.update(Text(text, style="dim"))
        self._show_current()  # the table is what the prompt and this line leave it

    def _live_again(self) -> None:
        self.live(self._live)

    def step_begin(self, name: str) -> None:
        """`name` is under way: the marker is on it (again, when a failed step repeats)."""
        self.current = name
        self.results.pop(name, None)
        self._paint()

    def step_done(self, step: StepReport) -> None:
        self.results[step.name] = step
        self.live("")
        self._paint()

    def writing(self, report: Report) -> None:
        """The run ended: its verdict at once, while the report is written."""
        self.current = None
        self.verdict = report.result
        self._verdict_text(report, "Writing the report...")
        self.keys = self.cue = ""
        self.live("")
        self._paint()
        self.refresh_bindings()

    def finished(
        self, report: Report, path: Path | None, error: str | None, drawing: bool = False
    ) -> None:
        self.current = None
        self.verdict = report.result
        self.report_path = path
        where = f"report: {path}" if path is not None else f"no report: {error}"
        if drawing:
            where += " (drawing its plot...)"
        self._verdict_text(report, where)
        self.keys = self.cue = ""
        self._paint()
        self.refresh_bindings()

    def _verdict_text(self, report: Report, then: str) -> None:
        self.text = f"{VERDICT_BEFORE}{report.result}. {report.failsafe}.\n{then}"
        self._verdict_shown = True

    def _board(self) -> Any:
        return self.console.session.board()

    def _prompt_text(self) -> Text:
        text = Text(self.text)
        if self.verdict is not None and self._verdict_shown:
            at = len(VERDICT_BEFORE)
            text.stylize(STYLES.get(self.verdict, ""), at, at + len(self.verdict))
        hint = emulator_hint(self.cue) if self._board() is not None else ""
        if hint:
            text.append(f"\n({hint})", style="not bold")
        return text

    def _paint(self) -> None:
        for name in STEPS:
            step = self.results.get(name)
            word = step.result if step else ("running" if name == self.current else "")
            mark = ">" if name == self.current else " "
            row = Table.grid(expand=True)
            row.add_column("step", no_wrap=True, width=11)
            row.add_column("result", no_wrap=True, width=8)
            row.add_column("found", ratio=1)
            row.add_row(
                Text(f"{mark} {name}", style="bold" if name == self.current else ""),
                Text(word, style=STYLES.get(word, "")),
                Text(step.summary)
                if step
                else Text(TITLES[name], overflow="ellipsis", no_wrap=True),
            )
            with contextlib.suppress(Exception):  # not mounted yet, or gone after STOP
                self.query_one(f"#step-{name}", Static).update(row)
        with contextlib.suppress(Exception):
            self.query_one("#preflight-prompt", Static).update(self._prompt_text())
        self._show_current()

    def _show_current(self) -> None:
        """The step under way in view in the table, after the layout (the table's height
        is what the prompt and the live line below it leave)."""
        with contextlib.suppress(Exception):
            if self.current is not None:
                row = self.query_one(f"#step-{self.current}", Static)
                self.call_after_refresh(row.scroll_visible, animate=False)

    def show_state(self) -> None:
        """Who has the board, in words: the check arms, and the switch moves control."""
        snap = self.console.client.snapshot()
        text = Text()
        text.append(f"link {snap.link}", style="bold")
        text.append(f"   control {snap.control}   ")
        text.append(str(snap.arm), style="bold reverse" if snap.arm is ArmState.ARMED else "bold")
        with contextlib.suppress(Exception):
            self.query_one("#preflight-state", Static).update(text)

    # -- keys -----------------------------------------------------------------------
    def check_action(self, action: str, parameters: tuple[object, ...]) -> bool | None:
        if self.has_class("-too-small") and action in ("answer", "flip", "hand"):
            return False  # the prompt is not on the screen: the app refuses these keys
        if action == "answer":
            key = str(parameters[0]) if parameters else ""
            return (key or "\n") in self.keys
        if action == "flip":
            return self.cue.startswith("mode ") and self._board() is not None
        if action == "hand":
            return self.cue.startswith("stick ") and self._board() is not None
        return True

    def action_answer(self, key: str) -> None:
        if (key or "\n") in self.keys:
            self.person.answers.put(key)

    def action_flip(self) -> None:
        """The built-in emulator's switch, as the instruction asks (the check sees it)."""
        board = self._board()
        if board is None or not self.cue.startswith("mode "):
            return
        mode = self.cue.removeprefix("mode ")
        board.set_mode(mode)
        self.console.note(f"emulator: switch set to {mode}")

    def action_not_now(self) -> None:
        if self._board() is not None:
            self.console.note(
                "not now: the pre-flight says when to flip the switch or move a stick"
            )

    def action_hand(self) -> None:
        """The built-in emulator's hand does what the instruction asks of the sticks."""
        board = self._board()
        if board is None or not self.cue.startswith("stick "):
            return
        from emulator.control import handle

        handle(board, self.cue)
        self.console.note(f"emulator: {self.cue}")

    async def action_quit_console(self) -> None:
        """Quit as `q` does everywhere; the report says the console quit, not STOP."""
        self.person.stopped = self.person.stopped or "the console quit"
        await self.console.action_quit()

    def action_blocked(self) -> None:
        self.console.note("not during the pre-flight check: it arms and reads the board itself")

    def action_leave(self) -> None:
        """Leave; a check still running stops (failsafe) and writes its partial report."""
        if self.current is not None:
            self.console.action_stop()
        else:
            self.dismiss(None)

    # -- the worker thread ------------------------------------------------------------
    def _run(self) -> None:
        app = self._app = self.console  # kept: once STOP has removed the screen, it has no app
        check = Preflight(app.client, app.config, self.person, limits=self.limits)
        try:
            report = check.run()
        except Stopped:
            report = check.report
        except Exception as e:  # a bug must not lose the report; the runner STOPped already
            check.report.interrupted = check.report.interrupted or f"internal error: {e}"
            report = check.report
        self._to_ui(self._shown_if_attached, "writing", report)
        base = self.base or state_dir() / "preflight"
        path: Path | None = None
        error: str | None = None
        try:
            reports.check_base(base)
            folder = reports.run_folder(base, report.port, report.started)
            folder.mkdir(parents=True)
            self._keep_the_checks_capture(report, folder, app.config)
            path = reports.write(report, folder, junit=False, with_plot=False)
            self._to_ui(self._shown_if_attached, "finished", report, path, None, True)
            reports.add_plot(report, folder)
        except (reports.ReportUnwritable, OSError) as e:
            error = str(e) if isinstance(e, reports.ReportUnwritable) else e.strerror or str(e)
        line = f"pre-flight {report.result}" + (
            f" ({report.interrupted})" if report.interrupted else ""
        )
        line += f": report: {path}" if path else f": {error}"
        self._to_ui(self._after, report, path, error, line)

    @staticmethod
    def _keep_the_checks_capture(report: Report, folder: Path, config: ConsoleConfig) -> None:
        """The console's capture covers its whole session: the report keeps the check's part
        (its plot shows the check, not the session before it)."""
        if report.capture is None or report.finished is None:
            return
        mine = folder / reports.CAPTURE
        try:
            reports.slice_capture(
                Path(report.capture), mine, report.started, report.finished, config
            )
        except OSError:
            return  # the session's capture stays named; the plot then shows all of it
        report.capture = str(mine)

    def _to_ui(self, method: Any, *args: Any) -> None:
        with contextlib.suppress(RuntimeError):  # the app is closing
            self._app.call_from_thread(method, *args)

    def _shown_if_attached(self, what: str, *args: Any) -> None:
        if self.is_attached:
            getattr(self, what)(*args)

    def _after(self, report: Report, path: Path | None, error: str | None, line: str) -> None:
        self._app.note(line)
        if self.is_attached:
            self.finished(report, path, error)
