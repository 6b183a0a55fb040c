"""What reaches the terminal equals a full render of the screen, cell for cell.

The console repaints only what changed, to save bytes on a slow SSH link; a repaint
that misses a cell leaves text on the terminal that the console never meant (issue 8:
`wire 8ingle writes`, `RTT 105 ms` for 10.5 ms). These tests feed the console's real
terminal output to a VT emulator (replay.py) and compare it with a full repaint after
every step of hypothesis-generated sequences of client state, keys and resizes.
"""

from __future__ import annotations

import asyncio
import itertools
from typing import Any

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from replay import ReplayDriver, ScriptedClient, check_terminal, terminal
from textual.pilot import Pilot

from fap_console.events import ArmChanged, ControlChanged, LinkChanged, Problem, Traffic
from fap_console.protocol import ServoEcho, SetServo
from fap_console.state import ArmState, Control, Counters, ErrorKind, LinkState, RoundTrip
from fap_console.testing import STEADY
from fap_console.tui.app import ConsoleApp, create_app

T0 = 1735787045.0

_rtt = st.one_of(
    st.none(),
    st.sampled_from([0.0, 0.0005, 0.0099, 0.0105, 0.099, 0.105, 1.0, 9.99, 12.5, 123.0]),
    st.floats(0.0, 200.0),
)
_words = st.text(alphabet="abcdefgh ijk0123456789:/._-", min_size=0, max_size=40)
_message = st.one_of(
    _words,
    st.builds(lambda w, n: (w + " ") * n, _words, st.integers(1, 8)),  # wraps
    st.sampled_from(["no answer for servo 1 within 0.2 s", "checksum 0x12 != 0xAA"]),
)
_servo_values = st.lists(st.one_of(st.none(), st.integers(0, 255)), min_size=4, max_size=4)
_KEYS = [
    "right", "left", "up", "down", "shift+right", "t", "question_mark", "o", "escape",
    "a", "y", "n", "enter", "p", "f", "m", "r", "space", "ctrl+l", "1", "2", "5", "=",
    "ctrl+p",
]  # fmt: skip

_SIZES = [(40, 12), (80, 14), (39, 15), (40, 15), (59, 20), (60, 20), (109, 30), (110, 30)]
_action = st.one_of(
    st.tuples(st.just("link"), st.sampled_from(LinkState), _message),
    st.tuples(st.just("control"), st.sampled_from(Control)),
    st.tuples(st.just("arm"), st.sampled_from(ArmState)),
    st.tuples(st.just("rtt"), _rtt, _rtt),
    st.tuples(st.just("wire"), st.floats(0.0, 1.0)),
    st.tuples(st.just("poll"), st.booleans(), st.sampled_from([0.5, 2.0, 10.0, 12.5, 100.0])),
    st.tuples(st.just("fast"), st.booleans()),
    st.tuples(st.just("capture"), st.one_of(st.none(), _words.map(lambda w: "/tmp/" + w))),
    st.tuples(st.just("log"), st.sampled_from(ErrorKind), _message, st.integers(1, 3)),
    st.tuples(
        st.just("errors"), st.dictionaries(st.sampled_from(ErrorKind), st.integers(0, 10**6))
    ),
    st.tuples(st.just("readback"), _servo_values, st.booleans()),
    st.tuples(st.just("ack"), _servo_values),
    st.tuples(st.just("traffic"), st.integers(0, 255), st.integers(1, 12)),
    st.tuples(st.just("spark"), st.integers(1, 5)),
    st.tuples(st.just("key"), st.sampled_from(_KEYS)),
    st.tuples(st.just("resize"), st.integers(-3, 3), st.integers(-2, 2)),
    # Across the breakpoints: too small, cramped mode bar, traffic beside the log.
    st.tuples(st.just("resize to"), st.sampled_from(_SIZES)),
)


def _apply(app: ConsoleApp, client: ScriptedClient, action: tuple[Any, ...], t: float) -> None:
    kind, *args = action
    s = client.script
    if kind == "link":
        state, detail = args
        client.update(link=state, link_detail=detail)
        client.scripted_events.append(LinkChanged(t, state, detail))
    elif kind == "control":
        client.update(control=args[0])
        client.scripted_events.append(ControlChanged(t, s.control, args[0]))
    elif kind == "arm":
        client.update(arm=args[0])
        client.scripted_events.append(ArmChanged(t, args[0], "test"))
    elif kind == "rtt":
        last, p99 = args
        client.update(rtt=RoundTrip(last=last, mean=last, p99=p99, count=1))
    elif kind == "wire":
        client.update(wire_share=args[0])
    elif kind == "poll":
        client.update(polling=args[0], poll_hz=args[1])
    elif kind == "fast":
        client.update(fast_write=args[0])
    elif kind == "capture":
        client.update(capture_path=args[0])
    elif kind == "log":
        error, message, times = args
        for i in range(times):
            client.scripted_events.append(Problem(t + i * 0.001, error, message))
    elif kind == "errors":
        client.update(counters=Counters(errors=args[0]))
    elif kind == "readback":
        values, stale = args
        servos = tuple(
            sv if v is None else dataclass_replace(sv, readback=v)
            for sv, v in zip(s.servos, values, strict=True)
        )
        client.update(servos=servos, readback_stale=stale)
    elif kind == "ack":
        servos = tuple(
            dataclass_replace(sv, acknowledged=v, commanded=v)
            for sv, v in zip(s.servos, args[0], strict=True)
        )
        client.update(servos=servos)
    elif kind == "traffic":
        value, count = args
        for i in range(count):
            frame = SetServo(1 + i % 4, value)
            client.scripted_events.append(Traffic(t, "tx", bytes(frame.encode()), frame))
            echo = ServoEcho(1 + i % 4, value)
            client.scripted_events.append(Traffic(t, "rx", bytes(echo.encode()), echo))


def dataclass_replace(obj: Any, **changes: Any) -> Any:
    import dataclasses

    return dataclasses.replace(obj, **changes)


async def _run(pilot: Pilot[Any], client: ScriptedClient, actions: list[tuple[Any, ...]]) -> None:
    app = pilot.app
    assert isinstance(app, ConsoleApp)
    await check_terminal(pilot, "start-up")
    clock = itertools.count(1)
    for action in actions:
        t = T0 + next(clock)
        kind = action[0]
        if kind == "key":
            await pilot.press(action[1])
        elif kind == "spark":
            for _ in range(action[1]):
                app.sample_sparklines()
        elif kind == "resize":
            width, height = terminal(app).size
            size = (max(20, width + action[1]), max(8, height + action[2]))
            terminal(app).resize(*size)
            await pilot.resize_terminal(*size)
        elif kind == "resize to":
            terminal(app).resize(*action[1])
            await pilot.resize_terminal(*action[1])
        else:
            _apply(app, client, action, t)
        if app.client is not client:
            # A port picked (`o`, Enter): a live board drives the screen from here on,
            # so the terminal and a repaint a moment later may both be true and differ.
            return
        app.refresh_from_client()
        await check_terminal(pilot, f"{action!r} (all: {actions!r})")


def _replay(size: tuple[int, int], actions: list[tuple[Any, ...]]) -> None:
    client = ScriptedClient("fapemu://?baud=0", record=False, reconnect=False)
    app = create_app(client=client, **STEADY, spark_hz=0)
    app.driver_class = ReplayDriver

    async def main() -> None:
        async with app.run_test(headless=False, size=size) as pilot:
            await _run(pilot, client, actions)

    asyncio.run(main())


@pytest.mark.parametrize("size", [(80, 24), (120, 40)], ids=["80x24", "120x40"])
@settings(
    max_examples=12,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)
@given(actions=st.lists(_action, min_size=1, max_size=14))
def test_terminal_equals_a_full_render(size: tuple[int, int], actions: list[Any]) -> None:
    _replay(size, actions)


def test_status_line_fields_changing_length() -> None:
    """The seen cases of issue 8, one by one: wire 8% -> 10%, RTT 10.5 ms -> 105 ms,
    polling turned off, a longer and a shorter capture path."""
    _replay(
        (80, 24),
        [
            ("link", LinkState.CONNECTED, ""),
            ("rtt", 0.0105, 0.0105),
            ("wire", 0.08),
            ("wire", 0.10),
            ("rtt", 0.105, 0.0105),
            ("rtt", 0.0105, None),
            ("poll", False, 10.0),
            ("poll", True, 12.5),
            ("capture", "/tmp/a-much-longer-capture-file-name.jsonl"),
            ("capture", "/tmp/x"),
            ("fast", True),
            ("fast", False),
        ],
    )


def test_a_palette_search_with_no_match_then_a_change() -> None:
    """textual's palette changes its list 0.5 s after a search that matched nothing: the
    comparison waits for that (it compared a terminal from before with a render from after,
    a failure hypothesis found under load, not a repaint the console missed)."""
    _replay((80, 24), [("key", "ctrl+p"), ("key", "question_mark"), ("fast", True)])


@pytest.mark.parametrize("keys", [("ctrl+p",), ("equals_sign",)], ids=["palette", "value"])
def test_no_text_field_blinks_in_a_steady_console(keys: tuple[str, ...]) -> None:
    """With blink_cursors off, a focused text field, textual's command palette's too, shows a
    steady cursor: a blink between two reads of the screen made the terminal differ from a
    full render (seen at 120x40 after ctrl+p under load)."""
    from textual.widgets import Input
    from tui_support import drive, fast_app, until

    app = fast_app()

    async def scenario(pilot: Pilot[Any]) -> None:
        await pilot.press(*keys)

        def focused_input() -> Input | None:
            field = app.screen.focused
            return field if isinstance(field, Input) else None

        await until(pilot, lambda: focused_input() is not None, f"a text field after {keys}")
        field = focused_input()
        assert field is not None
        assert field.cursor_blink is False

    drive(app, scenario)
