"""The stick analysis and the emulator's hands, sans-I/O: samples in, judgements out."""

from __future__ import annotations

import re
from typing import Any

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from emulator.defects import Defects, apply_defect
from emulator.sticks import SWEEP_DWELL, SWEEP_SECONDS, Sticks, sweep_value
from fap_console.config import load_config
from fap_console.preflight.model import Limits
from fap_console.preflight.steps import suggested_config
from fap_console.preflight.sticks import (
    UNSEEN,
    Kind,
    Sample,
    analyse,
    at,
    at_rest_after_travel,
    noisy_note,
    rest_window,
)

RATE = 50.0  # samples a second, about what a 9600-baud board gives


def steady(values: list[int], rest_for: float, channel: int | None = None) -> list:
    """Samples of one stick (channel 1, or `channel`, others at 128) stepping through
    `values` a tenth of a second each, then resting at the last for `rest_for` s."""
    samples: list = []
    t = 0.0
    for v in [*values[:-1], *[values[-1]] * int(rest_for * RATE)]:
        reading = [128, 128, 128, 128]
        reading[(channel or 1) - 1] = v
        samples.append(at(t, tuple(reading)))
        t += 0.1 if len(samples) < len(values) else 1 / RATE
    return samples


def load_config_text(text: str) -> Any:
    import tempfile

    with tempfile.NamedTemporaryFile("w", suffix=".toml", delete=False) as f:
        f.write(text)
    return load_config(f.name)


def sampled(sticks: Sticks, defects: Defects, start: float, seconds: float) -> list:
    n = int(seconds * RATE)
    return [
        at(start + i / RATE, defects.inputs(sticks.at(start + i / RATE), start + i / RATE))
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


HAND_RESTS = {"centring": 128, "motor": 0}


@given(
    channel=st.integers(1, 4),
    rests=st.tuples(*[st.integers(0, 255)] * 4),
    jitter=st.integers(1, 4),
    kind=st.sampled_from(["centring", "motor"]),
)
def test_a_good_stick_passes_whatever_the_others_rest_at(
    channel: int, rests: tuple, jitter: int, kind: Kind
) -> None:
    sticks = Sticks(rests)
    sticks.sweep(channel, 0.0, end=HAND_RESTS[kind])  # let go where its kind rests
    samples = sampled(sticks, Defects(), 0.0, SWEEP_SECONDS + 1.2)
    assert at_rest_after_travel(samples)
    # The sweep goes up first; from the very top, up is nowhere, so the person cannot say.
    said = True if rests[channel - 1] < 253 else None
    result = analyse(channel, "x", samples, Limits(jitter=jitter), kind=kind, said_high_first=said)
    assert result.problems == [] and result.passed
    # Sampled at 50 Hz, far more often than the hand's hold at each end: the ends exactly.
    assert 1 / RATE < SWEEP_DWELL
    assert result.min == 0 and result.max == 255 and result.centre == HAND_RESTS[kind]
    assert result.jitter == 0 and result.moved == channel and result.coupled == []
    assert result.failsafe == HAND_RESTS[kind]


@given(rest=st.integers(0, 255), low=st.integers(0, 40), high=st.integers(215, 255))
def test_a_self_centring_stick_must_rest_near_its_centre(rest: int, low: int, high: int) -> None:
    values = [128, high, low, rest]
    samples = steady(values, rest_for=1.2)
    result = analyse(1, "rudder", samples, kind="centring")
    assert (result.min, result.max, result.centre) == (min(low, rest), max(high, rest), rest)
    off = abs(rest - (result.min + result.max) / 2)
    wrong = [p for p in result.problems if "does not centre" in p]
    assert bool(wrong) == (off > 0.1 * (result.max - result.min)), (rest, result.problems)
    if wrong:
        assert wrong[0].startswith(f"rests at {rest}, {off:g} from the centre of its travel")


@given(rest=st.integers(0, 255), low=st.integers(0, 20))
def test_a_motors_stick_must_rest_at_its_low_end_and_its_failsafe_is_0(rest: int, low: int) -> None:
    """The throttle stays where it is left: left open, the motor runs on failsafe."""
    samples = steady([low, 255, low, rest], rest_for=1.2, channel=3)
    result = analyse(3, "throttle", samples, kind="motor")
    assert (result.min, result.max) == (min(low, rest), 255)
    wrong = [p for p in result.problems if "not at its low end" in p]
    assert bool(wrong) == (rest - result.min > 0.1 * (255 - result.min)), (rest, result.problems)
    assert result.failsafe == 0  # whatever it read: a failsafe of 0 keeps it guarded
    block = suggested_config("P", [result])
    assert "[servo.3]\nfailsafe = 0  # throttle: stick " in block
    assert ("FAILED" in block) == bool(wrong)


def test_the_issues_drifting_rests_fail_and_the_throttle_is_never_suggested_above_0() -> None:
    """`fap-emulator --pty` with drifting sticks, `stick N sweep` for each: rests 83/32/37/207."""
    channels = []
    for n, (rest, kind) in enumerate(
        [(83, "centring"), (32, "centring"), (37, "motor"), (207, "centring")], start=1
    ):
        values = [rest, 255, 0, rest]
        channels.append(analyse(n, f"s{n}", steady(values, rest_for=1.2, channel=n), kind=kind))
    assert [c.passed for c in channels] == [False, False, False, False]
    assert channels[2].problems == [
        "a motor's stick rests at 37, not at its low end 0 (at most 25 above it): "
        "leave the throttle closed"
    ]
    block = suggested_config("/dev/pts/1", channels)
    assert "failsafe = 37" not in block and "[servo.3]\nfailsafe = 0  #" in block
    assert load_config_text(block).failsafe == (128, 128, 0, 128)  # the rest commented out


@settings(max_examples=60, deadline=None)
@given(
    channel=st.integers(1, 4),
    start=st.floats(0, 60),
    delay=st.floats(0, 8),
)
def test_drifting_sticks_are_noisy_not_coupled(channel: int, start: float, delay: float) -> None:
    """The emulator's sticks drift until a hand takes one (the others stop where they are):
    the swept stick passes, and whatever drifted while it was read is named as noisy."""
    sticks = Sticks(None)  # drift
    pressed = start + delay
    samples = []
    for i in range(int((delay + SWEEP_SECONDS + 1.2) * RATE)):
        t = start + i / RATE
        if t >= pressed and not samples or (samples and samples[-1].sent < pressed <= t):
            sticks.sweep(channel, t, end=128)
        samples.append(at(t, sticks.at(t)))
    result = analyse(channel, "x", samples)
    assert result.coupled == [] and result.passed, result.problems
    for n in result.noisy:
        assert n != channel
    assert noisy_note(result) is None or "noisy, not coupled" in noisy_note(result)  # type: ignore[operator]


@given(a=st.integers(1, 4), b=st.integers(1, 4), rests=st.tuples(*[st.integers(60, 196)] * 4))
def test_a_channel_mixed_with_the_stick_is_coupled_and_fails(a: int, b: int, rests: tuple) -> None:
    if a == b:
        return
    sticks = Sticks(rests)
    sticks.sweep(a, 0.0, end=128)
    result = analyse(a, "x", sampled(sticks, Defects(mix=(a, b)), 0.0, SWEEP_SECONDS + 1.2))
    assert result.coupled == [b] and result.noisy == []
    assert f"channel {b} moved with it, in step: cross-coupled or mixed" in result.problems


def test_short_jittering_and_reversed_sticks_each_say_why() -> None:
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


def test_a_gap_in_the_reads_is_no_rest() -> None:
    # The reads stalled for 1.5 s mid-travel (a loaded machine): the one read since then
    # is not a second of rest; a second of reads at rest after it is.
    sticks = Sticks((128, 128, 0, 128))
    sticks.sweep(3, 0.0)
    before = sampled(sticks, Defects(), 0.0, 0.5)  # on the way up
    stalled = at(1.7, sticks.at(1.7))  # on the way down again, at 96
    assert not at_rest_after_travel([*before, stalled])
    after = sampled(sticks, Defects(), SWEEP_SECONDS, 1.2)
    assert at_rest_after_travel([*before, stalled, *after])


def test_no_movement_and_no_rest_are_failures_not_passes() -> None:
    still = [at(i / RATE, (128, 128, 0, 128)) for i in range(200)]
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
         "jitter_stick, bad_echo, mix)"),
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


def reads(
    sticks: Sticks, start: float, end: float, stall: tuple[float, float] | None = None
) -> list:
    """The check's reads of `sticks` from `start` to `end`, 20 ms each (9600 baud), as a
    loaded machine makes them when `stall` is (sent, answered): the read sent then waits
    for its thread until then. Channels 1-3 come in its first reply (0x06), just after it
    was sent, channel 4 in its second (0x04), just before it was answered."""
    samples: list[Sample] = []
    t = start
    while t < end:
        done = stall[1] if stall is not None and stall[0] <= t < stall[1] else t + 0.02
        first, last = sticks.at(t + 0.001), sticks.at(done - 0.001)
        samples.append(Sample(t, done, (*first[:3], last[3])))
        t = done
    return samples


def test_a_read_that_took_a_second_is_no_second_of_rest() -> None:
    """Seen under load (the flow test's "stick 4: rests at 0, it does not centre"): a read
    sent while stick 4 was held at 255 was answered a second later, its value from the way
    down (22); the next read caught the hold at 0. Stamped when it was sent, that read
    made 0.14 s of the stick near 0 look like a second of rest."""
    sticks = Sticks((128, 128, 0, 128))
    sticks.sweep(4, 0.0)
    seen = reads(sticks, 0.0, 1.61, stall=(0.575, 1.586))
    stalled = next(s for s in seen if s.answered - s.sent > 0.5)
    assert sticks.at(stalled.sent)[3] == 255 and 0 < stalled.values[3] < 32
    assert seen[-1].values[3] == 0  # the hold at the bottom, 0.4 s
    # The cause: the same reads stamped at their sending look like a second at 0.
    assert at_rest_after_travel([at(s.sent, s.values) for s in seen])
    assert not at_rest_after_travel(seen)
    # The window reaches back to a read answered a second before the last was sent: the hold at 255.
    assert rest_window(seen)[0].values[3] == 255
    # Read on to the end of the sweep: it rests where the hand let it go, the ends seen.
    seen += reads(sticks, seen[-1].answered, SWEEP_SECONDS + 1.2)
    assert at_rest_after_travel(seen)
    result = analyse(4, "aux", seen)
    assert result.problems == [] and (result.min, result.centre, result.max) == (0, 128, 255)


def test_a_stall_over_an_end_hides_the_travel_and_says_so() -> None:
    """Seen under load ("stick 2: travel 65-255 is 75%"): the reads stalled 0.9 s while
    the hand held the stick at 0; judged on what was seen, a good stick fails. The
    analysis says the travel went unseen (the step asks the person to move it again)."""
    sticks = Sticks((128, 128, 0, 128))
    sticks.sweep(2, 0.0)
    seen = reads(sticks, 0.0, SWEEP_SECONDS + 1.2, stall=(1.414, 2.298))
    assert at_rest_after_travel(seen)
    result = analyse(2, "elevator", seen, said_high_first=True)
    assert 0 < result.min < 90 and result.max == 255
    assert result.missed and result.unseen > UNSEEN
    assert result.problems[0].startswith(f"travel {result.min}-255 is ")
    assert result.problems[0].endswith(
        f"but the reads stalled {result.unseen:.1f} s while it was read: its ends may have "
        "gone unseen"
    )
    # Read without the stall, the same stick passes; a stick truly short is not "missed".
    assert analyse(2, "elevator", reads(sticks, 0.0, SWEEP_SECONDS + 1.2)).problems == []
    short = Sticks((128, 128, 0, 128))
    short.sweep(2, 0.0)
    samples = [
        Sample(s.sent, s.answered, Defects(short_stick=2).inputs(s.values, s.sent))
        for s in reads(short, 0.0, SWEEP_SECONDS + 1.2)
    ]
    result = analyse(2, "elevator", samples)
    assert not result.missed and result.problems[0].endswith("(needs 90%)")


def test_which_way_it_went_first_is_unknown_when_the_reads_began_after_it_left() -> None:
    # The person was quicker than the check's first read (a loaded machine): the stick was
    # on its way down from 255 when the reads began, so the first movement seen is down.
    sticks = Sticks((128, 128, 0, 128))
    sticks.sweep(1, 0.0)
    seen = reads(sticks, 0.9, SWEEP_SECONDS + 1.3)
    assert seen[0].values[0] > 128 + 16  # mid-sweep at the first read
    result = analyse(1, "rudder", seen, said_high_first=True)
    assert result.first is None and result.reversed is None
    assert not any("reversed" in p for p in result.problems), result.problems
    assert result.missed  # its top went unseen: the step asks for it once more
    assert "it was moving before the first read" in result.problems[0]
    assert analyse(1, "rudder", reads(sticks, 0.0, SWEEP_SECONDS + 1.3)).first == "high"


def test_which_way_it_went_first_is_unknown_across_a_stall() -> None:
    # The reads stalled from the rest until the stick was on its way down from 255: the
    # first value seen below the rest does not say it went low first (stamped at their
    # sending, the reads said it did: a person who said "high" was told it was reversed).
    sticks = Sticks((128, 128, 0, 128))
    sticks.sweep(4, 0.1)
    seen = [at(0.0, sticks.at(0.0)), *reads(sticks, 0.05, SWEEP_SECONDS + 1.3, stall=(0.05, 1.4))]
    assert seen[1].values[3] < 128 - 16
    result = analyse(4, "aux", seen, said_high_first=True)
    assert result.first is None and result.reversed is None
    assert result.missed and not any("reversed" in p for p in result.problems)  # top unseen too
    assert analyse(4, "aux", reads(sticks, 0.0, SWEEP_SECONDS + 1.3)).first == "high"


def test_which_way_it_went_first_is_unknown_when_its_first_read_came_late() -> None:
    # Seen in a loaded CI run ("stick 1: reversed" for a stick moved the right way): the
    # first read came after the stick had gone high and back through its centre, so it
    # started at the rest and seemed to go low first. Only the prompt's time tells.
    sticks = Sticks((128, 128, 0, 128))
    sticks.sweep(1, 0.0)  # at the prompt
    back = next(
        t / 1000 for t in range(1, 4000) if t > 100 and sticks.at(t / 1000)[0] <= 128
    )  # the centre again, on the way down from 255
    seen = reads(sticks, back, SWEEP_SECONDS + 1.3)
    assert abs(seen[0].values[0] - 128) <= 2 and max(s.values[0] for s in seen) < 255
    assert analyse(1, "rudder", seen, said_high_first=True).reversed is True  # without `since`
    result = analyse(1, "rudder", seen, said_high_first=True, since=0.0)
    assert result.first is None and result.reversed is None
    assert result.missed  # the step asks for it once more
    assert any(
        p == f"which way it went first went unseen: the first read came {back + 0.02:.1f} s "
        "after the prompt"
        for p in result.problems
    ), result.problems
    # Read from the prompt on, it went high first, as the person says.
    on_time = analyse(1, "rudder", reads(sticks, 0.0, SWEEP_SECONDS + 1.3), since=0.0)
    assert on_time.first == "high" and not on_time.missed


def test_a_stick_that_wandered_before_the_sweep_went_first_to_the_end_the_sweep_reached() -> None:
    # The quick-start emulator's sticks drift until the person takes one: stick 1 drifted
    # 20 below its rest before the sweep went up (a person slow to the prompt, a loaded
    # machine), and its first 16 counts away were down: "reversed" for a stick swept right.
    sticks = Sticks((128, 128, 0, 128))
    wander = [Sample(t / 50, t / 50 + 0.02, (128 - t, 128, 0, 128)) for t in range(21)]
    sticks.move(1, 108, 0.42)
    sticks.sweep(1, 0.44)
    seen = [*wander, *reads(sticks, 0.44, 0.44 + SWEEP_SECONDS + 1.3)]
    result = analyse(1, "rudder", seen, said_high_first=True, since=0.0)
    assert result.first == "high" and result.reversed is False, result.problems
    assert analyse(1, "rudder", seen, said_high_first=False).reversed is True


def test_a_sweep_hidden_by_a_stall_is_asked_for_again_not_failed_as_still() -> None:
    # Seen in a loaded run of the console's check: "stick 2: no channel moved" for a stick
    # the person swept while the reads waited for their thread the whole 2.4 s.
    sticks = Sticks((128, 128, 0, 128))
    sticks.sweep(2, 0.1)
    seen = reads(sticks, 0.0, SWEEP_SECONDS + 1.3, stall=(0.05, SWEEP_SECONDS + 0.2))
    result = analyse(2, "elevator", seen)
    assert result.moved is None and result.missed
    assert result.problems[0] == (
        "no channel moved (largest spread under 32), but the reads stalled: it may have "
        "moved unseen"
    )
    still = analyse(2, "elevator", reads(Sticks((128, 128, 0, 128)), 0.0, 3.0))
    assert still.moved is None and not still.missed  # a stick left alone is not "missed"
