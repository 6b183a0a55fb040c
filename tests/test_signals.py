"""fap_console.signals, the one signal mechanism: what it installs, what it puts back, nesting.

The behaviour users see (the failsafe on a signal, the exit codes, a second Ctrl-C, the
terminal restored) is tested end to end in processes of their own: tests/cli
(test_failsafe_at_exit, test_sweep_safety), tests/client/test_process.py,
tests/tui/test_tui_signals.py and tests/preflight. These run in this process, with
`signal.raise_signal` (its handler runs before it returns), each test putting back every
handler it found.
"""

from __future__ import annotations

import os
import signal
import threading
from collections.abc import Iterator
from typing import Any

import pytest
from signal_handlers import kept

from fap_console import signals

EXIT = signals.EXIT_SIGNALS


@pytest.fixture(autouse=True)
def untouched() -> Iterator[None]:
    """Whatever a test does, the process's handlers end as they were (else a failing test
    could leave pytest killable by its own SIGINT handler gone)."""
    with kept(EXIT):
        yield


def handlers() -> dict[int, Any]:
    return {n: signal.getsignal(n) for n in EXIT}


def test_the_exit_signals_are_sigint_sigterm_and_sighup() -> None:
    assert {s.name for s in EXIT} == {"SIGINT", "SIGTERM", "SIGHUP"} & set(
        signal.Signals.__members__
    )


def test_install_calls_back_with_the_number_and_restore_puts_the_old_handlers_back() -> None:
    before = handlers()
    seen: list[int] = []
    taken = signals.install(seen.append, keep_ignored=False)
    assert set(taken.signals) == set(EXIT)
    for number in EXIT:
        signal.raise_signal(number)
    assert seen == list(EXIT)
    taken.restore()
    assert handlers() == before
    taken.restore()  # a second restore changes nothing
    assert handlers() == before


@pytest.mark.parametrize("depth", [2, 3])
def test_installs_nest_and_are_restored_innermost_first(depth: int) -> None:
    before = handlers()
    seen: list[tuple[int, int]] = []
    stack = []
    for level in range(depth):
        stack.append(
            signals.install(lambda n, level=level: seen.append((level, n)), keep_ignored=False)
        )
    for level in reversed(range(depth)):
        signal.raise_signal(signal.SIGTERM)
        assert seen[-1] == (level, signal.SIGTERM)  # the innermost still installed answers
        stack.pop().restore()
    assert handlers() == before
    with (
        signals.install(seen.append, keep_ignored=False),
        signals.raising(),
        pytest.raises(SystemExit),
    ):
        signal.raise_signal(signal.SIGTERM)
    assert handlers() == before  # as context managers too


def test_a_signal_ignored_at_start_stays_ignored_unless_asked_to_take_it() -> None:
    number = EXIT[-1]  # SIGHUP where there is one: what `nohup` ignores
    signal.signal(number, signal.SIG_IGN)
    seen: list[int] = []
    with signals.install(seen.append, keep_ignored=True) as kept:
        assert number not in kept.signals
        assert signal.getsignal(number) is signal.SIG_IGN
        signal.raise_signal(number)
    assert seen == []
    with signals.install(seen.append, keep_ignored=False) as taken:  # the TUI's way
        assert number in taken.signals
        signal.raise_signal(number)
    assert seen == [number]
    assert signal.getsignal(number) is signal.SIG_IGN  # and put back ignored


def test_off_the_main_thread_nothing_is_installed() -> None:
    before = handlers()
    result: list[signals.Handlers] = []
    thread = threading.Thread(target=lambda: result.append(signals.raising()))
    thread.start()
    thread.join()
    assert result[0].signals == ()
    assert handlers() == before
    result[0].restore()
    assert handlers() == before


@pytest.mark.skipif(not hasattr(signal, "SIGHUP"), reason="POSIX wake-up pipe")
def test_the_wakeup_fd_gets_the_number_and_is_put_back() -> None:
    read, write = os.pipe()
    os.set_blocking(write, False)
    try:
        previous = signal.set_wakeup_fd(-1)
        signal.set_wakeup_fd(previous)
        with signals.install(lambda n: None, keep_ignored=False, wakeup_fd=write):
            signal.raise_signal(signal.SIGTERM)
            assert os.read(read, 16) == bytes([signal.SIGTERM])  # the C-level handler's byte
            assert signal.set_wakeup_fd(write) == write  # ours while installed
        assert signal.set_wakeup_fd(previous) == previous  # put back after
    finally:
        os.close(read)
        os.close(write)


def test_raising_turns_a_signal_into_an_exception_and_the_shield_holds_it() -> None:
    shield = signals.Shield()
    with signals.raising(shield):
        with pytest.raises(KeyboardInterrupt):
            signal.raise_signal(signal.SIGINT)
        with pytest.raises(SystemExit) as ended:
            signal.raise_signal(signal.SIGTERM)
        assert ended.value.code == 128 + signal.SIGTERM
        with shield.shielded():
            signal.raise_signal(signal.SIGTERM)  # held: returns
            signal.raise_signal(signal.SIGINT)  # the first one is what counts
        held = shield.take_held()
        assert isinstance(held, SystemExit) and held.code == 143
        assert shield.take_held() is None


def test_a_signal_s_name_and_exit_code() -> None:
    assert signals.name(signal.SIGTERM) == "SIGTERM"
    assert signals.name(99) == "signal 99"
    assert signals.exit_code(signal.SIGINT) == 130
