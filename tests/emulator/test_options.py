"""Option and control-line parsers: good values, bad values with one-line errors, properties."""

from __future__ import annotations

import contextlib

import pytest
from hypothesis import assume, given
from hypothesis import strategies as st

from emulator import Board
from emulator.control import ControlError, Quit, handle
from emulator.faults import ALL
from emulator.options import (
    OPTION_NAMES,
    OptionError,
    parse_fault,
    parse_query,
    parse_ranges,
    parse_rc,
)
from fap_console.protocol import ServoRange


def test_query_options() -> None:
    c = parse_query("mode=MANUAL&baud=0&rc=1,2,3,255&turnaround=1ms&drop=all&split=2ms")
    assert (c.mode, c.baud, c.rc, c.turnaround) == ("manual", 0, (1, 2, 3, 255), 0.001)
    assert c.faults == {"drop": ALL, "split": 0.002}
    assert parse_query("rc=drift").rc_given and parse_query("rc=drift").rc is None
    assert parse_query("").faults == {}


def test_ranges() -> None:
    assert parse_ranges("20:80,20:80,0:90,20:80") == (
        ServoRange(20, 80),
        ServoRange(20, 80),
        ServoRange(0, 90),
        ServoRange(20, 80),
    )
    assert parse_ranges(" -45:45, 0.5:10 ,0:1,1:2")[1] == ServoRange(0.5, 10)
    for text, message in [
        ("20:80", "ranges: expected 4 LOW:HIGH ranges, got 1 in '20:80'"),
        ("20:80,20:80,0:90,20", "ranges: expected LOW:HIGH degrees, got '20'"),
        ("20:80,20:80,0:90,-400:1", "ranges: expected LOW:HIGH degrees, got '-400:1'"),
        ("20:80,20:80,0:90,x:1", "ranges: expected LOW:HIGH degrees, got 'x:1'"),
        ("20:80,20:80,0:90,inf:1", "ranges: expected LOW:HIGH degrees, got 'inf:1'"),
        ("20:80,20:80,0:90,20:20", "ranges: expected two different ends, got '20:20'"),
    ]:
        with pytest.raises(OptionError) as info:
            parse_ranges(text)
        assert str(info.value) == message


_DEGREES = st.floats(-360, 360, allow_nan=False).map(lambda x: round(x, 3))


@given(
    st.lists(st.tuples(_DEGREES, _DEGREES).filter(lambda r: r[0] < r[1]), min_size=4, max_size=4)
)
def test_ranges_round_trip(pairs: list[tuple[float, float]]) -> None:
    text = ",".join(f"{low}:{high}" for low, high in pairs)
    assert parse_ranges(text) == tuple(ServoRange(low, high) for low, high in pairs)


@given(st.text(max_size=30))
def test_ranges_parser_never_fails_any_other_way(text: str) -> None:
    try:
        parse_ranges(text)
    except OptionError as e:
        assert "\n" not in str(e) and str(e).startswith("ranges: ")


def test_fault_values() -> None:
    assert parse_fault("drop", "3") == 3
    assert parse_fault("drop", "all") == ALL
    assert parse_fault("corrupt", "off") == 0
    assert parse_fault("latency", "0.05s") == 0.05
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
    assert handle(board, "fault split 2ms") == "fault split 2ms"
    assert handle(board, "fault latency 0.05s") == "fault latency 50ms"
    assert board.faults == {
        "drop": 1,
        "corrupt": 5,
        "garbage": 2,
        "split": 0.002,
        "latency": 0.05,
        "noise": 0,
    }
    status = handle(board, "status")
    assert status is not None and "\n" not in status
    assert "faults=drop=all,corrupt=5,garbage=2,split=2ms,latency=50ms" in status
    assert handle(board, "fault clear") == "fault clear"
    assert "faults=none" in (handle(board, "status") or "")
    assert handle(board, "") is None
    with pytest.raises(Quit):
        handle(board, "quit")


@pytest.mark.parametrize(
    ("line", "says"),
    [
        ("mode sideways", "mode"),
        ("mode", "mode: expected"),
        ("rc 1,2,3", "rc"),
        ("rc 1,2,3,999", "rc"),
        ("fault drop lots", "drop"),
        ("fault melt 3", "unknown fault"),
        ("fault split", "fault: expected 'fault NAME VALUE'"),
        ("fault clear now", "takes nothing"),
        ("status please", "status: takes nothing"),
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


@pytest.mark.parametrize(
    ("line", "message"),
    [
        ("rc 1,2,3", "rc: expected 4 values, got 3 in '1,2,3'"),
        ("rc 1,2,3,4,5", "rc: expected 4 values, got 5 in '1,2,3,4,5'"),
        ("rc 300,1,2,3", "rc: values must be whole numbers 0-255, got 300 in '300,1,2,3'"),
        ("rc a,b,c,d", "rc: expected V1,V2,V3,V4 (each 0-255) or drift, got 'a,b,c,d'"),
        ("rc", "rc: expected 'rc V1,V2,V3,V4' or 'rc drift', got 'rc'"),
        ("mode", "mode: expected 'mode auto' or 'mode manual', got 'mode'"),
        ("mode auto now", "mode: expected 'mode auto' or 'mode manual', got 'mode auto now'"),
        ("status please", "status: takes nothing after it, got 'status please'"),
        ("fault clear now", "fault clear: takes nothing after it, got 'fault clear now'"),
    ],
)
def test_control_errors_are_one_clean_sentence(board: Board, line: str, message: str) -> None:
    with pytest.raises(ControlError) as info:
        handle(board, line)
    assert str(info.value) == message


def test_rc_accepts_spaces_after_commas(board: Board) -> None:
    assert handle(board, "rc 1, 2, 3, 4") == "rc 1,2,3,4"
    assert board.sticks == (1, 2, 3, 4)
    assert handle(board, "rc 5 ,6 , 7,8") == "rc 5,6,7,8"
    assert parse_rc("9, 10, 11, 12") == (9, 10, 11, 12)
    assert parse_query("rc=1,%202,%203,%204").rc == (1, 2, 3, 4)


@given(st.booleans(), st.text(max_size=20))
def test_every_rc_error_says_got_once(as_control_line: bool, text: str) -> None:
    assume("got" not in text)
    try:
        if as_control_line:
            handle(Board("prop"), f"rc {text}")
        else:
            parse_rc(text)  # what rc= in a URL and --rc on the command line call
    except (ControlError, OptionError) as e:
        assert str(e).count("got") == 1, str(e)


_WORDS = st.sampled_from(["mode", "rc", "fault", "status", "quit", "drop", "all", "clear", "off"])
_ARGS = st.one_of(_WORDS, st.text(max_size=8), st.floats().map(str), st.integers().map(str))


@given(st.one_of(st.text(max_size=40), st.lists(_ARGS, max_size=4).map(" ".join)))
def test_control_parser_never_fails_any_other_way(line: str) -> None:
    board = Board("prop")
    with contextlib.suppress(ControlError, Quit):
        reply = handle(board, line)
        assert reply is None or "\n" not in reply
