"""Console test setup: fapemu:// registered, local time in UTC so log timestamps are fixed."""

from __future__ import annotations

import time
from collections.abc import Iterator

import pytest

import emulator

emulator.register()


@pytest.fixture(autouse=True)
def _utc(monkeypatch: pytest.MonkeyPatch) -> Iterator[None]:
    """Log lines show local time: pin it, so a snapshot reads the same on every machine."""
    monkeypatch.setenv("TZ", "UTC")
    time.tzset()
    yield
    monkeypatch.undo()
    time.tzset()
