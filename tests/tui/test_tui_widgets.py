"""The console's parts on their own: value parsing, slider drawing, log and status text, keys."""

from __future__ import annotations

import asyncio
import random
from dataclasses import replace
from pathlib import Path
from typing import Any

import pytest
from hypothesis import given
from hypothesis import strategies as st
from rich.console import Console
from rich.segment import Segment
from rich.style import Style
from rich.text import Text
from textual.app import App, ComposeResult
from textual.color import Color
from textual.geometry import Region
from textual.widgets import Static
from tui_support import until

import fap_console.tui.app
from fap_console.config import ConsoleConfig
from fap_console.events import LinkChanged, Problem, Traffic
from fap_console.protocol import ServoRange, SetServo
from fap_console.state import (
    ArmState,
    Control,
    ControlChange,
    Counters,
    ErrorKind,
    LinkState,
    RoundTrip,
    ServoView,
    Snapshot,
)
from fap_console.tui.app import ConsoleApp
from fap_console.tui.format import clock_time
from fap_console.tui.keys import KEYS, markdown_table
from fap_console.tui.palette import PALETTE
from fap_console.tui.screens.help import key_table
from fap_console.tui.screens.value_entry import parse_value
from fap_console.tui.widgets.errorlog import count_title, entry_text, event_entry
from fap_console.tui.widgets.mode import ModeBar, timeline_text
from fap_console.tui.widgets.readback import ReadbackPane
from fap_console.tui.widgets.servos import ServoPane
from fap_console.tui.widgets.slider import (
    ACK_GLYPH,
    COMMAND_GLYPH,
    LEGEND,
    READBACK_GLYPH,
    STALE_READBACK_GLYPH,
    ServoSlider,
)
from fap_console.tui.widgets.status import VOLATILE_PERIOD, StatusLine, status_fields
from fap_console.tui.widgets.traffic import traffic_line

RANGE = ServoRange(20.0, 80.0)
PREFIX = 13
"""Cells before the track: marker, number, name, gap."""
TRACK_CELLS = 80 - PREFIX - 18
"""Track cells on an 80-column slider (18 cells of value, angle and LOCKED follow)."""


def snapshot(**changes: Any) -> Snapshot:
    """A hand-made client state: disarmed, connected, nothing known about the servos."""
    servos = tuple(ServoView(s.name, s.range, s.failsafe) for s in ConsoleConfig().servos)
    base = Snapshot(
        seq=1,
        port="fapemu://x",
        baud=9600,
        link=LinkState.CONNECTED,
        link_detail="",
        control=Control.UNKNOWN,
        arm=ArmState.DISARMED,
        servos=servos,
        rtt=RoundTrip(),
        counters=Counters(),
        wire_share=0.0,
        polling=True,
        poll_hz=10.0,
        fast_write=False,
        capture_path=None,
    )
    return replace(base, **changes)


# -- exact value entry -------------------------------------------------------------


@given(st.integers(0, 255), st.sampled_from(["", " ", "  "]))
def test_decimal_and_hex_values_parse_to_themselves(value: int, pad: str) -> None:
    assert parse_value(f"{pad}{value}{pad}", RANGE) == value
    assert parse_value(f"0x{value:02X}", RANGE) == value
    assert parse_value(f"0x{value:02x}", RANGE) == value


@given(st.floats(20.0, 80.0), st.sampled_from(["°", "deg", "d", " °", "DEG"]))
def test_angles_in_the_permitted_range_map_like_the_protocol(angle: float, unit: str) -> None:
    text = f"{angle:.2f}{unit}"
    assert parse_value(text, RANGE) == RANGE.value(round(angle, 2))


@given(st.text(max_size=12))
def test_any_text_is_a_value_or_a_one_line_value_error(text: str) -> None:
    try:
        value = parse_value(text, RANGE)
    except ValueError as error:
        message = str(error)
        assert message and "\n" not in message
    else:
        assert 0 <= value <= 255


@pytest.mark.parametrize("text", ["256", "-1", "0x100", "19°", "81deg", "", "12.5", "1e3"])
def test_out_of_range_or_malformed_values_are_refused(text: str) -> None:
    with pytest.raises(ValueError):
        parse_value(text, RANGE)


# -- the slider ----------------------------------------------------------------------


class Host(App[None]):
    """One slider alone, to pin exact states."""

    def __init__(self, slider: ServoSlider) -> None:
        super().__init__()
        self.slider = slider
        self.changes: list[int] = []
        self.refusals: list[int] = []

    def compose(self) -> ComposeResult:
        yield self.slider

    def on_servo_slider_changed(self, event: ServoSlider.Changed) -> None:
        self.changes.append(event.value)

    def on_servo_slider_refused(self, event: ServoSlider.Refused) -> None:
        self.refusals.append(event.value)


def test_a_slider_with_a_mover_hands_it_the_move_and_posts_nothing() -> None:
    slider = ServoSlider(1, "rudder", RANGE)
    host = Host(slider)
    moved: list[int] = []

    async def main() -> None:
        async with host.run_test(size=(80, 3)) as pilot:
            slider.locked = False
            slider.mover = lambda change: moved.append(change.value)
            slider.action_jump(200)
            assert moved == [200]  # before request() returned
            await pilot.pause()
            assert host.changes == []
            slider.mover = None
            slider.action_jump(10)
            await pilot.pause()
            assert (moved, host.changes) == ([200], [10])

    asyncio.run(main())


def rendered_text(**state: Any) -> Text:
    slider = ServoSlider(1, "rudder", RANGE)
    host = Host(slider)
    out: list[Text] = []

    async def main() -> None:
        async with host.run_test(size=(80, 3)) as pilot:
            for name, value in state.items():
                setattr(slider, name, value)
            await pilot.pause()
            out.append(slider.render())

    asyncio.run(main())
    return out[0]


def rendered(**state: Any) -> str:
    return rendered_text(**state).plain


def runs(text: Text) -> list[str]:
    """The runs of one style a line is drawn in (an SVG export writes one element each)."""
    segments = Console(width=200).render(text)
    return [seg.text for seg in Segment.simplify(segments) if seg.text.strip()]


def test_marks_sit_at_the_ends_and_the_command_covers_its_echo() -> None:
    line = rendered(locked=False, value=0, acknowledged=0, readback=255)
    track = line[PREFIX : PREFIX + TRACK_CELLS]
    assert track[0] == COMMAND_GLYPH
    assert ACK_GLYPH not in line  # same cell as the command, drawn under it
    assert track[-1] == READBACK_GLYPH
    assert "  0  20.0°" in line
    assert "LOCKED" not in line


def test_three_distinct_marks_and_locked_says_so() -> None:
    line = rendered(locked=True, value=200, acknowledged=100, readback=30)
    assert line.count(COMMAND_GLYPH) == line.count(ACK_GLYPH) == line.count(READBACK_GLYPH) == 1
    assert line.index(READBACK_GLYPH) < line.index(ACK_GLYPH) < line.index(COMMAND_GLYPH)
    assert line.rstrip().endswith("LOCKED")
    assert "200  67.1°" in line


def test_no_drawn_run_starts_with_a_space() -> None:
    # An SVG export (screenshots) drops a run's leading space: "03:04:05.000emulator: ...".
    lines = [
        entry_text(0.0, "emulator: switch set to manual", "log-note"),
        entry_text(0.0, "board answered safety pilot (0xFE)", "log-error", repeats=3),
        traffic_line(Traffic(0.0, "tx", bytes([0, 0x80, 0xAA]), SetServo(1, 128))),
        traffic_line(Traffic(0.0, "rx", bytes([0, 0x80, 0xAA]))),
        rendered_text(locked=False, value=0, acknowledged=0, readback=255),
        rendered_text(locked=True, value=7),
    ]
    for line in lines:
        for run in runs(line):
            assert not run.startswith(" "), (line.plain, run)
    assert entry_text(0.0, "x", "log-note").plain == "00:00:00.000 x"


def test_a_value_not_yet_echoed_is_in_italics() -> None:
    def italic_number(**state: Any) -> bool:
        text = rendered_text(**state)
        start = text.plain.index(str(state["value"]), PREFIX + TRACK_CELLS)
        return any(
            span.start <= start < span.end
            and isinstance(span.style, Style)
            and bool(span.style.italic)
            for span in text.spans
        )

    assert italic_number(locked=False, value=200, acknowledged=100)
    assert not italic_number(locked=False, value=200, acknowledged=200)


def test_unknown_values_show_dashes() -> None:
    line = rendered()
    assert "---  --.-°" in line
    assert COMMAND_GLYPH not in line


def test_keys_and_clicks_move_an_unlocked_slider_and_only_report_when_locked() -> None:
    slider = ServoSlider(2, "elevator", RANGE)
    host = Host(slider)

    async def main() -> None:
        async with host.run_test(size=(80, 3)) as pilot:
            slider.focus()
            await pilot.press("right")
            assert host.refusals == [129] and host.changes == [] and slider.value is None
            slider.locked = False
            slider.value = 100
            await pilot.press("right", "pageup", "shift+left", "end", "right", "home", "left", "c")
            assert host.changes == [101, 117, 101, 255, 255, 0, 0, 128]
            # A click on the track's first and last cells: 0 and 255.
            await pilot.click(slider, offset=(PREFIX, 0))
            await pilot.click(slider, offset=(PREFIX + TRACK_CELLS - 1, 0))
            assert host.changes[-2:] == [0, 255]
            await pilot.click(slider, offset=(2, 0))  # the name: not a value
            assert len(host.changes) == 10

    asyncio.run(main())


# -- panes from hand-made states ---------------------------------------------------------


def test_panes_follow_the_client_state() -> None:
    servos_pane: list[ServoPane] = []
    readback_pane: list[ReadbackPane] = []

    class Panes(App[None]):
        CSS_PATH = Path(fap_console.tui.app.__file__).with_name("app.tcss")  # their looks

        def compose(self) -> ComposeResult:
            servos_pane.append(ServoPane(snapshot()))
            readback_pane.append(ReadbackPane(snapshot(), id="readback"))
            yield servos_pane[0]
            yield readback_pane[0]

    async def main() -> None:
        async with Panes().run_test() as pilot:
            servos, readback = servos_pane[0], readback_pane[0]
            assert "LOCKED" in str(servos.border_title)
            assert all(s.locked for s in servos.sliders)
            state = snapshot(arm=ArmState.ARMED, control=Control.SAFETY_PILOT)
            servos.show(state)
            readback.show(state)
            await pilot.pause()
            assert not any(s.locked for s in servos.sliders)
            assert "SAFETY PILOT has control" in str(servos.border_title)
            assert "SAFETY PILOT's inputs" in str(readback.border_title)
            readback.show(snapshot(control=Control.AUTOPILOT))
            assert "autopilot's commands" in str(readback.border_title)
            silent = snapshot(link=LinkState.NO_RESPONSE, readback_stale=True)
            readback.show(silent)  # nothing was ever read: nothing to call old
            assert "OLD" not in str(readback.border_title)
            read = tuple(replace(s, readback=40) for s in silent.servos)
            readback.show(replace(silent, servos=read))
            assert "OLD values" in str(readback.border_title)
            await pilot.pause()
            assert readback.look == "old"
            muted = readback.app.theme_variables["foreground-muted"]
            for part in readback.query("ReadbackRow > *"):  # the old values look old
                assert part.styles.text_style.italic
                assert part.styles.color == Color.parse(muted)
            readback.show(state)
            await pilot.pause()
            assert readback.look == "safety-pilot"
            assert readback.styles.border_top[0] == "heavy"
            assert not any(p.styles.text_style.italic for p in readback.query("ReadbackRow > *"))
            # The marks' legend is in the title in every state, and fits 80 columns.
            for each in (snapshot(), snapshot(arm=ArmState.ARMED), state):
                servos.show(each)
                title = str(servos.border_title)
                assert title.endswith(LEGEND) and len(title) <= 80 - 2, title

    asyncio.run(main())


# -- times ----------------------------------------------------------------------------


@given(st.floats(1735776000.0, 1735776000.0 + 86000), st.floats(0, 300))
def test_log_times_never_run_backwards(t: float, later: float) -> None:
    # TZ=UTC (conftest) and one day (2025-01-02): the text sorts as the times do.
    assert clock_time(t) <= clock_time(t + later)
    assert clock_time(1735787045.9996) == "03:04:06.000"


# -- the mode bar's control timeline ------------------------------------------------------

CHANGES = st.lists(
    st.builds(
        ControlChange,
        st.floats(1.7e9, 1.8e9),
        st.sampled_from([Control.AUTOPILOT, Control.SAFETY_PILOT, Control.UNKNOWN]),
    ),
    min_size=1,
    max_size=8,
)


@given(CHANGES, st.integers(34, 200))
def test_the_timeline_is_the_latest_changes_that_fit_one_line(
    changes: list[ControlChange], width: int
) -> None:
    text = timeline_text(tuple(changes), width)
    assert len(text) <= width and "\n" not in text
    newest = changes[-1]
    assert text.endswith(f"{clock_time(newest.t, millis=False)} {newest.control.value}")
    shown = text.count(" → ") + 1 - text.count("… → ")
    assert shown >= 1 and ("…" in text) == (shown < len(changes))


def test_the_mode_bar_timeline_fits_80_columns() -> None:
    t = 1735787045.0
    timeline = tuple(
        ControlChange(t + i, c) for i, c in enumerate([Control.AUTOPILOT, Control.SAFETY_PILOT] * 2)
    )
    state = snapshot(control=Control.SAFETY_PILOT, control_timeline=timeline)
    bar = ModeBar(state, emulator=True, port_label="built-in emulator")

    class Bar(App[None]):
        def compose(self) -> ComposeResult:
            yield bar

    async def main() -> None:
        async with Bar().run_test(size=(80, 6)) as pilot:
            detail = bar.query_one("#mode-detail", Static)
            await until(pilot, lambda: detail.size.height == 1, "the timeline on one line")
            text = str(detail.content)
            assert len(text) <= 80, text
            assert text.startswith("control: … → ") and text.endswith("SAFETY PILOT")

    asyncio.run(main())


# -- log and status text ------------------------------------------------------------------


def test_log_title_counts_in_a_fixed_order() -> None:
    errors = {ErrorKind.GARBAGE: 4, ErrorKind.TIMEOUT: 2, ErrorKind.CHECKSUM: 1}
    title = count_title(snapshot(counters=Counters(errors=errors)))
    assert title == "Log: checksum (0xFD) 1 · timeout 2 · skipped garbage 4"
    assert count_title(snapshot()) == "Log: no errors"


def test_log_title_keeps_every_count_in_80_columns_and_probes_apart() -> None:
    errors = {
        ErrorKind.CORRUPT_REPLY: 9,
        ErrorKind.GARBAGE: 3,
        ErrorKind.SAFETY_PILOT: 2,
        ErrorKind.TIMEOUT: 12,
    }
    state = snapshot(counters=Counters(errors=errors, probe_refusals=36))
    full = count_title(state)
    assert full.endswith(" │ probes refused (0xFE) 36") and "reply with bad checksum 9" in full
    for width, probes in ((80, True), (60, False)):
        title = count_title(state, width)
        assert len(title) + 2 <= width, title
        for n in (" 2", " 12", " 9", " 3"):
            assert f"{n} ·" in title or title.endswith(n) or f"{n} │" in title, (n, title)
        assert ("probes 0xFE 36" in title) is probes


def test_log_title_counts_the_answers_the_check_asked_for_apart() -> None:
    expected = {ErrorKind.SAFETY_PILOT: 74, ErrorKind.GENERAL: 2}
    state = snapshot(counters=Counters(errors={ErrorKind.TIMEOUT: 1}, expected=expected))
    assert count_title(state) == "Log: timeout 1 │ expected in the check: 76"
    assert count_title(state, 40) == "Log: timeout 1 │ expected: 76"
    entry = event_entry(Problem(0.0, ErrorKind.CHECKSUM, "board answered checksum (0xFD)", True))
    assert entry == (0.0, "board answered checksum (0xFD) (expected)", "log-note")


def test_log_entries_name_the_error_once() -> None:
    message = "board answered safety pilot (0xFE) to servo 1 = 129"
    assert event_entry(Problem(0.0, ErrorKind.SAFETY_PILOT, message)) == (0.0, message, "log-error")
    entry = event_entry(Problem(0.0, ErrorKind.TIMEOUT, "no answer to read servo 4 within 104 ms"))
    assert entry is not None and entry[1] == "timeout: no answer to read servo 4 within 104 ms"
    refused = "board refused servo 1 = 129: safety pilot has control (0xFE)"
    entry = event_entry(Problem(0.0, ErrorKind.SAFETY_PILOT, refused))
    assert entry is not None and entry[1] == refused
    link = event_entry(LinkChanged(0.0, LinkState.NO_RESPONSE, "2 timeouts in a row"))
    assert link is not None and link[1] == "link NO RESPONSE: 2 timeouts in a row"


def test_a_lost_link_shows_no_live_looking_figures() -> None:
    live = snapshot(rtt=RoundTrip(0.0081, 0.0081, 0.0093, 40), wire_share=0.08)
    assert status_fields(live).volatile == "RTT 8.1 ms (p99 9.3 ms) │ wire 8%"
    down = replace(live, link=LinkState.DISCONNECTED, readback_stale=True)
    assert status_fields(down).volatile == "RTT -- │ wire --"
    silent = replace(live, link=LinkState.NO_RESPONSE, readback_stale=True)
    assert status_fields(silent).volatile == "RTT -- (no reply) │ wire 8%"
    line = rendered(locked=False, value=100, readback=30, readback_stale=True)
    assert STALE_READBACK_GLYPH in line and READBACK_GLYPH not in line


def test_status_line_says_every_field_and_throttles_only_jitter(monkeypatch: Any) -> None:
    monkeypatch.setenv("HOME", "/home/pilot")
    state = snapshot(
        rtt=RoundTrip(0.0063, 0.0064, 0.0071, 10),
        wire_share=0.123,
        capture_path="/home/pilot/.local/state/fap-console/a.jsonl",
    )
    fields = status_fields(state)
    assert fields.volatile == "RTT 6.3 ms (p99 7.1 ms) │ wire 12%"
    assert fields.steady == "poll 10 Hz │ single writes"
    assert fields.capture == "~/.local/state/fap-console/a.jsonl"
    line = StatusLine()
    line.show(state, now=0.0)
    jitter = replace(state, rtt=RoundTrip(0.0070, 0.0064, 0.0071, 11))
    assert not line.deferred
    line.show(jitter, now=0.1)
    assert line.fields == fields  # jitter alone waits
    assert line.deferred  # and is owed: the app must call again though nothing changes
    line.show(replace(jitter, polling=False), now=0.2)
    assert line.fields is not None and line.fields.steady.startswith("poll off")
    assert not line.deferred
    busy = replace(jitter, polling=False, wire_share=0.5)
    line.show(busy, now=0.2 + VOLATILE_PERIOD / 2)
    assert line.fields.volatile.endswith("wire 12%")  # jitter again, too soon
    assert line.deferred
    line.show(busy, now=0.2 + VOLATILE_PERIOD)
    assert line.fields.volatile.endswith("wire 50%")
    assert not line.deferred


# -- keys -----------------------------------------------------------------------------


def _help_keys() -> set[str]:
    names = {"pgdn": "pagedown", "pgup": "pageup", "=": "equals_sign", "?": "question_mark"}
    keys: set[str] = set()
    for entry in KEYS:
        for part in entry.keys.replace(",", " ").split():
            for key in part.split("/"):
                if key == "1-4":
                    keys.update("1234")
                elif key.startswith("shift+"):
                    keys.add(key)
                else:
                    keys.add(names.get(key, key))
    keys.update({"shift+right", "shift+left"})
    return keys


def test_help_explains_the_marks() -> None:
    console = Console(width=78)
    with console.capture() as capture:
        console.print(key_table())
    row = next(line for line in capture.get().splitlines() if line.startswith("Marks"))
    for glyph in (COMMAND_GLYPH, ACK_GLYPH, READBACK_GLYPH, STALE_READBACK_GLYPH):
        assert glyph in row
    assert "commanded, echo, read-back, old read-back" in row


def test_every_binding_is_in_the_help_and_every_app_action_in_the_palette() -> None:
    help_keys = _help_keys()
    bindings = [*ConsoleApp.BINDINGS, *ServoSlider.BINDINGS, *ServoPane.BINDINGS]
    for binding in bindings:
        for key in binding.key.split(","):  # type: ignore[union-attr]
            assert key in help_keys, key
    palette_actions = {action for _, _, action in PALETTE}
    for binding in ConsoleApp.BINDINGS:
        if binding.action == "disarm":  # type: ignore[union-attr]
            # a's second binding, for the footer's word: the palette's "Arm / disarm" does both.
            assert "arm" in palette_actions
            continue
        assert binding.action in palette_actions, binding.action  # type: ignore[union-attr]
    table = markdown_table()
    assert table.count("\n") == len(KEYS) + 1


def cells(text: Text) -> list[tuple[str, Style | None]]:
    """A rendered line, cell by cell: each character with its style."""
    out: list[tuple[str, Style | None]] = []
    for seg in Console(width=200).render(text):
        out.extend((ch, seg.style) for ch in seg.text)
    return out


def test_a_moving_read_back_under_the_lock_hint_repaints_only_what_changed() -> None:
    """Issue 19: the hint stays where it is while the read-back moves clear of it, so a
    move repaints the mark's two cells (and the hint's old and new cells when it must
    move), not the line. Every change of the line outside the cells repainted comes
    with a whole-line repaint: the screen stays true."""
    slider = ServoSlider(3, "throttle", RANGE)
    host = Host(slider)
    rng = random.Random(19)
    sweep = [*range(0, 256, 3), *range(255, -1, -4)]
    moves = sweep + [rng.randrange(256) for _ in range(150)] + sweep
    partial: list[int] = []

    async def main() -> None:
        async with host.run_test(size=(80, 3)) as pilot:
            slider.locked, slider.lock_hint, slider.value = True, "u unlocks the throttle", 0
            slider.acknowledged = 0
            await pilot.pause()
            seen: list[tuple[Region | None, ...]] = []
            original = slider.refresh

            def refresh(*regions: Region, **kwargs: Any) -> Any:
                seen.append(regions or (None,))
                return original(*regions, **kwargs)

            slider.refresh = refresh  # type: ignore[method-assign]  # recording, then the real one
            before = cells(slider.render())
            for value in moves:
                seen.clear()
                slider.readback = value
                line = slider.render()
                after = cells(line)
                track = line.plain[PREFIX : PREFIX + TRACK_CELLS]
                assert READBACK_GLYPH in track or value < 3  # never covered by the words
                assert "unlocks" in track or "LOCKED" in track  # the hint is always there
                if any(None in r for r in seen):
                    before = after
                    continue
                painted = {
                    x for rs in seen for r in rs if r is not None for x in range(r.x, r.right)
                }
                changed = {x for x, (a, b) in enumerate(zip(before, after, strict=True)) if a != b}
                assert changed <= painted, (value, sorted(changed - painted))
                partial.append(value)
                before = after

    asyncio.run(main())
    assert len(partial) == len(moves)  # no move repainted the whole line
