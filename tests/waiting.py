"""Waiting on what another thread or process does: the suite's one deadline loop.

A wait ends the moment its condition holds. The deadline only bounds how long a broken
run takes to fail: it is generous (the machine is shared, other suites run beside this
one) and is never an assertion's margin. Nothing here measures how fast anything was.
"""

from __future__ import annotations

import time
from collections.abc import Awaitable, Callable
from typing import TypeVar

T = TypeVar("T")

DEADLINE = 10.0
"""Seconds a wait may take before the test fails."""

PROCESS_DEADLINE = 3 * DEADLINE
"""Seconds for what a new Python process must do first: start and import textual or
matplotlib (the pre-flight's plot is drawn in one), which a loaded machine makes slow."""

POLL = 0.005
"""Seconds between looks at a condition that has no event to wait on (another thread's
counter, another process's file or socket)."""


def wait_for(condition: Callable[[], T], what: str, timeout: float = DEADLINE) -> T:
    """`condition()`'s first true value; AssertionError naming `what` after `timeout` s."""
    deadline = time.monotonic() + timeout
    while not (value := condition()):
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out after {timeout:g} s waiting for {what}")
        time.sleep(POLL)
    return value


async def wait_for_async(
    condition: Callable[[], T],
    what: str,
    pause: Callable[[], Awaitable[object]],
    timeout: float = DEADLINE,
) -> T:
    """As `wait_for`, letting an event loop run (`await pause()`) between looks."""
    deadline = time.monotonic() + timeout
    while not (value := condition()):
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out after {timeout:g} s waiting for {what}")
        await pause()
    return value
