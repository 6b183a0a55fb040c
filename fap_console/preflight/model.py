"""What a pre-flight run found: one StepReport per step, with its evidence, and the Report."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

STEPS = ("link", "switch", "sticks", "servos", "failsafe")
PASS, FAIL, SKIPPED = "PASS", "FAIL", "SKIPPED"
ENTER = "\n"
"""Among a question's keys: Enter answers it too (the person's `ask` returns "" for it)."""

TITLES = {
    "link": "the board answers: round trip, protocol self-check",
    "switch": "the safety pilot's switch takes over, and gives back",
    "sticks": "each stick's travel, rest, jitter and wiring (in MANUAL)",
    "servos": "each servo low, centre, high and back, echoes verified (armed)",
    "failsafe": "STOP: the failsafe values, confirmed by read-back",
}


@dataclass(frozen=True)
class Limits:
    """What the check accepts; the defaults are the issue's and a bench's."""

    travel: float = 0.90
    """Share of 0-255 a stick must cover."""
    jitter: int = 4
    """Largest spread (max - min) of a resting stick's read-back."""
    coupling: int = 24
    """Largest spread of a channel whose stick is not the one moved."""
    timeout: float = 30.0
    """Seconds to wait for the switch, or for a stick to be moved and rest."""
    hold: float = 0.5
    """Seconds each servo stays at each position, so the person sees it."""


@dataclass
class StepReport:
    name: str
    result: str = SKIPPED
    summary: str = "not run"
    """One line: what was found."""
    evidence: dict[str, Any] = field(default_factory=dict)
    """JSON-able values and times that back the result."""
    table: list[tuple[str, str]] = field(default_factory=list)
    """(what, found) rows for report.md."""
    seconds: float = 0.0

    def as_json(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "result": self.result,
            "summary": self.summary,
            "seconds": round(self.seconds, 3),
            **self.evidence,
        }


@dataclass
class Report:
    port: str
    started: float
    """Unix seconds (the runner's wall clock)."""
    steps: list[StepReport] = field(default_factory=list)
    finished: float | None = None
    interrupted: str | None = None
    """Why the run ended early (Ctrl-C, STOP, end of input), or None."""
    failsafe: str | None = None
    """How the failsafe the run ended with went (the client's one line)."""
    capture: str | None = None
    suggested_config: str | None = None

    @property
    def result(self) -> str:
        """PASS only when every step ran and passed; FAIL if one failed; else INCOMPLETE."""
        if any(s.result == FAIL for s in self.steps):
            return FAIL
        if self.interrupted is None and all(s.result == PASS for s in self.steps):
            return PASS
        return "INCOMPLETE"

    def step(self, name: str) -> StepReport | None:
        return next((s for s in self.steps if s.name == name), None)
