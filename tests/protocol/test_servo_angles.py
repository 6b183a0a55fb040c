"""Servo value <-> angle over each servo's permitted range."""

from __future__ import annotations

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from fap_console.protocol import ServoRange

ends = st.floats(-360, 360, allow_nan=False).map(lambda x: round(x, 1))
ranges = st.tuples(ends, ends).filter(lambda t: t[0] != t[1]).map(lambda t: ServoRange(*t))
"""Either way round: low > high is a reversed servo."""


def test_spec_example_0x3a_over_20_to_80_is_33_6_degrees() -> None:
    assert round(ServoRange(20, 80).angle(0x3A), 1) == 33.6
    assert ServoRange() == ServoRange(20, 80)


@given(ranges)
def test_value_ends_are_the_range_ends(r: ServoRange) -> None:
    assert r.angle(0) == r.low
    assert math.isclose(r.angle(255), r.high)
    assert r.value(r.low) == 0
    assert r.value(r.high) == 255


@given(ranges)
def test_every_value_survives_the_trip_through_degrees(r: ServoRange) -> None:
    angles = [r.angle(v) for v in range(256)]
    assert [r.value(a) for a in angles] == list(range(256))
    assert angles == sorted(angles, reverse=r.reversed)


@given(ranges, st.floats(-1e6, 1e6, allow_nan=False))
def test_every_angle_maps_to_the_nearest_value_inside_the_range(r: ServoRange, a: float) -> None:
    v = r.value(a)
    clamped = min(max(a, r.smallest), r.largest)
    step = abs(r.high - r.low) / 255
    assert abs(r.angle(v) - clamped) <= step / 2 + 1e-9
    # Reversing the range mirrors the value (a value exactly halfway may round either way).
    halfway = abs(abs(r.angle(v) - clamped) - step / 2) < 1e-9
    assert ServoRange(r.high, r.low).value(a) == 255 - v or halfway


def test_a_reversed_servo_maps_0_to_its_low_end() -> None:
    r = ServoRange(80, 20)
    assert (r.angle(0), r.angle(255)) == (80, 20)
    assert [r.value(a) for a in (1e9, 80, 50, 20, -1e9)] == [0, 0, 128, 255, 255]


def test_each_servo_has_its_own_range() -> None:
    rudder, throttle = ServoRange(20, 80), ServoRange(0, 180)
    assert round(rudder.angle(128), 2) == 50.12
    assert round(throttle.angle(128), 2) == 90.35
    # Both are exactly 127.5 steps up their ranges: a tie goes to the even value.
    assert throttle.value(90) == 128
    assert rudder.value(50) == 128


def test_angles_outside_the_range_clamp_to_its_ends() -> None:
    r = ServoRange(20, 80)
    assert [r.value(a) for a in (-1e9, 0, 19.9, 80.1, 1e9)] == [0, 0, 0, 255, 255]
    assert r.value(math.inf) == 255
    assert r.value(-math.inf) == 0


@pytest.mark.parametrize(
    ("low", "high"),
    [(20, 20), (-5.5, -5.5), (math.nan, 80), (20, math.inf), ("20", "80"), (True, 80), (None, 80)],
)
def test_bad_ranges_are_refused(low: object, high: object) -> None:
    with pytest.raises(ValueError, match="^permitted angle needs"):
        ServoRange(low, high)  # type: ignore[arg-type]


@pytest.mark.parametrize("value", [-1, 256, True, 1.5, "58"])
def test_angle_refuses_values_the_board_cannot_carry(value: object) -> None:
    with pytest.raises(ValueError, match="^value must be an integer 0-255"):
        ServoRange().angle(value)  # type: ignore[arg-type]


@pytest.mark.parametrize("angle", [math.nan, "33.6", None, False])
def test_value_refuses_what_is_not_an_angle(angle: object) -> None:
    with pytest.raises(ValueError, match="^angle must be a number of degrees"):
        ServoRange().value(angle)  # type: ignore[arg-type]
