"""The command palette's entries: every console action by name (ctrl+p), none that moves a servo.

A palette runs its top fuzzy match on Enter, so a typo could pick any entry: no
entry may move a servo (those are keys on the selected slider, or `=` with a
value typed out). Textual's own entries are left out too: Maximize hides the mode
bar, its Keys panel squeezes it, Theme and Screenshot are not the console's,
and its Quit duplicates ours.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import TYPE_CHECKING

from textual.app import SystemCommand

from .widgets.servos import ServoPane

if TYPE_CHECKING:
    from .app import ConsoleApp

PALETTE: tuple[tuple[str, str, str], ...] = (
    ("STOP", "failsafe to every servo, then disarm (space)", "stop"),
    ("Arm / disarm", "arming asks for y (a)", "arm"),
    ("Unlock the throttle", "armed: its own y first; STOP locks it again (u)", "unlock"),
    ("Fast write on/off", "servos 1-3 as one 0x05 frame (f)", "fast_write"),
    ("Read once", "read every servo now (r)", "read_once"),
    ("Polling on/off", "read-back polling (p)", "polling"),
    ("Traffic pane", "TX/RX hex, decoded (t)", "traffic"),
    ("Flip safety pilot switch", "built-in emulator only (m)", "flip_mode"),
    ("Pick a port", "serial ports and the built-in emulator (o)", "pick_port"),
    ("Pre-flight check", "guided bench check, asks before moving anything (P)", "preflight"),
    ("Clear the log", "(ctrl+l)", "clear_log"),
    ("Keys", "the help screen (?)", "help"),
    ("Quit", "failsafe first if armed (q)", "quit"),
)


def console_commands(app: ConsoleApp, pane: ServoPane) -> Iterable[SystemCommand]:
    """App actions from PALETTE, servo selection, and the exact-value dialog (which moves
    nothing until a value is typed and entered)."""
    for title, help_text, action in PALETTE:
        yield SystemCommand(title, help_text, getattr(app, f"action_{action}"))
    for slider in pane.sliders:
        yield SystemCommand(
            f"Select servo {slider.number} ({slider.servo_name})",
            f"the keys act on it ({slider.number})",
            lambda n=slider.number: pane.action_pick(n),
        )
    yield SystemCommand(
        "Exact value for the selected servo", "0-255, 0x3A or 45° (=)", app.action_exact_value
    )
