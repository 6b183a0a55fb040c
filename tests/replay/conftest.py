"""Replay test setup: local time in UTC (the screens show clock times); fapemu:// is the rootdir
conftest's."""

from __future__ import annotations

from pathlib import Path

import pytest
from replay_sessions import Live, record_session


@pytest.fixture(autouse=True)
def _utc(utc: None) -> None:
    """Every test here reads local time off the screen or a report: pinned to UTC."""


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
