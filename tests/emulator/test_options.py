"""Option and control-line parsers: good values, bad values with one-line errors, properties."""

from __future__ import annotations

import contextlib

import pytest
from hypothesis import given
from hypothesis import strategies as st

from emulator import Board
from emulator.control import ControlError, Quit, handle
from emulator.faults import ALL
from emulator.options import OPTION_NAMES, OptionError, parse_fault, parse_query, parse_rc


def test_query_options() -> None:
    c = parse_query("mode=MANUAL&baud=0&rc=1,2,3,255&turnaround=0.001&drop=all&split=0.002")
    assert (c.mode, c.baud, c.rc, c.turnaround) == ("manual", 0, (1, 2, 3, 255), 0.001)
    assert c.faults == {"drop": ALL, "split": 0.002}
    assert parse_query("rc=drift").rc_given and parse_query("rc=drift").rc is None
    assert parse_query("").faults == {}


def test_fault_values() -> None:
    assert parse_fault("drop", "3") == 3
    assert parse_fault("drop", "all") == ALL
    assert parse_fault("corrupt", "off") == 0
    assert parse_fault("latency", "0.05") == 0.05
    for name, text in [("garbage", "all"), ("split", "-1"), ("latency", "inf"), ("drop", "")]:
        with pytest.raises(OptionError, match=name):
            parse_fault(name, text)


_KEYS = st.sampled_from([*OPTION_NAMES, "x"])
_PAIRS = st.lists(st.tuples(_KEYS, st.text(max_size=10)), max_size=4)


@given(st.one_of(st.text(max_size=40), _PAIRS.map(lambda ps: "&".join(f"{k}={v}" for k, v in ps))))
def test_query_parser_never_fails_any_other_way(query: str) -> None:
    try:
        parse_query(query)
    except OptionError as e:
        assert "\n" not in str(e)


@given(st.lists(st.integers(0, 255), min_size=4, max_size=4))
def test_rc_round_trips(values: list[int]) -> None:
    assert parse_rc(",".join(map(str, values))) == tuple(values)


@pytest.fixture
def board() -> Board:
    return Board("ctl")


def test_control_lines(board: Board) -> None:
    assert handle(board, "mode manual") == "mode manual"
    assert board.mode == "manual"
    assert handle(board, "  MODE   auto ") == "mode auto"
    assert handle(board, "rc 10,20,30,40") == "rc 10,20,30,40"
    assert board.sticks == (10, 20, 30, 40)
    assert handle(board, "rc drift") == "rc drift"
    assert board.status()["rc"] is None
    assert handle(board, "fault drop 3") == "fault drop 3"
    assert handle(board, "fault drop all") == "fault drop all"
    assert handle(board, "fault corrupt 5") == "fault corrupt 5"
    assert handle(board, "fault garbage 2") == "fault garbage 2"
    assert handle(board, "fault split 0.002") == "fault split 0.002"
    assert handle(board, "fault latency 0.05") == "fault latency 0.05"
    assert board.faults == {"drop": 1, "corrupt": 5, "garbage": 2, "split": 0.002, "latency": 0.05}
    status = handle(board, "status")
    assert status is not None and "\n" not in status
    assert "faults=drop=all,corrupt=5,garbage=2,split=0.002,latency=0.05" in status
    assert handle(board, "fault clear") == "fault clear"
    assert "faults=none" in (handle(board, "status") or "")
    assert handle(board, "") is None
    with pytest.raises(Quit):
        handle(board, "quit")


@pytest.mark.parametrize(
    ("line", "says"),
    [
        ("mode sideways", "mode"),
        ("mode", "usage: mode"),
        ("rc 1,2,3", "rc"),
        ("rc 1,2,3,999", "rc"),
        ("fault drop lots", "drop"),
        ("fault melt 3", "unknown fault"),
        ("fault split", "usage: fault"),
        ("fault clear now", "usage"),
        ("status please", "usage: status"),
        ("launch", "unknown command"),
    ],
)
def test_bad_control_lines_change_nothing(board: Board, line: str, says: str) -> None:
    before = board.status()
    with pytest.raises(ControlError, match=says) as info:
        handle(board, line)
    assert "\n" not in str(info.value)
    after = board.status()
    assert {k: before[k] for k in ("mode", "rc", "faults")} == {
        k: after[k] for k in ("mode", "rc", "faults")
    }


_WORDS = st.sampled_from(["mode", "rc", "fault", "status", "quit", "drop", "all", "clear", "off"])
_ARGS = st.one_of(_WORDS, st.text(max_size=8), st.floats().map(str), st.integers().map(str))


@given(st.one_of(st.text(max_size=40), st.lists(_ARGS, max_size=4).map(" ".join)))
def test_control_parser_never_fails_any_other_way(line: str) -> None:
    board = Board("prop")
    with contextlib.suppress(ControlError, Quit):
        reply = handle(board, line)
        assert reply is None or "\n" not in reply
