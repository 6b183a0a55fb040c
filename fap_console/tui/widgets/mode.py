"""ModeBar: link, control and arming as badges in text and colour, plus the control timeline."""

from __future__ import annotations

from collections.abc import Iterable

from rich.cells import cell_len
from textual import events
from textual.app import ComposeResult
from textual.containers import Horizontal, Vertical
from textual.widgets import Static

from ...client.boot import WAITING_BAR
from ...client.messages import owed_words
from ...state import ArmState, Control, ControlChange, LinkState, Snapshot
from ..format import clock_time, shorten

TIMELINE_LENGTH = 4
"""Control changes shown at most on the timeline line (the log keeps all of them)."""


def timeline_text(changes: tuple[ControlChange, ...], width: int) -> str:
    """`control: 03:04:05 AUTOPILOT → 03:04:09 SAFETY PILOT`: the latest changes that fit
    in `width` cells (0: no limit), `…` for the older ones left out. One line, never two."""
    if not changes:
        return "control: no change seen yet"
    steps = [f"{clock_time(c.t, millis=False)} {c.control.value}" for c in changes]
    shown = steps[-TIMELINE_LENGTH:]
    while True:
        head = "control: … → " if len(shown) < len(steps) else "control: "
        text = head + " → ".join(shown)
        if not width or len(text) <= width or len(shown) == 1:
            return text
        shown = shown[1:]


def debt_text(snapshot: Snapshot) -> str:
    """The failsafe still owed, in words ("FAILSAFE OWED: servo 3 not confirmed (checksum
    (0xFD))"); empty when nothing is owed. The words alone carry it (NO_COLOR)."""
    return owed_words(snapshot.owed)


def control_word(snapshot: Snapshot) -> Control:
    """The control badge's word: UNKNOWN once no answer has shown it for a while (the
    second line says when it was last seen), never a confident stale word."""
    return Control.UNKNOWN if snapshot.control_seen is not None else snapshot.control


def last_seen_text(snapshot: Snapshot) -> str:
    """`control last seen 03:04:05: AUTOPILOT; no answer since says who has it`, or empty."""
    if snapshot.control_seen is None:
        return ""
    when = clock_time(snapshot.control_seen, millis=False)
    return f"control last seen {when}: {snapshot.control.value}; no answer since says who has it"


_LINK_CLASS = {
    LinkState.CONNECTING: "-connecting",
    LinkState.WAITING: "-connecting",
    LinkState.CONNECTED: "-connected",
    LinkState.NO_RESPONSE: "-no-response",
    LinkState.DISCONNECTED: "-disconnected",
    LinkState.FAULT: "-fault",
}
_CONTROL_CLASS = {
    Control.UNKNOWN: "-unknown",
    Control.AUTOPILOT: "-autopilot",
    Control.SAFETY_PILOT: "-safety-pilot",
}
_ARM_CLASS = {ArmState.DISARMED: "-disarmed", ArmState.ARMED: "-armed"}


def _one_line(text: str, width: int) -> bool:
    """`text` takes exactly one line of a Static `width` cells wide (0: not laid out yet)."""
    return width > 0 and bool(text) and "\n" not in text and cell_len(text) <= width


class Badge(Static):
    """A word in a coloured box; the word alone carries the meaning (NO_COLOR, 16 colours)."""

    DEFAULT_CSS = """
    Badge {
        &.-connected     { background: $success; color: $background; }
        &.-connecting    { background: $primary; color: $text; }
        &.-no-response   { background: $warning; color: $background; }
        &.-disconnected  { background: $error;   color: $text; }
        &.-fault         { background: $error;   color: $text; text-style: bold; }
        &.-unknown       { background: $panel;   color: $foreground; }
        &.-autopilot     { background: $success; color: $background; }
        &.-safety-pilot  { background: $warning; color: $background; }
        &.-disarmed      { background: $panel;   color: $foreground; }
        &.-armed         { background: $error;   color: $text; }
    }
    """

    def __init__(self, *, id: str) -> None:
        super().__init__("", markup=False, id=id)
        self._shown: tuple[str, str] | None = None
        self._held = False

    def hold_width(self, words: Iterable[str]) -> None:
        """As wide as the widest of `words` from now on, the word centred: a new word then
        repaints the badge and lays nothing out (nothing beside it moves)."""
        self._held = True
        self.styles.width = max(len(word) for word in words) + 2
        self.styles.text_align = "center"

    def show(self, text: str, state_class: str) -> None:
        if self._shown == (text, state_class):
            return
        old, self._shown = self._shown, (text, state_class)
        # One restyle for the class that goes and the one that comes (none if they are
        # the same), and a layout only when the width changes: `update` lays the whole
        # screen out again unless told the size stays.
        classes = {state_class: True}
        if old is not None and old[1] != state_class:
            classes[old[1]] = False
        self.update_classes(classes)
        resized = old is None or len(old[0]) != len(text)
        self.update(f" {text} ", layout=resized and not self._held)


class ModeBar(Vertical):
    """Two lines: badges (EMULATOR, link, control, arming) and the port; then why or when."""

    def __init__(
        self,
        snapshot: Snapshot,
        *,
        emulator: bool,
        port_label: str,
        aliases: tuple[tuple[str, str], ...] = (),
    ) -> None:
        super().__init__(id="mode")
        self._aliases = aliases
        self._emulator = emulator
        self._port_label = port_label
        self._port_text: str | None = None
        self._detail: tuple[str, str] | None = None
        self._warning: str | None = None
        self._emulator_badge = Static(" EMULATOR ", id="emulator-badge", markup=False)
        self._emulator_badge.display = emulator
        self._link = Badge(id="link-badge")
        self._control = Badge(id="control-badge")
        self._arm = Badge(id="arm-badge")
        self._port = Static("", id="port", markup=False)
        self._detail_line = Static("", id="mode-detail", markup=False)
        self._snapshot = snapshot
        self.lost_hint = " (o: pick a port)"
        """Said after a lost link's state (a replay, which cannot pick one, says nothing)."""
        self.show(snapshot)

    def compose(self) -> ComposeResult:
        with Horizontal(id="badges"):
            yield self._emulator_badge
            yield self._link
            yield self._control
            yield self._arm
            yield self._port
        yield self._detail_line

    def hold_badge_widths(self) -> None:
        """Each badge as wide as its widest word (a replay: a seek goes between moments whose
        words differ, CONNECTED and DISCONNECTED, and a badge that changes width lays the
        whole screen out, then again for the sizes that layout changed)."""
        for badge, words in (
            (self._link, LinkState),
            (self._control, Control),
            (self._arm, ArmState),
        ):
            badge.hold_width(word.value for word in words)

    def set_port(
        self, label: str, *, emulator: bool, aliases: tuple[tuple[str, str], ...] = ()
    ) -> None:
        """After the user picked another port."""
        self._port_label = label
        self._aliases = aliases
        self._port_text = None
        self._emulator_badge.display = emulator

    def on_resize(self, event: events.Resize) -> None:
        # The timeline shows as many changes as fit. After the refresh: a change of
        # height made in this layout pass would not be laid out (textual 8.2.8). The
        # snapshot is the latest at that time, not this one: a state shown meanwhile
        # (CONNECTED just after startup) must not be overwritten by an older one.
        self.call_after_refresh(lambda: self.show(self._snapshot))

    def warn(self, text: str | None) -> None:
        """A warning the operator must act on (the dead-man's countdown) in place of the
        second line, until called with None."""
        if text != self._warning:
            self._warning = text
            self.show(self._snapshot)

    def show(self, snapshot: Snapshot) -> None:
        """Mirror link, control and arming; repaints only the parts that changed."""
        self._snapshot = snapshot
        self._link.show(snapshot.link.value, _LINK_CLASS[snapshot.link])
        control = control_word(snapshot)
        self._control.show(control.value, _CONTROL_CLASS[control])
        self._arm.show(snapshot.arm.value, _ARM_CLASS[snapshot.arm])
        port_text = f"{self._port_label} @ {snapshot.baud} baud"
        if port_text != self._port_text:
            self._port_text = port_text
            self._port.update(port_text)
        trouble = snapshot.link is not LinkState.CONNECTED and bool(snapshot.link_detail)
        trouble = trouble or (snapshot.failsafe_owed and snapshot.link is not LinkState.FAULT)
        if self._warning is not None:
            detail = (self._warning, "-warning")
        else:
            text = shorten(self._detail_text(snapshot), self._aliases)
            detail = (text, "-trouble" if trouble else "")
        if detail != self._detail:
            old, self._detail = self._detail, detail
            line = self._detail_line
            # Its height is its text's (one line or two): laid out again only if that may
            # change, not for every new word on one line (a replay's seek, the timeline).
            width = line.size.width
            same = old is not None and _one_line(old[0], width) and _one_line(detail[0], width)
            line.update(detail[0], layout=not same)
            line.update_classes(
                {"-trouble": detail[1] == "-trouble", "-warning": detail[1] == "-warning"}
            )

    def _detail_text(self, snapshot: Snapshot) -> str:
        if snapshot.link is LinkState.FAULT:
            # What went on the wire and what to do: nothing more will be sent by this console.
            return f"FAULT: {snapshot.link_detail}; restart the console"
        link = ""
        if snapshot.link is LinkState.WAITING:
            link = WAITING_BAR  # what it waits for, and why, on one line at 80 columns
        elif snapshot.link is not LinkState.CONNECTED and snapshot.link_detail:
            lost = snapshot.link in (LinkState.DISCONNECTED, LinkState.NO_RESPONSE)
            # The hint first: a long reason may be cut at the second line.
            hint = self.lost_hint if lost else ""
            link = f"{snapshot.link.value}{hint}: {snapshot.link_detail}"
        debt = debt_text(snapshot)
        if debt:
            # Until the board echoes it: the board may still hold a command the console
            # no longer stands behind (the throttle). Before the link's words.
            return f"{debt}; {link}" if link else debt
        if link:
            return link
        return last_seen_text(snapshot) or timeline_text(snapshot.control_timeline, self.size.width)
