"""HelpScreen: every key, from the one key table (keys.py)."""

from __future__ import annotations

from typing import ClassVar

from rich.table import Table
from textual.app import ComposeResult
from textual.binding import Binding, BindingType
from textual.containers import VerticalScroll
from textual.widgets import Static

from ..keys import KEYS
from ..widgets.slider import MARKS
from .dialog import Dialog


def key_table() -> Table:
    """Group, key, what it does: one row per entry of the key table."""
    table = Table(box=None, show_header=False, pad_edge=False, expand=True)
    table.add_column("group", style="dim", no_wrap=True)
    table.add_column("key", style="bold", no_wrap=True)
    table.add_column("what", ratio=1)
    group = None
    for key in KEYS:
        table.add_row(key.group if key.group != group else "", key.keys, key.what)
        group = key.group
    # What the marks on a servo's track mean (also in the servo pane's title).
    table.add_row("Marks", *MARKS)
    return table


class HelpScreen(Dialog[None]):
    """The key table; escape, enter or ? closes it, q quits as on the main screen."""

    BINDINGS: ClassVar[list[BindingType]] = [
        Binding("escape,enter,question_mark", "dismiss", "Close", show=True),
        Binding("q", "app.quit", "Quit"),
        Binding("up", "scroll(-1)", show=False),
        Binding("down", "scroll(1)", show=False),
        Binding("pageup", "page(-1)", show=False),
        Binding("pagedown", "page(1)", show=False),
        Binding("home", "page(-1000)", show=False),
        Binding("end", "page(1000)", show=False),
    ]

    def compose_dialog(self) -> ComposeResult:
        with VerticalScroll(id="help-box") as box:
            box.border_title = "Keys (escape closes)"
            box.can_focus = False
            yield Static(key_table())

    def action_scroll(self, lines: int) -> None:
        self.query_one("#help-box", VerticalScroll).scroll_relative(y=lines, animate=False)

    def action_page(self, pages: int) -> None:
        box = self.query_one("#help-box", VerticalScroll)
        box.scroll_relative(y=pages * max(1, box.scrollable_content_region.height), animate=False)
