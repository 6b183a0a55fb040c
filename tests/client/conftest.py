"""Client test fixtures: a named in-process board, a pty board, the two as `bench`, clients."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import replace
from pathlib import Path

import pytest
from benches import QUIET, Bench, FapemuBench, PtyEmulator

from fap_console.client import BoardClient
from fap_console.config import ConsoleConfig


@pytest.fixture
def fapemu(board_name: str) -> Callable[..., FapemuBench]:
    """A named in-process board; options (URL query) apply on its first open."""
    return lambda options="": FapemuBench(board_name, options)


@pytest.fixture
def pty_emulator(tmp_path: Path) -> Iterator[Callable[..., PtyEmulator]]:
    made: list[PtyEmulator] = []

    def make(*args: str) -> PtyEmulator:
        emu = PtyEmulator(tmp_path / f"board{len(made)}", *args)
        emu.start()
        made.append(emu)
        return emu

    yield make
    for emu in made:
        emu.stop()


@pytest.fixture(params=["fapemu", pytest.param("pty", marks=pytest.mark.pty)])
def bench(
    request: pytest.FixtureRequest,
    fapemu: Callable[..., FapemuBench],
    pty_emulator: Callable[..., PtyEmulator],
) -> Bench:
    """The same board, in process and on a real pseudo-terminal at 9600 baud."""
    if request.param == "fapemu":
        return fapemu("rc=11,22,33,44")
    return pty_emulator("--rc", "11,22,33,44")


@pytest.fixture
def make_client() -> Iterator[Callable[..., BoardClient]]:
    """Started clients (capture off unless `record` is given), all closed at teardown."""
    clients: list[BoardClient] = []

    def make(
        port: str, config: ConsoleConfig = QUIET, *, boot_wait: float = 0.0, **kw: object
    ) -> BoardClient:
        """`boot_wait` 0: the board is up already (the boot wait has its own tests)."""
        kw.setdefault("record", False)
        config = replace(config, boot_wait=boot_wait)
        c = BoardClient(port, config, **kw)  # type: ignore[arg-type]
        clients.append(c)
        c.start()
        return c

    yield make
    for c in clients:
        c.close()
