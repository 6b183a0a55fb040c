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


@given(cap=caps, baud=bauds, seen=st.lists(observations, max_size=200))
def test_never_more_than_the_byte_cap_in_flight(cap: int, baud: int, seen: list) -> None:
    window = AutoWindow(FRAME, baud, cap)
    assert window.size == 1  # it starts at stop-and-wait
    for obs in seen:
        size = window.observe(*obs)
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
        window.observe(*obs)
    assert window.observe(*bad) == 1


@given(cap=caps, baud=bauds, seen=st.lists(observations, max_size=200))
def test_it_grows_only_on_in_order_on_time_clean_echoes_one_at_a_time(
    cap: int, baud: int, seen: list
) -> None:
    window = AutoWindow(FRAME, baud, cap)
    for rtt, in_order, on_time, error in seen:
        before = window.size
        after = window.observe(rtt, in_order, on_time, error)
        if after > before:
            assert in_order and on_time and not error
            assert after == before + 1


@given(rtt=st.floats(min_value=0.0005, max_value=0.2), cap=caps)
def test_steady_echoes_fill_the_round_trip_and_stop_there(rtt: float, cap: int) -> None:
    """Bandwidth x delay: the round trip over a frame's wire time, plus one, capped."""
    window = AutoWindow(FRAME, BAUD, cap)
    for _ in range(cap + 5):
        window.observe(rtt, True, True, False)
    frame = frame_seconds(FRAME, BAUD)
    assert window.size == min(cap // FRAME, math.ceil(rtt / frame) + 1)


def test_a_16ms_latency_timer_wants_about_eight_in_flight() -> None:
    window = AutoWindow(FRAME, BAUD, 32)
    for _ in range(20):
        window.observe(0.0226, True, True, False)  # 6.6 ms of wire + 16 ms of timer
    assert window.size == 9  # ceil(22.6 / 3.125) + 1, under the cap of 10
    assert window.limit == 10


def test_on_time_holds_a_reply_to_the_round_trip_its_place_explains() -> None:
    window = AutoWindow(FRAME, BAUD, 32)
    assert window.on_time(5.0, 0)  # nothing known yet: nothing is late
    window.observe(0.007, True, True, False)
    assert window.on_time(0.007 + 3 * frame_seconds(FRAME, BAUD), 3)
    assert not window.on_time(0.200, 3)


def test_a_late_echo_measures_the_links_delay_again() -> None:
    window = AutoWindow(FRAME, BAUD, 32)
    for _ in range(5):
        window.observe(0.007, True, True, False)
    assert window.observe(0.090, True, False, False) == 1
    for _ in range(12):
        window.observe(0.020, True, True, False)  # a slower link now: a bigger window
    assert window.size == math.ceil(0.020 / frame_seconds(FRAME, BAUD)) + 1 == 8


@pytest.mark.parametrize(("cap", "frame"), [(2, 3), (4, 5)])
def test_a_cap_below_one_frame_is_refused(cap: int, frame: int) -> None:
    with pytest.raises(ValueError, match="cannot hold one"):
        AutoWindow(frame, BAUD, cap)


class WindowMachine(RuleBasedStateMachine):
    """The window against a model of its rules, echo by echo, with any mix of outcomes."""

    def __init__(self) -> None:
        super().__init__()
        self.cap = 32
        self.window = AutoWindow(FRAME, BAUD, self.cap)
        self.clean_in_a_row = 0

    @rule(rtt=st.floats(min_value=0.001, max_value=0.1))
    def clean_echo(self, rtt: float) -> None:
        before = self.window.size
        after = self.window.observe(rtt, True, True, False)
        # One more while short of what the round trip needs; at it, no further.
        assert after == (before + 1 if before < self.window.wanted else before)
        self.clean_in_a_row += 1

    @rule(
        rtt=rtts,
        kind=st.sampled_from(["error", "out of order", "late", "timeout"]),
    )
    def bad_echo(self, rtt: float, kind: str) -> None:
        if kind == "timeout":
            rtt = math.inf
        size = self.window.observe(
            rtt, kind != "out of order", kind != "late", kind in ("error", "timeout")
        )
        assert size == 1
        self.clean_in_a_row = 0

    @precondition(lambda self: self.clean_in_a_row == 0)
    @rule()
    def after_a_bad_echo_it_is_stop_and_wait(self) -> None:
        assert self.window.size == 1

    @invariant()
    def within_the_cap(self) -> None:
        assert 1 <= self.window.size <= self.cap // FRAME
        assert self.window.max_in_flight_bytes <= self.cap
        # It can only have grown one frame per clean echo since the last bad one.
        assert self.window.size <= 1 + self.clean_in_a_row


TestWindowMachine = WindowMachine.TestCase
