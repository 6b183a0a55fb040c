"""Pre-flight test helpers: a `fap-emulator --pty` board held like a person's bench."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from pathlib import Path

import pytest
from scripted_person import Emulator

RESTING = ("--rc", "128,128,0,128")
"""Sticks at rest where a bench transmitter leaves them (throttle closed)."""


@pytest.fixture
def bench(tmp_path: Path) -> Iterator[Callable[..., Emulator]]:
    """`bench(*defects)`: a pty board at 9600 baud, sticks resting, with those options."""
    boards: list[Emulator] = []

    def start(*options: str) -> Emulator:
        board = Emulator(tmp_path / f"board{len(boards)}", *RESTING, *options)
        boards.append(board)
        return board

    yield start
    for board in boards:
        board.stop()
