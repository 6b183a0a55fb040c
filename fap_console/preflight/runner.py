"""`Preflight`: runs the steps in order against a started BoardClient, with a Person.

The person is the headless prompter (commands/preflight.py) or the TUI screen;
both answer `ask` with one key. Whatever ends the run (the end, a failure,
Ctrl-C, STOP, the person gone) it ends with STOP: the failsafe values, then
DISARMED, and the report holds every step that ran.
"""

from __future__ import annotations

import contextlib
import math
import time
from collections.abc import Callable, Sequence
from contextlib import AbstractContextManager
from dataclasses import dataclass
from typing import Any, Protocol

from .. import signals
from ..client.messages import owed_words
from ..config import ConsoleConfig
from ..errors import FapError, NotSent
from ..events import ArmChanged
from ..state import ArmState, LinkState
from .model import ENTER, FAIL, PASS, SKIPPED, STEPS, TITLES, Limits, Report, StepReport
from .probes import AUTO, MANUAL, Hands, NoAnswer

POLL = 0.02
"""Seconds between probes while waiting for the switch (each is also a round trip)."""
FAILSAFE_WAIT = 3.0


class Stopped(Exception):
    """The person stopped the run (STOP in the TUI, end of input headless).

    `since`: the client's event cursor just before a STOP already sent for it (the
    console's STOP key, escape from a running check): the run reports how that STOP went
    instead of sending a second one (two STOPs, two failsafes, twice the log lines)."""

    def __init__(self, why: str, since: int | None = None) -> None:
        super().__init__(why)
        self.since = since


class Person(Protocol):
    """Who the check talks to; every method may raise Stopped (or KeyboardInterrupt)."""

    def tell(self, text: str, cue: str = "") -> None:
        """An instruction that needs no key (the console watches for it to happen).

        `cue` is what is asked, as the emulator's control line that would do it
        (`mode manual`, `stick 2 sweep 128`): the console's built-in emulator offers
        a key for it; "" when nothing is asked of the hands."""

    def ask(self, text: str, keys: str) -> str:
        """A question; returns one of `keys`, "" for Enter (ENTER among `keys` when Enter
        answers it: the text then says "press Enter" or "Enter if unsure"). Text ends
        [y/n] or press Enter."""

    def show(self, text: str) -> None:
        """What is being measured now (the TUI shows it live; headless may drop it)."""

    def begin(self, name: str) -> None:
        """Step `name` is the one under way (next, or again when a failed step repeats)."""

    def done(self, step: StepReport) -> None:
        """A step ended."""

    def check(self) -> None:
        """Raise Stopped if the run was stopped."""


@dataclass(frozen=True)
class StopOutcome:
    """How the failsafe a STOP sent went: the client's line, and what it says as values."""

    line: str
    confirmed: bool = False
    """The board echoed every failsafe frame."""
    refused: bool = False
    """The safety pilot refused a failsafe frame (0xFE): it has control."""


class Preflight:
    def __init__(
        self,
        client: Any,
        config: ConsoleConfig,
        person: Person,
        *,
        steps: Sequence[str] = STEPS,
        limits: Limits = Limits(),  # noqa: B008 - frozen
        clock: Callable[[], float] = time.monotonic,
        wall: Callable[[], float] = time.time,
        sleep: Callable[[float], None] = time.sleep,
        shield: Callable[[], AbstractContextManager[object]] = contextlib.nullcontext,
    ) -> None:
        """`shield` guards the closing STOP (headless: Ctrl-C is held until it is out)."""
        self.client = client
        self.config = config
        self.person = person
        self.steps = [s for s in STEPS if s in steps]
        self.limits = limits
        self.clock = clock
        self.wall = wall
        self.sleep = sleep
        self.shield = shield
        self.hands = Hands(client, clock, person.check)
        self.report = Report(client.snapshot().port, wall())
        self.current: str | None = None
        self._stopped_since: int | None = None
        """Set when a STOP already sent ended the run: finish reports it, sends no other."""
        self.rearm = False
        """The person's y to repeating a failed armed step was the consent to arm again."""

    # -- the run --------------------------------------------------------------------
    def run(self) -> Report:
        """All the steps; on any exit, STOP and the report (re-raising what interrupted it)."""
        from . import steps as step_code

        try:
            for index, name in enumerate(self.steps):
                self.current = name
                self.person.begin(name)
                if index and not self._start(index, name):
                    self._record(StepReport(name, SKIPPED, "skipped by the person"))
                    continue
                while True:
                    step = self._timed(name, getattr(step_code, name))
                    self.rearm = False
                    self._record(step)
                    if step.result != FAIL:
                        break
                    if not self._repeat(step):
                        break
                    self.report.steps.remove(step)
                    self.person.begin(name)
            self.current = None
        except BaseException as e:  # Ctrl-C, STOP, the person gone: failsafe, partial report
            self.interrupted(e)
            raise
        finally:
            with self.shield():
                self.finish()
        return self.report

    def _repeat(self, step: StepReport) -> bool:
        """Ask whether to repeat a failed step; armed, STOP first (nothing moves while the
        person reads), and a y arms again."""
        if not self.armed():
            return self.person.ask(f"{step.name}: FAIL. Repeat this step? [y/n]", "yn") == "y"
        line = self.stop()
        step.evidence["stopped"] = line
        owed = self.client.snapshot().owed
        if owed:
            # Repeating arms again, and while the failsafe is owed nothing else moves a
            # servo: the step's moves would wait behind a debt the board never pays.
            words = owed_words(owed)
            step.evidence["not_repeated"] = words
            self.person.ask(
                f"{step.name}: FAIL, so {line}. {words}: an armed step cannot run again until "
                "the board confirms the failsafe; press Enter",
                ENTER,
            )
            return False
        question = (
            f"{step.name}: FAIL, so {line}. y arms again (the failsafe values first) and "
            "repeats it. Repeat this step? [y/n]"
        )
        self.rearm = self.person.ask(question, "yn") == "y"
        return self.rearm

    def _start(self, index: int, name: str) -> bool:
        text = f"Next, {name} ({index + 1} of {len(self.steps)}): {TITLES[name]}."
        return self.person.ask(f"{text} s skips it; press Enter", "s" + ENTER) != "s"

    def _timed(self, name: str, code: Callable[[Preflight, StepReport], None]) -> StepReport:
        step = StepReport(name, summary="")
        started = self.clock()
        try:
            code(self, step)
        except NotSent as e:  # a failsafe while it probed (nothing moved): STOP, or a fault
            self.person.check()  # the console's STOP: Stopped, not a failed step
            step.result, step.summary = FAIL, str(e)
            step.evidence["error"] = str(e)
        except (NoAnswer, FapError) as e:  # a timeout, the link gone, an echo that differs
            # A request the console's STOP cancelled ("cancelled by STOP") is the STOP's:
            # Stopped, not a board that stopped answering (loaded CI: the switch step's
            # read was on the wire when escape came, and the run said FAIL).
            self.person.check()
            step.result, step.summary = FAIL, f"the board stopped answering: {e}"
            step.evidence["error"] = str(e)
        step.seconds = self.clock() - started
        return step

    def _record(self, step: StepReport) -> None:
        self.report.steps.append(step)
        self.person.done(step)

    def interrupted(self, error: BaseException) -> None:
        why = str(error) or type(error).__name__
        if isinstance(error, KeyboardInterrupt):
            why = "Ctrl-C"
        if isinstance(error, SystemExit) and isinstance(error.code, int) and error.code > 128:
            why = signals.name(error.code - 128)
        self.report.interrupted = why
        if isinstance(error, Stopped):
            self._stopped_since = error.since
        if self.current is not None and self.report.step(self.current) is None:
            step = StepReport(self.current, SKIPPED, f"interrupted ({why}) before it ended")
            step.evidence["interrupted"] = why
            self.report.steps.append(step)
        self.current = None

    def finish(self) -> None:
        """STOP (failsafe, then disarm), wait for the board's answer, mark the steps not run."""
        done = {s.name for s in self.report.steps}
        for name in self.steps:
            if name not in done:
                self.report.steps.append(StepReport(name, SKIPPED, "not run"))
        order = {n: i for i, n in enumerate(STEPS)}
        self.report.steps.sort(key=lambda s: order[s.name])
        if self.report.failsafe is None:
            self.report.failsafe = self.stop_outcome(self._stopped_since).line
        self.report.finished = self.wall()
        self.report.capture = str(self.client.capture_path) if self.client.capture_path else None

    def stop(self) -> str:
        """STOP and the client's line on how the failsafe went (waits up to FAILSAFE_WAIT)."""
        return self.stop_outcome().line

    def stop_outcome(self, since: int | None = None) -> StopOutcome:
        """STOP and how the failsafe went, in the client's line and as values; with `since`
        (the event cursor before a STOP already sent), how that STOP went."""
        if since is None:
            cursor, _ = self.client.events_since(0)
            self.client.stop()
        else:
            cursor = since
        deadline = self.clock() + FAILSAFE_WAIT
        while self.clock() < deadline:
            cursor, events = self.client.events_since(cursor)
            for e in events:
                if isinstance(e, ArmChanged) and e.failsafe is not None and e.failsafe.final:
                    return StopOutcome(e.reason, e.confirmed is True, bool(e.refused))
            snap = self.client.snapshot()
            if snap.link is LinkState.DISCONNECTED:
                line = f"STOP: link is DISCONNECTED, no failsafe sent ({snap.link_detail})"
                return StopOutcome(line)
            self.sleep(POLL)
        return StopOutcome(f"STOP: no answer about the failsafe within {FAILSAFE_WAIT:g} s")

    # -- helpers the steps share -------------------------------------------------------
    def wait_for_mode(self, target: str, prompt: str, step: StepReport, key: str) -> bool:
        """Tell the person `prompt`, probe until the board is in `target`; record the times.

        To MANUAL: the first evidence is a read-back that left the held values
        or a refusal; detection is the refusal (0xFE) of a probe. To AUTO: an echo.
        """
        self.person.tell(prompt, f"mode {target.lower()}")
        shown = self.clock()
        first: tuple[float, str] | None = None
        deadline = shown + self.limits.timeout
        while self.clock() < deadline:
            self.person.show(f"waiting for {target}: {countdown(deadline - self.clock())}")
            mode = self.hands.probe(1)
            if mode is None:
                raise NoAnswer("no held value to probe with (did the step start in MANUAL?)")
            now = self.clock()
            if mode == target:
                first = first or (now, "0xFE to a probe" if target == MANUAL else "probe echoed")
                step.evidence[key] = {
                    "prompt_to_evidence_ms": _ms(first[0] - shown),
                    "prompt_to_detected_ms": _ms(now - shown),
                    "evidence_to_detected_ms": _ms(now - first[0]),
                    "first_evidence": first[1],
                }
                return True
            if target == MANUAL and first is None:
                values = self.hands.read_all()
                if any(
                    h is not None and v != h for v, h in zip(values, self.hands.held, strict=True)
                ):
                    first = (self.clock(), f"read-back {_vals(values)} left the held values")
            self.sleep(POLL)
        step.evidence[key] = {
            "detected": False,
            "waited_s": round(self.limits.timeout, 3),
            "first_evidence": first[1] if first else None,
        }
        return False

    def ensure_auto(self, step: StepReport) -> bool:
        """The board in AUTO with held values known; if not, ask for the switch to AUTO."""
        if self.hands.learn_held() == AUTO:
            return True
        step.evidence["started_in"] = MANUAL
        if self.hands.held[0] is None:
            step.result = FAIL
            step.summary = (
                "the board is in MANUAL and holds no value known to be safe to re-send: "
                "put the switch to AUTO and repeat the step"
            )
            return False
        return self.wait_for_mode(
            AUTO, "Flip the safety pilot's switch to AUTO now", step, "to_auto"
        )

    def armed(self) -> bool:
        return self.client.snapshot().arm is ArmState.ARMED


def countdown(seconds: float) -> str:
    """`12 s left`: a wait's time to go, in whole seconds rounded up (0 only at the end)."""
    return f"{max(0, math.ceil(seconds))} s left"


def _ms(seconds: float) -> float:
    return round(seconds * 1000, 1)


def _vals(values: Sequence[int]) -> str:
    return ",".join(map(str, values))


__all__ = ["FAIL", "PASS", "SKIPPED", "Person", "Preflight", "Stopped"]
