"""Emulator test helpers: pyserial knows fapemu://, and each test gets a fresh board name."""

from __future__ import annotations

import itertools
from collections.abc import Iterator

import pytest

import emulator

emulator.register()

_names = itertools.count()


@pytest.fixture
def board_name() -> Iterator[str]:
    """A board name no other test uses; the board is forgotten afterwards."""
    name = f"test{next(_names)}"
    yield name
    emulator.forget_board(name)
