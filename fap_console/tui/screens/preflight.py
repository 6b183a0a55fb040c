"""PreflightScreen: the pre-flight check (key P), its steps, the prompt, and the live values.

The check runs on a worker thread against the app's client (the same runner as
`fap-console preflight`); this screen is its person: it shows each instruction
and question and hands back the key pressed. Space is STOP here as everywhere:
the app sends the failsafe and closes the screen, the run stops at once, and the
partial report is written (the log says where).
"""

from __future__ import annotations

import contextlib
import queue
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any, ClassVar, cast

from rich.table import Table
from rich.text import Text
from textual.app import ComposeResult
from textual.binding import Binding, BindingType
from textual.containers import Vertical
from textual.screen import Screen
from textual.widgets import Static

from ...capture import state_dir
from ...preflight import report as reports
from ...preflight.model import FAIL, PASS, STEPS, TITLES, Limits, Report, StepReport
from ...preflight.runner import Preflight, Stopped
from ...state import ArmState
from ..widgets.footer import ConsoleFooter

if TYPE_CHECKING:
    from ..app import ConsoleApp

SHOW_EVERY = 0.1
"""Seconds between live-value repaints (a stick read-back changes at every sample)."""
STYLES = {PASS: "bold green", FAIL: "bold red", "running": "bold yellow"}
ANSWER_KEYS = {"y": "y", "Y": "y", "n": "n", "N": "n", "r": "r", "s": "s", "enter": ""}


class ScreenPerson:
    """The runner's person on the worker thread: every call reaches the screen on the UI."""

    def __init__(self, screen: PreflightScreen) -> None:
        self.screen = screen
        self.answers: queue.Queue[str] = queue.Queue()
        self.stopped: str | None = None
        self._shown = 0.0

    def _ui(self, method: Any, *args: Any) -> None:
        self.check()
        with contextlib.suppress(RuntimeError):  # the app is closing
            self.screen.app.call_from_thread(method, *args)

    def tell(self, text: str) -> None:
        self._ui(self.screen.prompt, text, "")

    def ask(self, text: str, keys: str) -> str:
        while not self.answers.empty():  # keys typed before the question answer nothing
            self.answers.get_nowait()
        # Enter answers what says "press Enter" or "Enter if unsure"; a plain [y/n] needs y or n.
        allowed = keys + ("\n" if "Enter" in text else "")
        self._ui(self.screen.prompt, text, allowed)
        while True:
            try:
                answer = self.answers.get(timeout=0.05)
            except queue.Empty:
                self.check()
                continue
            if (answer or "\n") in allowed:
                self._ui(self.screen.prompt, "", "")
                return answer

    def show(self, text: str) -> None:
        now = time.monotonic()
        if now - self._shown >= SHOW_EVERY:
            self._shown = now
            self._ui(self.screen.live, text)

    def done(self, step: StepReport) -> None:
        self._ui(self.screen.step_done, step)

    def check(self) -> None:
        if self.stopped is not None:
            raise Stopped(self.stopped)


class PreflightScreen(Screen[None]):
    """The check's screen; `limits` is what `fap-console preflight`'s defaults are."""

    limits: ClassVar[Limits] = Limits()
    DEFAULT_CSS = """
    PreflightScreen #preflight-box { border: round $accent; height: 1fr; padding: 0 1; }
    PreflightScreen #preflight-state { height: 1; margin-bottom: 1; }
    PreflightScreen #preflight-steps { height: auto; margin-bottom: 1; }
    PreflightScreen #preflight-prompt { height: auto; min-height: 3; }
    PreflightScreen #preflight-live { height: auto; color: $text-muted; }
    """
    BINDINGS: ClassVar[list[BindingType]] = [
        Binding("space", "app.stop", "STOP"),
        Binding("y", "answer('y')", "yes"),
        Binding("n", "answer('n')", "no"),
        Binding("r", "answer('r')", "reversed"),
        Binding("s", "answer('s')", "skip"),
        Binding("enter", "answer('')", "go on"),
        Binding("escape", "leave", "leave"),
        Binding("q", "quit_console", "Quit"),
        # Another port, arming, fast write or polling under a running check would
        # pull the board from under it: the check does those itself.
        Binding("a,o,f,p", "blocked", show=False),
    ]

    def __init__(self, base: Path | None = None, *, autostart: bool = True) -> None:
        super().__init__()
        self.base = base
        self.autostart = autostart
        self.person = ScreenPerson(self)
        self.keys = ""
        """The keys the current question takes ("\\n" is Enter); empty when none is asked."""
        self.results: dict[str, StepReport] = {}
        self.current: str | None = STEPS[0]
        self.text = ""
        self.report_path: Path | None = None

    @property
    def console(self) -> ConsoleApp:
        return cast("ConsoleApp", self.app)  # the only app this screen is pushed on

    def compose(self) -> ComposeResult:
        with Vertical(id="preflight-box") as box:
            box.border_title = "Pre-flight check (space STOPs, escape leaves)"
            yield Static(id="preflight-state", markup=False)
            yield Static(id="preflight-steps", markup=False)
            yield Static(id="preflight-prompt", markup=False)
            yield Static(id="preflight-live", markup=False)
        yield ConsoleFooter(compact=True, show_command_palette=False)

    def on_mount(self) -> None:
        self._paint()
        self.show_state()
        self.set_interval(0.25, self.show_state)
        if self.autostart:
            self.run_worker(self._run, thread=True, exit_on_error=False, name="preflight")

    def on_unmount(self) -> None:
        self.person.stopped = self.person.stopped or "STOP"

    # -- what the runner shows ------------------------------------------------------
    def prompt(self, text: str, keys: str) -> None:
        if text or not keys:
            self.text = text
        self.keys = keys
        self._paint()
        self.refresh_bindings()

    def live(self, text: str) -> None:
        with contextlib.suppress(Exception):
            self.query_one("#preflight-live", Static).update(text)

    def step_done(self, step: StepReport) -> None:
        self.results[step.name] = step
        later = [s for s in STEPS if s not in self.results]
        self.current = later[0] if later else None
        self.live("")
        self._paint()

    def finished(self, report: Report, path: Path | None, error: str | None) -> None:
        self.current = None
        self.report_path = path
        where = f"report: {path}" if path is not None else f"no report: {error}"
        self.text = f"Pre-flight {report.result}. {report.failsafe}.\n{where}"
        self.keys = ""
        self._paint()

    def _paint(self) -> None:
        table = Table(box=None, show_header=False, pad_edge=False, expand=True)
        table.add_column("step", no_wrap=True)
        table.add_column("result", no_wrap=True)
        table.add_column("found", ratio=1)
        for name in STEPS:
            step = self.results.get(name)
            word = step.result if step else ("running" if name == self.current else "")
            mark = ">" if name == self.current else " "
            table.add_row(
                Text(f"{mark} {name}", style="bold" if name == self.current else ""),
                Text(word, style=STYLES.get(word, "dim")),
                Text(step.summary if step else TITLES[name], style="" if step else "dim"),
            )
        with contextlib.suppress(Exception):  # not mounted yet, or gone after STOP
            self.query_one("#preflight-steps", Static).update(table)
            self.query_one("#preflight-prompt", Static).update(Text(self.text, style="bold"))

    def show_state(self) -> None:
        """Who has the board, in words: the check arms, and the switch moves control."""
        snap = self.console.client.snapshot()
        text = Text()
        text.append(f"link {snap.link}", style="bold")
        text.append(f"   control {snap.control}   ")
        text.append(str(snap.arm), style="bold red" if snap.arm is ArmState.ARMED else "bold")
        with contextlib.suppress(Exception):
            self.query_one("#preflight-state", Static).update(text)

    # -- keys -----------------------------------------------------------------------
    def check_action(self, action: str, parameters: tuple[object, ...]) -> bool | None:
        if action == "answer":
            key = str(parameters[0]) if parameters else ""
            return (key or "\n") in self.keys
        return True

    def action_answer(self, key: str) -> None:
        if (key or "\n") in self.keys:
            self.person.answers.put(key)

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
        app = self.console
        check = Preflight(app.client, app.config, self.person, limits=self.limits)
        try:
            report = check.run()
        except Stopped:
            report = check.report
        except Exception as e:  # a bug must not lose the report; the runner STOPped already
            check.report.interrupted = check.report.interrupted or f"internal error: {e}"
            report = check.report
        base = self.base or state_dir() / "preflight"
        path: Path | None = None
        error: str | None = None
        try:
            reports.check_base(base)
            path = reports.write(
                report, reports.run_folder(base, report.port, report.started), junit=False
            )
        except reports.ReportUnwritable as e:
            error = str(e)
        line = f"pre-flight {report.result}" + (
            f" ({report.interrupted})" if report.interrupted else ""
        )
        line += f": report: {path}" if path else f": {error}"
        with contextlib.suppress(RuntimeError):
            app.call_from_thread(self._after, report, path, error, line)

    def _after(self, report: Report, path: Path | None, error: str | None, line: str) -> None:
        self.console.note(line)
        if self.is_attached:
            self.finished(report, path, error)
