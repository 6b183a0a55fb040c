"""Times need their unit on every front end, and the person's hand can let a stick go where it
rests on a real transmitter (a self-centring stick at its centre, a throttle closed)."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import pytest
from emulator_procs import EmulatorProcess
from hypothesis import given
from hypothesis import strategies as st

from emulator import Board
from emulator.control import ControlError, handle
from emulator.options import OptionError, parse_query
from emulator.sticks import SWEEP_SECONDS, Sticks, sweep_value


def test_a_bare_latency_on_the_control_line_is_refused_and_changes_nothing() -> None:
    board = Board("units")
    with pytest.raises(ControlError) as info:
        handle(board, "fault latency 16")
    assert str(info.value) == (
        "latency: a time needs its unit: 16ms or 16s, got '16' (only 0 goes bare)"
    )
    assert board.faults["latency"] == 0
    assert handle(board, "fault latency 16ms") == "fault latency 16ms"
    assert board.faults["latency"] == pytest.approx(0.016)
    assert handle(board, "fault latency 0") == "fault latency off"


@pytest.mark.parametrize("option", ["latency=16", "split=2", "turnaround=0.0003"])
def test_a_bare_time_in_a_fapemu_url_is_refused(option: str) -> None:
    name = option.split("=")[0]
    with pytest.raises(OptionError, match=rf"^{name}: a time needs its unit"):
        parse_query(option)


def test_a_bare_latency_on_the_command_line_exits_2_with_one_line(
    start_emulator: Callable[..., EmulatorProcess], tmp_path: Path
) -> None:
    emu = start_emulator("--pty", str(tmp_path / "board"), "--latency", "16")
    assert emu.wait() == 2
    err = emu.proc.stderr.read().decode()
    assert err == (
        "fap-emulator: error: argument --latency: a time needs its unit: 16ms or 16s, "
        "got '16' (only 0 goes bare)\n"
    )
    assert not (tmp_path / "board").exists()


@given(start=st.integers(0, 255), end=st.integers(0, 255), t=st.floats(0, 10))
def test_a_sweep_let_go_at_its_end_covers_the_travel_and_rests_there(
    start: int, end: int, t: float
) -> None:
    assert 0 <= sweep_value(start, t, end=end) <= 255
    assert sweep_value(start, SWEEP_SECONDS + t, end=end) == end
    sticks = Sticks((start, 7, 7, 7))
    sticks.sweep(1, 0.0, end=end)
    total = (255 - start) + 255 + end
    top, bottom = (255 - start) / total, (510 - start) / total
    assert sticks.at(top * SWEEP_SECONDS)[0] == 255
    assert sticks.at(bottom * SWEEP_SECONDS)[0] == 0
    assert sticks.at(SWEEP_SECONDS + 1)[0] == end
    # The first movement is up (to 255), whatever the end: a person can say which way.
    rising = [sticks.at(top * SWEEP_SECONDS * i / 50)[0] for i in range(51)]
    assert rising == sorted(rising)
    # Another stick taken later finds this one where it was let go.
    sticks.move(2, 100, SWEEP_SECONDS + 2)
    assert sticks.at(SWEEP_SECONDS + 3) == (end, 100, 7, 7)


@given(
    now=st.floats(0, 1000, allow_nan=False),
    later=st.floats(0, 100, allow_nan=False),
)
def test_sticks_at_rest_stay_where_they_drifted_to(now: float, later: float) -> None:
    """`rest`: a drifting set stops where it is; a sweep under way goes on; held sticks
    stay held (the pre-flight's hands near the sticks while the person reads)."""
    drifting = Sticks()
    there = drifting.at(now)
    drifting.rest(now)
    assert drifting.at(now + later) == there
    sweeping = Sticks((128, 7, 7, 7))
    sweeping.sweep(1, now)
    swept = [sweeping.at(now + SWEEP_SECONDS * i / 10) for i in range(11)]
    sweeping.rest(now)
    assert [sweeping.at(now + SWEEP_SECONDS * i / 10) for i in range(11)] == swept
    held = Sticks((1, 2, 3, 4))
    held.rest(now)
    assert held.at(now + later) == (1, 2, 3, 4)


def test_the_control_line_sweeps_to_an_end_and_refuses_a_bad_one() -> None:
    board = Board("hands", parse_query("rc=40,40,40,40"))
    assert handle(board, "stick 3 sweep 0") == "stick 3 sweep 0"
    for bad in ("stick 3 sweep 256", "stick 3 sweep low", "stick 3 100 5"):
        with pytest.raises(ControlError, match=r"^stick: expected 'stick N VALUE' or"):
            handle(board, bad)
