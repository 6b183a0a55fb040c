"""Console test setup: local time in UTC so log timestamps are fixed (fapemu:// is the
rootdir conftest's), and textual's key-press idle wait sized for an app that is never idle."""

from __future__ import annotations

import pytest
import textual._wait


@pytest.fixture(autouse=True)
def _utc(utc: None) -> None:
    """Every test here reads local time off the screen or a report: pinned to UTC."""


@pytest.fixture(autouse=True)
def _short_idle_waits(monkeypatch: pytest.MonkeyPatch) -> None:
    """`pilot.press` waits twice per key for the process to look idle: less than 1 ms of
    CPU in 20 ms, up to 1 s. The console is never that idle (its link thread polls, the
    emulator answers, the screen refreshes at 20 Hz), so every key cost ~100 ms. A 5 ms
    window counts as idle unless the process is busy all of it. Nothing relies on the
    wait: the tests wait on state with deadlines (tui_support.until)."""
    monkeypatch.setattr(textual._wait, "SLEEP_GRANULARITY", 0.005)
    monkeypatch.setattr(textual._wait, "SLEEP_IDLE", 0.005)
