"""The link thread sleeps until the core's next due time, and is woken at once (issue 19).

On virtual time: a bench that services the core only when it asked to be
(`ClientCore.next_service`) or when a byte arrives, as the link thread does on a
device or a pty, and checks at every gap that nothing was due inside it (a copy of
the core serviced at the gap's end sends nothing and times nothing out). On a real
pty: a link told to wait an hour still serves a wake and a byte at once.
"""

from __future__ import annotations

import copy
import os
import threading
import tty
from collections.abc import Callable
from dataclasses import replace

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from virtual import VirtualBench
from waiting import DEADLINE, wait_for

from emulator import BoardConfig, Mode
from fap_console.client.core import DUE_SLACK, IDLE_WAIT, TICK
from fap_console.config import ConsoleConfig
from fap_console.errors import LossKind
from fap_console.link.thread import Link, open_port
from fap_console.protocol import FastRead, SetServo
from fap_console.state import Control


def lazy_run(v: VirtualBench, seconds: float, *, check: bool = True) -> list[float]:
    """Run `v` for `seconds`, servicing only at the core's due times and at byte arrivals;
    with `check`, assert that a service at the end of every gap would send nothing.
    Returns the gaps."""
    core, model = v.core, v.model
    end = v.t + seconds
    gaps: list[float] = []
    while v.t < end:
        t = v.t
        out = core.service(t, t)
        if out:
            model.write(out, t)
            core.sent(out, t, t)
        data = model.read(t)
        if data:
            core.received(data, t, t)
            continue  # the link thread serves again after every read
        wait = core.next_service(t)
        assert wait > 0
        nxt = t + wait
        due = model.next_deadline()
        if due is not None and due > t:
            nxt = min(nxt, due)
        if check and nxt - t > TICK + 1e-9:  # TICK: the old tick, as before
            mid = nxt - DUE_SLACK - 1e-6  # the end of the gap: anything due in it is due here
            twin = copy.deepcopy(core)
            assert twin.service(mid, mid) == b"", f"something was due by {mid:.4f}, asleep"
            assert len(twin.in_flight) == len(core.in_flight), f"a timeout by {mid:.4f}"
        gaps.append(nxt - t)
        v.t = nxt
    return gaps


def test_idle_and_polling_it_sleeps_between_polls_and_polls_at_10_hz() -> None:
    v = VirtualBench()
    gaps = lazy_run(v, 5.0)
    polls = sum(isinstance(f, FastRead) for f in v.tx())
    assert 49 <= polls <= 51
    assert v.core.errors == {}
    assert max(gaps) <= IDLE_WAIT + DUE_SLACK + 1e-9
    # Most of the time is spent in long sleeps, not the old 20 ms tick.
    assert sum(g for g in gaps if g > TICK) > 0.8 * 5.0


def test_armed_it_probes_at_2_hz_and_sees_a_takeover_within_half_a_second() -> None:
    v = VirtualBench(board=BoardConfig(rc=(11, 22, 33, 44), rc_given=True))
    v.core.arm_now(0.0, 0.0)
    lazy_run(v, 10.0)
    probes = [f for f in v.tx() if isinstance(f, SetServo)][4:]  # after the arming failsafe
    assert 15 <= len(probes) <= 21
    assert v.core.control is Control.AUTOPILOT
    v.model.firmware.set_mode(Mode.MANUAL)
    t0 = v.t
    lazy_run(v, 0.6)
    assert v.core.control is Control.SAFETY_PILOT
    assert v.t - t0 <= 0.6 + IDLE_WAIT


def test_the_dead_man_fires_on_time_while_the_thread_sleeps() -> None:
    v = VirtualBench()
    v.core.watch_operator(2.0)
    v.core.arm_now(0.0, 0.0)
    lazy_run(v, 1.5)
    assert v.core.safety.armed
    lazy_run(v, 0.6 + IDLE_WAIT)
    assert not v.core.safety.armed


@settings(max_examples=25, deadline=None)
@given(
    poll_hz=st.sampled_from([0.0, 1.0, 10.0, 25.0]),
    probe_hz=st.sampled_from([0.0, 2.0, 5.0]),
    armed=st.booleans(),
    manual_at=st.one_of(st.none(), st.floats(0.1, 1.5)),
    silent_at=st.one_of(st.none(), st.floats(0.1, 1.5)),
    writes=st.lists(st.tuples(st.floats(0.0, 2.0), st.integers(0, 255)), max_size=6),
)
def test_nothing_is_ever_due_while_the_link_thread_sleeps(
    poll_hz: float,
    probe_hz: float,
    armed: bool,
    manual_at: float | None,
    silent_at: float | None,
    writes: list[tuple[float, int]],
) -> None:
    config = replace(ConsoleConfig(), poll_hz=poll_hz, probe_hz=probe_hz)
    v = VirtualBench(config, BoardConfig(rc=(11, 22, 33, 44), rc_given=True))
    if armed:
        v.core.arm_now(0.0, 0.0)
    events: list[tuple[float, str, int]] = sorted(
        [(t, "write", value) for t, value in writes]
        + ([(manual_at, "manual", 0)] if manual_at is not None else [])
        + ([(silent_at, "silent", 0)] if silent_at is not None else [])
    )
    for at, what, value in events:
        if at > v.t:
            lazy_run(v, at - v.t)
        if what == "write":
            v.core.set_servo(1, value, v.t, v.t)  # an intent: the link thread is woken
        elif what == "manual":
            v.model.firmware.set_mode(Mode.MANUAL)
        else:
            v.model.deaf_until = v.t + 0.8  # timeouts, NO RESPONSE, the guard, recovery
    lazy_run(v, 2.5 - v.t if v.t < 2.5 else 0.3)


class SleepyHandler:
    """A link handler that asks the thread to sleep for an hour."""

    def __init__(self) -> None:
        self.services = 0
        self.data = bytearray()
        self.up = threading.Event()

    def link_up(self) -> None:
        self.up.set()

    def link_down(self, detail: str, kind: LossKind) -> None:
        pass

    def received(self, data: bytes) -> None:
        self.data += data

    def service(self, waiting: Callable[[], bytes]) -> bytes:
        self.services += 1
        self.data += waiting()
        return b""

    def next_read(self) -> tuple[float, int]:
        return 3600.0, 1

    def sent(self, data: bytes) -> None:
        pass


@pytest.fixture
def pty_pair():
    master, slave = os.openpty()
    tty.setraw(slave)
    yield master, os.ttyname(slave)
    os.close(master)
    os.close(slave)


def test_a_link_asleep_on_a_pty_serves_a_wake_and_a_byte_at_once(pty_pair) -> None:
    master, path = pty_pair
    handler = SleepyHandler()
    link = Link(path, handler, opener=lambda url, baud: open_port(url, baud, share=True))
    link.start()
    try:
        assert handler.up.wait(DEADLINE)
        wait_for(lambda: handler.services >= 1, "the first service")
        for _ in range(3):
            before = handler.services
            link.wake()
            wait_for(lambda n=before: handler.services > n, "a service after the wake")
        os.write(master, b"\x06abc")
        wait_for(lambda: bytes(handler.data) == b"\x06abc", "the bytes, read at once")
    finally:
        link.stop()
    assert not link.running
