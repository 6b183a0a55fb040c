"""Read-back polls while the operator drives: a key finds the wire free, the read-backs go on.

At window 1 a key that comes while a poll is on the wire waits for that poll's round
trip (the 0x06 and its reply: 10.4 ms at 9600 baud). While the operator drives, a
due poll goes in the gap just after a write's answer instead (writes.py).
"""

from __future__ import annotations

import random

import pytest
from virtual import STEP, VirtualBench

from emulator import BoardConfig, Mode
from fap_console.client.writes import DRIVING, POLL_HOLD
from fap_console.config import ConsoleConfig
from fap_console.events import Traffic
from fap_console.protocol import FastRead, ReadIn, SetServo
from fap_console.state import ArmState, Control

PERIOD = 0.1
"""The default poll rate's period (10 Hz)."""


def drive(v: VirtualBench, seconds: float, pace: tuple[float, float], seed: int = 4) -> list[float]:
    """Nudge servo 1 at a human's pace (`pace`: seconds between keys, low and high) for
    `seconds`; per key, how long its write waited for the wire."""
    rng = random.Random(seed)
    value, waits = 128, []
    end = v.t + seconds
    while v.t < end:
        value = value + 1 if value < 200 else 100
        asked = v.t
        v.core.set_servo(1, value, asked, asked)
        while not any(
            isinstance(p.out.frame, SetServo) and p.out.frame.value == value
            for p in v.core.in_flight
        ):
            v.run(STEP)
        waits.append(v.t - asked)
        v.run(rng.uniform(*pace))
    return waits


def poll_times(v: VirtualBench, since: float, until: float) -> list[float]:
    """When each 0x06 poll went out between `since` and `until`."""
    return [
        e.t
        for e in v.events
        if isinstance(e, Traffic)
        and e.dir == "tx"
        and isinstance(e.frame, FastRead)
        and since <= e.t <= until
    ]


def armed_bench(board: BoardConfig | None = None) -> VirtualBench:
    v = VirtualBench(ConsoleConfig(), board)
    v.core.arm_now(0.0, 0.0)
    v.run(0.5)  # the arming failsafe echoed, the polls on their clock
    return v


@pytest.mark.parametrize("pace", [(0.06, 0.14), (0.03, 0.04), (0.15, 0.19), (0.25, DRIVING)])
def test_a_key_finds_the_wire_free_while_the_operator_drives(pace: tuple[float, float]) -> None:
    v = armed_bench()
    start = v.t
    waits = drive(v, 5.0, pace)
    # The first key may find a poll on the wire (it was not driving yet); no other does.
    assert max(waits[1:]) < STEP * 2
    # The read-backs still come: a poll at least every period and the hold, and no
    # rarer than once per key or per period, whichever is rarer.
    polls = poll_times(v, start, v.t)
    gaps = [b - a for a, b in zip(polls, polls[1:], strict=False)]
    assert max(gaps) <= PERIOD + POLL_HOLD + 0.02
    keys_per_s = 1 / (sum(pace) / 2)
    assert len(polls) / (v.t - start) >= min(keys_per_s, 1 / PERIOD) * 0.75
    assert sum(isinstance(f, ReadIn) for f in v.tx(start)) >= len(polls) - 1


def test_without_a_key_for_a_while_the_polls_are_back_on_their_clock() -> None:
    v = armed_bench()
    drive(v, 1.0, (0.06, 0.14))
    stopped = v.t
    v.run(DRIVING + 2.0)
    polls = poll_times(v, stopped + DRIVING + PERIOD, v.t)
    assert 18 <= len(polls) <= 20
    gaps = [b - a for a, b in zip(polls, polls[1:], strict=False)]
    assert max(gaps) == pytest.approx(PERIOD, abs=2 * STEP)


def test_a_takeover_while_driving_is_seen_at_the_next_key() -> None:
    v = armed_bench(BoardConfig(rc=(11, 22, 33, 44), rc_given=True))
    drive(v, 1.0, (0.06, 0.14))
    assert v.core.control is Control.AUTOPILOT
    v.model.firmware.set_mode(Mode.MANUAL)
    drive(v, 0.001, (0.06, 0.06))  # one key: its write gets the board's 0xFE
    while v.core.in_flight:
        v.run(STEP)
    assert v.core.control is Control.SAFETY_PILOT


def test_a_stop_while_driving_goes_ahead_of_a_held_poll() -> None:
    v = armed_bench()
    drive(v, 1.0, (0.06, 0.14))
    while v.core.in_flight:
        v.run(STEP)
    v.core.stop(v.t, v.t)
    stopped = v.t
    v.run(0.2)
    sent = v.tx(stopped)
    failsafe = [i for i, f in enumerate(sent) if isinstance(f, SetServo)]
    assert failsafe[:4] == [0, 1, 2, 3]  # the four failsafe frames before anything else
    assert v.core.arm is ArmState.DISARMED


def test_the_safety_pilots_sticks_keep_the_poll_rate_while_the_operator_presses_keys() -> None:
    v = armed_bench(BoardConfig(rc=(11, 22, 33, 44), rc_given=True))
    v.model.firmware.set_mode(Mode.MANUAL)
    v.run(1.0)
    assert v.core.control is Control.SAFETY_PILOT
    start = v.t
    drive(v, 3.0, (0.06, 0.14))  # every write refused (0xFE): no driving
    polls = poll_times(v, start, v.t)
    gaps = [b - a for a, b in zip(polls, polls[1:], strict=False)]
    assert max(gaps) <= PERIOD + 0.015  # at most a write's round trip late
    assert len(polls) / (v.t - start) >= 0.95 / PERIOD
