"""The auto window (commands/window.py): its rules as properties, and as a state machine."""

from __future__ import annotations

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.stateful import RuleBasedStateMachine, invariant, precondition, rule

from fap_console.commands.window import AutoWindow, frame_seconds

FRAME = 3
BAUD = 9600

rtts = st.floats(min_value=0.0, max_value=2.0, allow_nan=False)
observations = st.tuples(rtts, st.booleans(), st.booleans(), st.booleans())
caps = st.integers(min_value=FRAME, max_value=200)
bauds = st.sampled_from([0, 1200, 9600, 115200])
SLOW_RTT = 0.0226
"""6.6 ms of wire and 0.3 ms of turnaround for a frame and its echo, plus a 16 ms latency timer."""


def echo(window: AutoWindow, rtt: float, in_order: bool, on_time: bool, error: bool) -> int:
    """A frame handed over and its echo judged before the next: stop-and-wait."""
    return window.observe(window.sent(), rtt, in_order, on_time, error)


@given(cap=caps, baud=bauds, seen=st.lists(observations, max_size=200))
def test_never_more_than_the_byte_cap_in_flight(cap: int, baud: int, seen: list) -> None:
    window = AutoWindow(FRAME, baud, cap)
    assert window.size == 1  # it starts at stop-and-wait
    for obs in seen:
        size = echo(window, *obs)
        assert 1 <= size == window.size
        assert size * FRAME <= cap
        assert window.max_in_flight_bytes == size * FRAME <= cap
        assert window.peak * FRAME <= cap


@given(
    cap=caps,
    baud=bauds,
    before=st.lists(st.tuples(rtts, st.just(True), st.just(True), st.just(False)), max_size=40),
    bad=observations.filter(lambda o: o[3] or not o[1] or not o[2]),
)
def test_any_error_out_of_order_or_late_echo_drops_it_to_1(
    cap: int, baud: int, before: list, bad: tuple
) -> None:
    window = AutoWindow(FRAME, baud, cap)
    for obs in before:
        echo(window, *obs)
    assert echo(window, *bad) == 1


@given(cap=caps, baud=bauds, seen=st.lists(observations, max_size=200))
def test_it_grows_only_on_in_order_on_time_clean_echoes_to_what_the_link_wants(
    cap: int, baud: int, seen: list
) -> None:
    window = AutoWindow(FRAME, baud, cap)
    for rtt, in_order, on_time, error in seen:
        before = window.size
        after = echo(window, rtt, in_order, on_time, error)
        if after > before:
            assert in_order and on_time and not error
            assert after <= window.wanted
            # More than one at a time only as the jump: to what the link wants, or as
            # far as half the window of the last drop allows.
            assert after == before + 1 or after == min(window.wanted, window.jump)


@given(rtt=st.floats(min_value=0.0005, max_value=0.2), cap=caps)
def test_steady_echoes_fill_the_round_trip_and_stop_there(rtt: float, cap: int) -> None:
    """Bandwidth x delay: the round trip over a frame's wire time, plus one, capped."""
    window = AutoWindow(FRAME, BAUD, cap)
    for _ in range(cap + 5):
        echo(window, rtt, True, True, False)
    frame = frame_seconds(FRAME, BAUD)
    assert window.size == min(cap // FRAME, math.ceil(rtt / frame) + 1)


def test_a_16ms_latency_timer_wants_about_eight_in_flight() -> None:
    window = AutoWindow(FRAME, BAUD, 32)
    for _ in range(20):
        echo(window, SLOW_RTT, True, True, False)
    assert window.size == 9  # ceil(22.6 / 3.125) + 1, under the cap of 10
    assert window.limit == 10


def test_over_a_slow_link_the_first_echo_opens_the_whole_window() -> None:
    """A sweep over a USB adapter's latency timer keeps the wire busy from its second
    frame on: growing by one an echo, the wire ran part idle for three more round trips,
    28 ms of a 193-frame sweep's 0.67 s (0.88-0.90 of the sending wire, issue 19)."""
    window = AutoWindow(FRAME, BAUD, 32)
    assert window.size == 1  # the board answers once before more is sent
    assert echo(window, SLOW_RTT, True, True, False) == 9


def test_a_shorter_round_trip_wants_fewer_in_flight() -> None:
    window = AutoWindow(FRAME, BAUD, 32)
    assert echo(window, 0.040, True, True, False) == 10  # a slow first answer: the cap
    assert echo(window, SLOW_RTT, True, True, False) == 9


def test_echoes_of_frames_sent_before_a_drop_do_not_grow_it_again() -> None:
    window = AutoWindow(FRAME, BAUD, 32)
    echo(window, SLOW_RTT, True, True, False)
    in_flight = [window.sent() for _ in range(9)]
    assert window.observe(in_flight[0], math.inf, True, False, True) == 1  # a timeout
    for number in in_flight[1:]:  # the rest come back clean: they went out at 9
        assert window.observe(number, SLOW_RTT, True, True, False) == 1
    # The first frame sent after the drop goes alone; its echo opens half the window
    # dropped from, and the window grows by one an echo from there.
    assert echo(window, SLOW_RTT, True, True, False) == 4
    assert [echo(window, SLOW_RTT, True, True, False) for _ in range(6)] == [5, 6, 7, 8, 9, 9]


def test_a_failure_at_stop_and_wait_keeps_the_jump() -> None:
    window = AutoWindow(FRAME, BAUD, 32)
    echo(window, SLOW_RTT, True, True, False)
    echo(window, SLOW_RTT, True, True, True)  # an error at 9: the jump is 4 now
    echo(window, SLOW_RTT, True, True, True)  # another, at 1: no news of 4 in flight
    assert echo(window, SLOW_RTT, True, True, False) == 4


def test_on_time_holds_a_reply_to_the_round_trip_its_place_explains() -> None:
    window = AutoWindow(FRAME, BAUD, 32)
    assert window.on_time(5.0, 0)  # nothing known yet: nothing is late
    echo(window, 0.007, True, True, False)
    assert window.on_time(0.007 + 3 * frame_seconds(FRAME, BAUD), 3)
    assert not window.on_time(0.200, 3)


def test_a_late_echo_measures_the_links_delay_again() -> None:
    window = AutoWindow(FRAME, BAUD, 32)
    for _ in range(5):
        echo(window, 0.007, True, True, False)
    assert echo(window, 0.090, True, False, False) == 1
    for _ in range(12):
        echo(window, 0.020, True, True, False)  # a slower link now: a bigger window
    assert window.size == math.ceil(0.020 / frame_seconds(FRAME, BAUD)) + 1 == 8


@pytest.mark.parametrize(("cap", "frame"), [(2, 3), (4, 5)])
def test_a_cap_below_one_frame_is_refused(cap: int, frame: int) -> None:
    with pytest.raises(ValueError, match="cannot hold one"):
        AutoWindow(frame, BAUD, cap)


class WindowMachine(RuleBasedStateMachine):
    """The window against its rules, frame by frame, with frames in flight and any mix of
    outcomes: frames are handed over while the window allows, echoes judged oldest first."""

    def __init__(self) -> None:
        super().__init__()
        self.cap = 32
        self.window = AutoWindow(FRAME, BAUD, self.cap)
        self.in_flight: list[int] = []
        self.dropped_at: int | None = None
        """The number of the next frame to be sent when the last bad echo came."""
        self.dropped_from = self.window.limit * 2
        """The window of the last drop from more than 1 (twice the cap before any)."""
        self.fresh_echoes = 0
        """Clean echoes since the last bad one, of frames sent after it."""

    @precondition(lambda self: len(self.in_flight) < self.window.size)
    @rule()
    def send(self) -> None:
        self.in_flight.append(self.window.sent())

    @precondition(lambda self: self.in_flight)
    @rule(rtt=st.floats(min_value=0.001, max_value=0.1))
    def clean_echo(self, rtt: float) -> None:
        number = self.in_flight.pop(0)
        before = self.window.size
        after = self.window.observe(number, rtt, True, True, False)
        if self.dropped_at is not None and number < self.dropped_at:
            assert after == before == 1  # it went out before the drop: no news of 1
            return
        self.fresh_echoes += 1
        wanted = self.window.wanted
        if self.dropped_at is None and self.fresh_echoes == 1:
            assert after == wanted  # the first echo opens the whole window at once
        # At once to half the window of the last drop (the whole cap before any), one
        # more an echo from there, never past what the round trip needs.
        jump = max(1, self.dropped_from // 2)
        assert after == min(wanted, max(jump, before + 1))

    @precondition(lambda self: self.in_flight)
    @rule(
        rtt=rtts,
        kind=st.sampled_from(["error", "out of order", "late", "timeout"]),
    )
    def bad_echo(self, rtt: float, kind: str) -> None:
        if kind == "timeout":
            rtt = math.inf
        if self.window.size > 1:
            self.dropped_from = self.window.size
        number = self.in_flight.pop(0)
        size = self.window.observe(
            number, rtt, kind != "out of order", kind != "late", kind in ("error", "timeout")
        )
        assert size == 1
        self.dropped_at = number + 1 + len(self.in_flight)
        self.fresh_echoes = 0

    @invariant()
    def within_the_cap(self) -> None:
        assert 1 <= self.window.size <= self.cap // FRAME
        assert self.window.max_in_flight_bytes <= self.cap
        assert len(self.in_flight) <= self.cap // FRAME

    @invariant()
    def stop_and_wait_until_a_frame_sent_after_a_drop_has_answered(self) -> None:
        if self.fresh_echoes == 0:
            assert self.window.size == 1


TestWindowMachine = WindowMachine.TestCase
