"""fap_console.tui.job_control: SIGTSTP and SIGCONT are acted on by the event loop, never
inside the handler, and the handlers from before textual's driver are put back.

The handler runs in the main thread at whatever bytecode the signal interrupted; textual's
own one wrote to its output queue from there and, interrupting that queue's `put`, waited
for the lock the interrupted `put` held: the console hung (the suspend test in
test_tui_terminal_keys.py, 3 runs in 40 under load). Here a lock the interrupted code
holds stands for that queue's. What the console does with the signals, on a real terminal:
tests/tui/test_tui_terminal_keys.py and test_tui_signals.py.
"""

from __future__ import annotations

import asyncio
import signal
import threading
from collections.abc import Iterator

import pytest
from signal_handlers import kept

from fap_console.tui.job_control import JOB_SIGNALS, JobControl

pytestmark = pytest.mark.skipif(not JOB_SIGNALS, reason="no job control on this platform")


@pytest.fixture(autouse=True)
def untouched() -> Iterator[None]:
    with kept(JOB_SIGNALS):
        yield


def test_a_signal_while_the_interrupted_code_holds_a_lock_runs_its_call_after_it() -> None:
    held = threading.Lock()
    ran: list[str] = []

    def needs_the_lock(name: str) -> None:
        # Called inside the handler this would wait for a lock its own thread holds.
        assert held.acquire(timeout=2), f"{name} ran while the interrupted code held the lock"
        held.release()
        ran.append(name)

    async def main() -> None:
        job = JobControl()
        job.take(
            asyncio.get_running_loop(),
            lambda: needs_the_lock("stop"),
            lambda: needs_the_lock("continue"),
        )
        # Never raise SIGTSTP at the test process without a handler of ours for it.
        assert callable(signal.getsignal(signal.SIGTSTP))
        with held:
            signal.raise_signal(signal.SIGTSTP)  # its handler runs before this returns
            signal.raise_signal(signal.SIGCONT)
            assert ran == []
        for _ in range(10):
            if len(ran) == 2:
                break
            await asyncio.sleep(0)
        job.restore()
        assert ran == ["stop", "continue"]

    asyncio.run(main())


def test_restore_puts_back_what_each_signal_had_before_the_driver() -> None:
    def before_driver(number: int, frame: object) -> None:
        pass

    def drivers(number: int, frame: object) -> None:
        pass

    for number in JOB_SIGNALS:
        signal.signal(number, before_driver)
    job = JobControl()
    for number in JOB_SIGNALS:
        signal.signal(number, drivers)  # what textual's driver does when it is made

    async def main() -> None:
        job.take(asyncio.get_running_loop(), lambda: None, lambda: None)
        assert all(signal.getsignal(n) not in (drivers, before_driver) for n in JOB_SIGNALS)

    asyncio.run(main())
    job.restore()
    assert {signal.getsignal(n) for n in JOB_SIGNALS} == {before_driver}
