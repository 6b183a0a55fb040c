"""Replay test setup: fapemu:// registered, local time in UTC (the screens show clock times)."""

from __future__ import annotations

import time
from collections.abc import Iterator
from pathlib import Path

import pytest
from replay_sessions import Live, record_session

import emulator

emulator.register()


@pytest.fixture(autouse=True)
def _utc(monkeypatch: pytest.MonkeyPatch) -> Iterator[None]:
    monkeypatch.setenv("TZ", "UTC")
    time.tzset()
    yield
    monkeypatch.undo()
    time.tzset()


@pytest.fixture(scope="session")
def bench_session(tmp_path_factory: pytest.TempPathFactory) -> Live:
    """One recorded bench session, shared (it takes a second or two to make)."""
    return record_session(tmp_path_factory.mktemp("live") / "bench.jsonl")


@pytest.fixture
def bench_capture(bench_session: Live, tmp_path: Path) -> Path:
    """A private copy of the bench capture, free to change."""
    copy = tmp_path / "bench.jsonl"
    copy.write_bytes(bench_session.path.read_bytes())
    return copy
