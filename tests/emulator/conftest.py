"""Emulator test helpers: fapemu:// registered, fresh board names, emulator subprocesses."""

from __future__ import annotations

import sys
from collections.abc import Callable, Iterator

import pytest
from emulator_procs import EmulatorProcess, emulator_command

import emulator

emulator.register()


@pytest.fixture
def start_emulator() -> Iterator[Callable[..., EmulatorProcess]]:
    """Start emulator subprocesses; every one is killed when the test ends, pass or fail."""
    procs: list[EmulatorProcess] = []

    def start(*args: str, module: bool = False) -> EmulatorProcess:
        base = [sys.executable, "-m", "emulator"] if module else emulator_command()
        proc = EmulatorProcess([*base, *args])
        procs.append(proc)
        return proc

    yield start
    for proc in procs:
        proc.stop()
