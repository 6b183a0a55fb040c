"""The stick analysis and the emulator's hands, sans-I/O: samples in, judgements out."""

from __future__ import annotations

import re

import pytest
from hypothesis import given
from hypothesis import strategies as st

from emulator.defects import Defects, apply_defect
from emulator.sticks import SWEEP_DWELL, SWEEP_SECONDS, Sticks, sweep_value
from fap_console.preflight.model import Limits
from fap_console.preflight.sticks import analyse, at_rest_after_travel

RATE = 50.0  # samples a second, about what a 9600-baud board gives


def sampled(sticks: Sticks, defects: Defects, start: float, seconds: float) -> list:
    n = int(seconds * RATE)
    return [
        (start + i / RATE, defects.inputs(sticks.at(start + i / RATE), start + i / RATE))
        for i in range(n)
    ]


@given(rest=st.integers(0, 255), elapsed=st.floats(-1, 10, allow_nan=False))
def test_a_sweep_stays_on_the_stick_and_ends_where_it_rested(rest: int, elapsed: float) -> None:
    assert 0 <= sweep_value(rest, elapsed) <= 255
    assert sweep_value(rest, SWEEP_SECONDS + abs(elapsed)) == rest
    assert sweep_value(rest, min(elapsed, 0.0)) == rest


@given(rest=st.integers(0, 255))
def test_a_sweep_holds_each_end_for_the_dwell(rest: int) -> None:
    # Read every millisecond: 255, then 0, each held unbroken for SWEEP_DWELL s.
    values = [sweep_value(rest, ms / 1000) for ms in range(round(SWEEP_SECONDS * 1000) + 1)]
    for end in (255, 0):
        longest = run = 0
        for v in values:
            run = run + 1 if v == end else 0
            longest = max(longest, run)
        assert (longest - 1) / 1000 >= SWEEP_DWELL - 1e-9
    assert values.index(255) < values.index(0, values.index(255))  # up first, then down


@given(
    channel=st.integers(1, 4),
    rests=st.tuples(*[st.integers(0, 255)] * 4),
    jitter=st.integers(1, 4),
)
def test_a_good_stick_passes_whatever_its_rest(channel: int, rests: tuple, jitter: int) -> None:
    sticks = Sticks(rests)
    sticks.sweep(channel, 0.0)
    samples = sampled(sticks, Defects(), 0.0, SWEEP_SECONDS + 1.2)
    assert at_rest_after_travel(samples)
    # The sweep goes up first; from the very top, up is nowhere, so the person cannot say.
    said = True if rests[channel - 1] < 253 else None
    result = analyse(channel, "x", samples, Limits(jitter=jitter), said_high_first=said)
    assert result.problems == [] and result.passed
    # Sampled at 50 Hz, far more often than the hand's hold at each end: the ends exactly.
    assert 1 / RATE < SWEEP_DWELL
    assert result.min == 0 and result.max == 255 and result.centre == rests[channel - 1]
    assert result.jitter == 0 and result.moved == channel


@given(channel=st.integers(1, 4), other=st.integers(1, 4))
def test_swapped_sticks_name_the_channel_that_moved(channel: int, other: int) -> None:
    if channel == other:
        return
    defects = Defects(swap=(channel, other))
    sticks = Sticks((128, 128, 128, 128))
    sticks.sweep(channel, 0.0)
    result = analyse(channel, "x", sampled(sticks, defects, 0.0, SWEEP_SECONDS + 1.2))
    assert result.moved == other
    assert result.problems == [f"stick {channel} moved channel {other}: wiring swapped?"]


def test_short_jittering_reversed_and_coupled_sticks_each_say_why() -> None:
    sticks = Sticks((128, 128, 0, 128))
    sticks.sweep(4, 0.0)
    short = analyse(4, "aux", sampled(sticks, Defects(short_stick=4), 0, SWEEP_SECONDS + 1.2))
    assert len(short.problems) == 1
    assert re.fullmatch(r"travel 6\d-1[89]\d is 5\d% of 0-255 \(needs 90%\)", short.problems[0])
    sticks.sweep(2, 10.0)
    jitter = analyse(2, "e", sampled(sticks, Defects(jitter_stick=2), 10, SWEEP_SECONDS + 1.2))
    assert jitter.jitter > 4 and jitter.problems[-1].startswith(f"jitter {jitter.jitter} at rest")
    sticks.sweep(1, 20.0)
    backwards = analyse(1, "r", sampled(sticks, Defects(), 20, 4), said_high_first=False)
    assert backwards.reversed is True
    assert backwards.problems == ["reversed: the read-back went the other way"]
    # Two sticks moving together: one is mixed into the other.
    sticks.sweep(1, 30.0)
    sticks.sweep(3, 30.0)
    mixed = analyse(1, "r", sampled(sticks, Defects(), 30, 4))
    assert mixed.coupled == [3]


def test_a_gap_in_the_reads_is_no_rest() -> None:
    # The reads stalled for 1.5 s mid-travel (a loaded machine): the one read since then
    # is not a second of rest; a second of reads at rest after it is.
    sticks = Sticks((128, 128, 0, 128))
    sticks.sweep(3, 0.0)
    before = sampled(sticks, Defects(), 0.0, 0.5)  # on the way up
    stalled = (1.7, sticks.at(1.7))  # on the way down again, at 96
    assert not at_rest_after_travel([*before, stalled])
    after = sampled(sticks, Defects(), SWEEP_SECONDS, 1.2)
    assert at_rest_after_travel([*before, stalled, *after])


def test_no_movement_and_no_rest_are_failures_not_passes() -> None:
    still = [(i / RATE, (128, 128, 0, 128)) for i in range(200)]
    assert not at_rest_after_travel(still)
    assert analyse(1, "r", still).problems == ["no channel moved (largest spread under 32)"]
    assert analyse(1, "r", []).problems == ["no read-back at all"]


@pytest.mark.parametrize(
    ("name", "value", "message"),
    [
        ("swap", "1:1", "swap: expected two different channels A:B (1-4), got '1:1'"),
        ("short_stick", "5", "short_stick: expected a channel 1-4 (or off), got '5'"),
        ("stuck_switch", "maybe", "stuck_switch: expected 1 or 0 (on or off), got 'maybe'"),
        ("wings", "1", "unknown defect 'wings' (choose from stuck_switch, swap, short_stick, "
         "jitter_stick, bad_echo)"),
    ],
)  # fmt: skip
def test_a_bad_defect_is_one_line_naming_it(name: str, value: str, message: str) -> None:
    with pytest.raises(ValueError) as e:
        apply_defect(Defects(), name, value)
    assert str(e.value) == message


def test_faulty_boards_are_fapemu_url_options_too() -> None:
    from emulator.options import OptionError, parse_query

    config = parse_query("swap=1:2&stuck_switch=1&bad_echo=3")
    assert config.defects == Defects(stuck_switch=True, swap=(1, 2), bad_echo=3)
    with pytest.raises(OptionError, match=r"^jitter_stick: expected a channel 1-4"):
        parse_query("jitter_stick=9")
