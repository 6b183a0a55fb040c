"""Suite-wide fixtures: the user's real state directory kept out; fresh fapemu:// board names."""

from __future__ import annotations

import itertools
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

import emulator
from fap_console.ports import register_emulator

register_emulator()  # as the CLI and create_app do: fapemu:// opens like any port


@pytest.fixture(autouse=True)
def _isolated_state_dir(
    tmp_path_factory: pytest.TempPathFactory, monkeypatch: pytest.MonkeyPatch
) -> Path:
    """Captures and other state land in a temporary XDG state dir, never in ~/.local/state."""
    state = tmp_path_factory.mktemp("xdg-state")
    monkeypatch.setenv("XDG_STATE_HOME", str(state))
    return state


# fapemu:// boards live for the whole process: one counter keeps every test's board its own.
_board_names = itertools.count()


@pytest.fixture
def board_name() -> Iterator[str]:
    """A fapemu:// board name no other test uses; the board is forgotten afterwards."""
    name = f"board{next(_board_names)}"
    yield name
    emulator.forget_board(name)


@pytest.fixture
def utc(monkeypatch: pytest.MonkeyPatch) -> Iterator[None]:
    """Local time pinned to UTC, so log lines and snapshots read the same on every machine."""
    monkeypatch.setenv("TZ", "UTC")
    time.tzset()
    yield
    monkeypatch.undo()
    time.tzset()
