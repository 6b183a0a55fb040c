"""Suite-wide setup: the user's real state directory kept out, fresh fapemu:// board names,
and Ctrl-C reaching the consoles the tests start."""

from __future__ import annotations

import itertools
import signal
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
import textual.constants
from hypothesis import HealthCheck, settings

import emulator
from fap_console.link.ports import register_emulator

register_emulator()  # as the CLI and create_app do: fapemu:// opens like any port

# In-process apps draw in truecolour whatever TERM the suite was started under (rich takes
# TERM=xterm for 16 colours), as the snapshots' exports do: the first colour system a
# shared Style object is rendered in is kept on it (textual's Strip.render_style), so two
# systems in one process gave one screen two palettes (a terminal-vs-full-render test failed
# by the order tests ran in). Subprocess consoles still see the environment they are given.
textual.constants.COLOR_SYSTEM = "truecolor"  # type: ignore[misc]

# Hypothesis's per-example deadline (200 ms) and its too-slow health check judge how fast
# the machine is, not the code: a loaded machine failed decode properties at 218 ms.
settings.register_profile("suite", deadline=None, suppress_health_check=[HealthCheck.too_slow])
settings.load_profile("suite")


def pytest_configure(config: pytest.Config) -> None:
    """Tests press Ctrl-C (SIGINT) at consoles they start, as at a terminal. A suite run
    as a background job (`pytest &`, `cmd & wait` in a script) starts with SIGINT
    ignored, and a child inherits an ignored signal: its Ctrl-C would do nothing and the
    test would wait out its deadline. A handled signal is reset to the default in a child,
    as a terminal's foreground job has it."""
    if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
        signal.signal(signal.SIGINT, signal.default_int_handler)
    # The same for a hang-up: tests send SIGHUP (a dropped SSH client) to consoles they
    # start, and a suite run under `nohup` hands its children SIGHUP ignored, so they
    # rightly keep running (seen: a loaded CI run started with nohup failed both SIGHUP
    # tests). The suite then takes a hang-up as a run at a terminal does.
    sighup = getattr(signal, "SIGHUP", None)
    if sighup is not None and signal.getsignal(sighup) is signal.SIG_IGN:
        signal.signal(sighup, signal.SIG_DFL)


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
