"""Dead-man timing: while armed, an operator who pressed no key for `timeout` s loses control.

Pure: no textual, no threads, no clock of its own (time is an argument), so it
is tested on virtual time. The console calls `operator(now)` for every key,
click or paste of the person at the terminal (never for its own probes, polls
or re-sends, which would keep a board fed with nobody there: an SSH client
stopped by a stalled Wi-Fi link looks exactly like that); the client's core
calls `tick(now, armed)` on the link thread (`ClientCore.service`), never the
UI's loop, which a terminal nobody reads can block; the answer says whether to
show the warning or to STOP now.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

DEFAULT_DEADMAN = 120.0
"""Seconds without a key while armed before the console STOPs (0: off)."""
WARN_FOR = 10.0
"""Seconds before the STOP during which the mode bar warns."""


@dataclass(frozen=True)
class Warn:
    """Show the countdown: `idle` s since the last key, STOP in `left` s."""

    idle: float
    left: float

    @property
    def text(self) -> str:
        idle = math.floor(self.idle)
        left = max(1, math.ceil(self.left))
        return f"no key for {idle} s: STOP in {left} s, any key keeps control"


@dataclass(frozen=True)
class Fire:
    """STOP now: armed and no key for `idle` s (at least the timeout)."""

    idle: float

    @property
    def reason(self) -> str:
        return f"dead-man: no key for {self.idle:.0f} s while armed: STOP (failsafe), DISARMED"


Verdict = Warn | Fire | None


class Deadman:
    """The operator-presence check for one console; see the module docstring."""

    def __init__(self, timeout: float = DEFAULT_DEADMAN, warn_for: float = WARN_FOR) -> None:
        if not math.isfinite(timeout) or timeout < 0:
            raise ValueError(f"dead-man timeout must be 0 (off) or above, got {timeout}")
        self.timeout = float(timeout)
        self.warn_for = min(warn_for, self.timeout)
        self._since: float | None = None
        """Start of the current window: the later of arming (as first seen) and the last input."""
        self._fired = False

    @property
    def enabled(self) -> bool:
        return self.timeout > 0

    def operator(self, now: float) -> None:
        """The person at the terminal did something (a key, a click, a paste)."""
        if self._since is not None:
            self._since = max(self._since, now)
        self._fired = False

    def tick(self, now: float, armed: bool) -> Verdict:
        """What to do at `now`: None (nothing), Warn (show it), or Fire (STOP, once)."""
        if not self.enabled or not armed:
            self._since = None
            self._fired = False
            return None
        if self._since is None:
            self._since = now  # just armed: the window starts here
        if self._fired:
            return None  # the STOP is on its way; the disarm has not shown yet
        idle = now - self._since
        if idle >= self.timeout:
            self._fired = True
            return Fire(idle)
        if idle >= self.timeout - self.warn_for:
            return Warn(idle, self.timeout - idle)
        return None
