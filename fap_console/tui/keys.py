"""The console's keys in one table: the help screen, the README and a test all read it."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class KeyHelp:
    keys: str
    """As the user types them, e.g. `shift+left / pgdn`."""
    what: str
    group: str


KEYS: tuple[KeyHelp, ...] = (
    KeyHelp("space", "STOP, on any screen: failsafe, then disarm", "Safety"),
    KeyHelp("a", "arm (asks for y) / disarm", "Safety"),
    KeyHelp("u", "armed: unlock the throttle (failsafe 0), asks for y; STOP locks it", "Safety"),
    KeyHelp("q", "quit (failsafe first if armed)", "Safety"),
    KeyHelp("1-4, up/down", "select a servo", "Servos"),
    KeyHelp("left/right", "selected servo -1 / +1", "Servos"),
    KeyHelp("shift+left/right", "selected servo -16 / +16", "Servos"),
    KeyHelp("pgdn/pgup", "selected servo -16 / +16", "Servos"),
    KeyHelp("home/end", "selected servo to 0 / 255", "Servos"),
    KeyHelp("c", "selected servo to centre (128)", "Servos"),
    KeyHelp("=", "type an exact value: 0-255, 0x3A or 45°", "Servos"),
    KeyHelp("mouse", "click or drag a track (never needed)", "Servos"),
    KeyHelp("f", "fast write on/off: servos 1-3 in one 0x05 frame", "Board"),
    KeyHelp("r", "read every servo once", "Board"),
    KeyHelp("p", "read-back polling on/off", "Board"),
    KeyHelp("m", "emulator only: flip the safety pilot's switch", "Board"),
    KeyHelp("o", "pick another port", "Board"),
    KeyHelp("P", "guided pre-flight check, with a report", "Board"),
    KeyHelp("w", "emulator only, in the pre-flight: move the stick it asks for", "Board"),
    KeyHelp("t", "traffic pane on/off", "Screen"),
    KeyHelp("ctrl+l", "clear the log", "Screen"),
    KeyHelp("?", "this help (escape closes)", "Screen"),
    KeyHelp("ctrl+p", "command palette: every action by name", "Screen"),
)


def markdown_table() -> str:
    """The key table as Markdown, for the README."""
    rows = ["| Key | What it does |", "| :- | :- |"]
    rows += [f"| `{k.keys}` | {k.what} |" for k in KEYS]
    return "\n".join(rows)
