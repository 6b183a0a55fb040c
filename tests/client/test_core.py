"""The client core on virtual time against the emulator's board model (sans-I/O both sides)."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from virtual import STEP, VirtualBench

from emulator import BoardConfig, Mode
from fap_console.client import REPLY_MARGIN, ClientCore
from fap_console.client.scheduler import FAST, Origin, Outgoing, Scheduler
from fap_console.client.stats import RttStats, WireMeter
from fap_console.config import ConsoleConfig
from fap_console.errors import NotSent as FapNotSent
from fap_console.events import ControlChanged, Problem, Traffic
from fap_console.protocol import (
    FastRead,
    ReadIn,
    ServoEcho,
    SetServo,
    Skipped,
)
from fap_console.state import Control, ErrorKind, LinkState


def test_a_healthy_9600_board_never_times_out_and_polls_at_10_hz() -> None:
    v = VirtualBench()
    v.core.arm_now(0.0, 0.0)
    v.run(10.0)
    assert v.core.errors == {}
    polls = sum(isinstance(f, FastRead) for f in v.tx())
    assert 99 <= polls <= 101
    assert sum(isinstance(f, ReadIn) for f in v.tx()) == polls


def test_probes_stay_at_or_below_2_hz_while_armed() -> None:
    v = VirtualBench()
    v.core.arm_now(0.0, 0.0)
    v.run(10.0)
    probes = [f for f in v.tx() if isinstance(f, SetServo)][4:]  # after the arming failsafe
    assert 15 <= len(probes) <= 21
    assert v.core.control is Control.AUTOPILOT


def test_no_probes_while_disarmed() -> None:
    v = VirtualBench()
    v.run(3.0)
    assert not any(isinstance(f, SetServo) for f in v.tx())


def test_wire_share_counts_the_last_second_of_sending() -> None:
    v = VirtualBench()
    v.core.arm_now(0.0, 0.0)
    v.run(5.0)
    # Polls: (5 + 3) bytes x 10 Hz; probes: 3 bytes x 2 Hz -> 86 B/s of 960.
    share = v.core.snapshot(v.t, None).wire_share
    assert abs(share - 86 / 960) < 0.01
    v.core.set_polling(False, v.t)
    v.core.disarm(v.t, v.t)
    v.run(1.5)
    assert v.core.snapshot(v.t, None).wire_share == 0.0


def test_takeover_while_idle_is_seen_within_half_a_second() -> None:
    worst = 0.0
    for offset in [i * 0.037 for i in range(14)]:  # takeovers at many phases of the timers
        v = VirtualBench(board=BoardConfig(rc=(11, 22, 33, 44), rc_given=True))
        v.core.arm_now(0.0, 0.0)
        v.run(1.0 + offset)
        assert v.core.control is Control.AUTOPILOT
        v.model.firmware.set_mode(Mode.MANUAL)
        t0 = v.t
        while v.core.control is not Control.SAFETY_PILOT:
            v.run(0.001)
            assert v.t - t0 < 1.0
        worst = max(worst, v.t - t0)
    assert worst <= 0.5 + 0.02  # half a second plus one round trip


@pytest.mark.parametrize("poll_hz", [0.0, 10.0])
def test_a_1000_per_second_drag_sends_no_stale_command(poll_hz: float) -> None:
    # With polls on too: a write still carries the latest value.
    v = VirtualBench(ConsoleConfig(poll_hz=poll_hz, probe_hz=0))
    v.core.arm_now(0.0, 0.0)
    v.run(0.1)
    stale = []

    def drag(t: float) -> None:
        if t < 2.1 and round(t / STEP) % 5 == 0:  # a change every millisecond
            v.core.set_servo(1, int(t * 1000) % 256, t, t)

    def check_send(t: float) -> None:
        frame = v.core.in_flight[-1].out.frame
        if isinstance(frame, SetServo) and frame.value != v.core.commanded[0]:
            stale.append(frame)

    v.on_send = check_send
    v.run(2.0, drag)
    last = v.core.commanded[0]
    end = v.t
    rtt = 6 * 10 / 9600 + 0.0003
    while v.core.acknowledged[0] != last:
        v.run(STEP)
    assert stale == []
    polls_ahead = (8 + 6) * 10 / 9600 if poll_hz else 0.0  # a 0x06 and a 0x04 before its echo
    assert v.t - end <= 2 * rtt + polls_ahead
    writes = [f for f in v.tx() if isinstance(f, SetServo)][4:]
    assert len(writes) <= 2.0 / (6 * 10 / 9600) + 2  # at most one per round trip


def test_a_silent_board_is_reported_within_a_second() -> None:
    for baud in (9600, 0):
        v = VirtualBench(ConsoleConfig(baud=baud, poll_hz=0), BoardConfig(faults={"drop": 1}))
        out = Outgoing(Origin.EXPLICIT, SetServo(1, 1), SetServo(1, 1).encode())
        v.core.submit(out)
        v.run(1.0)
        timeouts = [e for e in v.events if isinstance(e, Problem) and e.kind is ErrorKind.TIMEOUT]
        assert len(timeouts) == 1
        assert REPLY_MARGIN <= timeouts[0].t < REPLY_MARGIN + 0.05


def test_two_timeouts_in_a_row_mean_no_response() -> None:
    v = VirtualBench(board=BoardConfig(faults={"drop": 1}))
    v.run(0.8)
    assert v.core.link is LinkState.NO_RESPONSE
    v.model.injector.clear()
    v.run(0.5)
    assert v.core.link is LinkState.CONNECTED


def test_a_window_keeps_that_many_requests_in_flight() -> None:
    v = VirtualBench(ConsoleConfig(poll_hz=0, window=3))
    for i in range(10):
        f = SetServo(1, i)
        v.core.submit(Outgoing(Origin.EXPLICIT, f, f.encode()))
    v.core.service(0.0, 0.0)
    assert len(v.core.in_flight) == 3


def test_scheduler_priorities() -> None:
    s = Scheduler()
    made = []

    def write(key: int) -> Outgoing:
        made.append(key)
        return Outgoing(Origin.WRITE, None, b"w")

    s.polls.append(Outgoing(Origin.POLL, None, b"p"))
    s.queue_write(2)
    s.queue_write(FAST)
    s.queue_write(2)  # latest value wins: still one slot
    s.explicit.append(Outgoing(Origin.EXPLICIT, None, b"e"))
    s.failsafe.append(Outgoing(Origin.FAILSAFE, None, b"f"))
    order = [s.next(write).origin for _ in range(5)]
    assert order == ["failsafe", "explicit", "write", "write", "poll"]
    assert made == [2, FAST] and s.next(write) is None
    s.queue_write(1)
    assert s.next(None) is None and 1 in s.writes  # writes held while disarmed


def test_rtt_stats_are_bounded_with_nearest_rank_p99() -> None:
    r = RttStats(window=100)
    for i in range(1, 1001):
        r.add(i / 1000)
    v = r.view()
    assert v.count == 1000 and v.last == 1.0
    assert abs(v.mean - 0.9505) < 1e-9 and v.p99 == 0.999


def test_wire_meter_at_baud_zero_is_zero() -> None:
    w = WireMeter(0)
    w.add(0.0, 1000)
    assert w.share(0.5) == 0.0


@settings(max_examples=200, deadline=None)
@given(st.lists(st.binary(max_size=12), max_size=20), st.integers(0, 3))
def test_any_bytes_from_the_board_are_accounted_for_and_never_raise(chunks, n_requests) -> None:
    events: list = []
    core = ClientCore(ConsoleConfig(poll_hz=0), events.append, "prop")
    core.link_up(0.0, 0.0)
    for i in range(n_requests):
        f = [SetServo(1, 5), ReadIn(2), FastRead()][i % 3]
        core.submit(Outgoing(Origin.EXPLICIT, f, f.encode()))
    t = 0.0
    for chunk in chunks:
        out = core.service(t, t)
        if out:
            core.sent(out, t, t)
        core.received(chunk, t, t)
        t += 0.05  # long enough for some requests to time out on the way
    seen = sum(len(e.data) for e in events if isinstance(e, Traffic) and e.dir == "rx")
    assert seen + core._decoder.pending == core.rx_bytes == sum(map(len, chunks))
    core.service(t + 60, t + 60)  # every request ends: each skipped run is reported by now
    runs = [e.data for e in events if isinstance(e, Traffic) and isinstance(e.frame, Skipped)]
    counters = core.snapshot(t, None).counters
    assert counters.garbage_bytes == sum(map(len, runs))
    garbage = counters.error_count(ErrorKind.GARBAGE)
    corrupt = counters.error_count(ErrorKind.CORRUPT_REPLY)
    # Each run is reported once: as garbage, or as (part of) one corrupted reply.
    assert garbage + corrupt <= len(runs)
    if corrupt == 0:
        assert garbage == len(runs)
    problems = [e for e in events if isinstance(e, Problem)]
    assert sum(e.kind is ErrorKind.GARBAGE for e in problems) == garbage
    assert all("\n" not in e.message for e in problems)


def test_probes_confirming_the_safety_pilot_are_counted_apart_not_logged() -> None:
    v = VirtualBench(board=BoardConfig(rc=(11, 22, 33, 44), rc_given=True))
    v.core.arm_now(0.0, 0.0)
    v.run(1.0)
    v.model.firmware.set_mode(Mode.MANUAL)
    v.run(5.0)
    assert v.core.control is Control.SAFETY_PILOT
    refusals = [e for e in v.events if isinstance(e, Problem) and e.kind is ErrorKind.SAFETY_PILOT]
    # The read-back that left the held values revealed the takeover (a control change,
    # not a problem); the ~2/s probes after it confirm the mode and are counted apart.
    assert refusals == []
    assert [e.new for e in v.events if isinstance(e, ControlChanged)][-1] is Control.SAFETY_PILOT
    counters = v.core.snapshot(v.t, None).counters
    assert counters.error_count(ErrorKind.SAFETY_PILOT) == 0
    assert 8 <= counters.probe_refusals <= 11
    # The user's own refused command still stands out, in plain words.
    assert v.core.set_servo(1, 200, v.t, v.t)
    v.run(0.1)
    refusals = [e for e in v.events if isinstance(e, Problem) and e.kind is ErrorKind.SAFETY_PILOT]
    assert refusals[-1].message == "board refused servo 1 = 200: safety pilot has control (0xFE)"
    assert v.core.snapshot(v.t, None).counters.error_count(ErrorKind.SAFETY_PILOT) == 1


def test_a_probe_that_brings_the_first_news_of_a_takeover_is_counted_apart_too() -> None:
    """No poll shows the takeover first (polling off; on a loaded machine a probe can go
    before the poll whose read-back would have): the probe asked who has control, and its
    0xFE is the answer, not a board error (`decode` counts it so too)."""
    v = VirtualBench(
        ConsoleConfig(poll_hz=0), board=BoardConfig(rc=(11, 22, 33, 44), rc_given=True)
    )
    v.core.arm_now(0.0, 0.0)
    v.run(1.0)
    assert v.core.control is not Control.SAFETY_PILOT
    v.model.firmware.set_mode(Mode.MANUAL)
    v.run(3.0)
    assert v.core.control is Control.SAFETY_PILOT
    counters = v.core.snapshot(v.t, None).counters
    assert counters.probe_refusals >= 3
    assert counters.error_count(ErrorKind.SAFETY_PILOT) == 0
    assert not [e for e in v.events if isinstance(e, Problem)]


def test_a_probe_of_values_read_while_the_failsafe_was_owed_is_not_sent() -> None:
    # The stateful search's find: a STOP's frame for servo 1 damaged on the line (0xFD),
    # the board read before its re-send landed (servo 1 still at 0), then the probe
    # re-sent 0 once the failsafe was paid: servo 1 off its failsafe, DISARMED.
    v = VirtualBench(ConsoleConfig(probe_hz=0))
    assert v.ask([SetServo(1, 0)]) == [ServoEcho(1, 0)]
    v.model.injector.set("noise", 1)
    v.core.stop(v.t, v.t)
    while not any(isinstance(e, Problem) and e.kind is ErrorKind.CHECKSUM for e in v.events):
        v.run(STEP)
        assert v.t < 5.0
    assert v.core.failsafe_owed
    mark = v.core.read_mark
    held = v.model.firmware.commanded[0]
    assert held == 0  # what a read now says: not the failsafe
    v.run(1.0)
    assert not v.core.failsafe_owed
    failsafe = v.core.config.servos[0].failsafe
    assert v.model.firmware.commanded[0] == failsafe
    outcome: list[BaseException | None] = []
    frame = SetServo(1, held)
    v.core.submit(
        Outgoing(Origin.EXPLICIT, frame, frame.encode(), lambda r, e: outcome.append(e)), mark
    )
    v.run(0.1)
    assert isinstance(outcome[0], FapNotSent) and "while a failsafe was still owed" in str(
        outcome[0]
    )
    assert v.model.firmware.commanded[0] == failsafe
    # Read once it is paid: sent, and it moves nothing.
    outcome.clear()
    mark = v.core.read_mark
    frame = SetServo(1, v.model.firmware.commanded[0])
    v.core.submit(
        Outgoing(Origin.EXPLICIT, frame, frame.encode(), lambda r, e: outcome.append(e)), mark
    )
    v.run(0.1)
    assert outcome == [None]
