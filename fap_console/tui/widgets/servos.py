"""ServoPane: the four servo sliders, which one is selected, and whether they are locked."""

from __future__ import annotations

from typing import ClassVar

from textual.app import ComposeResult
from textual.binding import Binding, BindingType
from textual.containers import Vertical

from ...state import ArmState, Control, ServoView, Snapshot
from .slider import LEGEND, ServoSlider


class ServoPane(Vertical):
    """Four ServoSliders; `1`-`4` or up/down select one, `=` asks for an exact value."""

    # Priority: resolved in the app's loop in the order typed, before the next key is
    # dispatched. A plain binding runs only once its key has bubbled back from the
    # slider, after keys typed behind it were dispatched: `1` then `right` moved the old
    # servo, and `=99` Enter in one burst lost `99` and the Enter to the main screen.
    BINDINGS: ClassVar[list[BindingType]] = [
        Binding("up", "select(-1)", "Previous servo", show=False, priority=True),
        Binding("down", "select(1)", "Next servo", show=False, priority=True),
        Binding("1", "pick(1)", "Servo 1", show=False, priority=True),
        Binding("2", "pick(2)", "Servo 2", show=False, priority=True),
        Binding("3", "pick(3)", "Servo 3", show=False, priority=True),
        Binding("4", "pick(4)", "Servo 4", show=False, priority=True),
        Binding("equals_sign", "app.exact_value", "Exact value", show=False, priority=True),
    ]
    """
    | Key(s) | Description |
    | :- | :- |
    | 1-4 | Select that servo. |
    | up / down | Select the previous / next servo. |
    | = | Type an exact value (or angle) for the selected servo. |
    """

    DEFAULT_CSS = """
    ServoPane { height: auto; }
    """

    def __init__(self, snapshot: Snapshot, *, arms: bool = True, id: str | None = None) -> None:
        """`arms` False: a view that drives nothing (the replay) names no key to arm."""
        super().__init__(id=id)
        self._arms = arms
        self._title: str | None = None
        self._guarded: frozenset[int] = frozenset()
        """Servos held LOCKED even while armed (the motors, until unlocked)."""
        self._hint = ""
        self._snapshot = snapshot
        self._sliders = [
            ServoSlider(number, servo.name, servo.range, id=f"servo-{number}")
            for number, servo in enumerate(snapshot.servos, start=1)
        ]
        self.show(snapshot)
        self.show_readback(snapshot)

    def compose(self) -> ComposeResult:
        yield from self._sliders

    @property
    def sliders(self) -> list[ServoSlider]:
        return list(self._sliders)

    @property
    def selected(self) -> ServoSlider:
        """The slider the keys act on (the focused one, else servo 1)."""
        focused = self.screen.focused
        if isinstance(focused, ServoSlider) and focused.parent is self:
            return focused
        return self.sliders[0]

    def _select(self, slider: ServoSlider) -> None:
        # Focus at once, not via focus()'s call_later: keys typed ahead ("down pgup")
        # must reach the servo they were aimed at.
        self.screen.set_focus(slider)

    def action_select(self, delta: int) -> None:
        sliders = self.sliders
        self._select(sliders[(sliders.index(self.selected) + delta) % len(sliders)])

    def action_pick(self, number: int) -> None:
        self._select(self.sliders[number - 1])

    def guard(self, servos: frozenset[int], hint: str) -> None:
        """Hold `servos` LOCKED while armed, their tracks saying `hint` (the throttle's lock)."""
        self._guarded, self._hint = servos, hint
        self.show(self._snapshot)

    def show(self, snapshot: Snapshot) -> None:
        """Mirror the client's state; sets only what changed."""
        self._snapshot = snapshot
        armed = snapshot.arm is ArmState.ARMED
        for slider, servo in zip(self.sliders, snapshot.servos, strict=True):
            held = armed and slider.number in self._guarded
            locked = not armed or held
            if slider.locked != locked:
                slider.locked = locked
            hint = self._hint if held else ""
            if slider.lock_hint != hint:
                slider.lock_hint = hint
            if slider.value != servo.commanded and not slider.moving:
                slider.value = servo.commanded
            if slider.acknowledged != servo.acknowledged:
                slider.acknowledged = servo.acknowledged
            _mark_old(slider, snapshot, servo)
        if not armed:
            title = "Servos: LOCKED while DISARMED" + (" (a arms)" if self._arms else "")
        elif snapshot.control is Control.SAFETY_PILOT:
            title = "Servos: ARMED, SAFETY PILOT has control"
        elif self._guarded:
            title = "Servos: ARMED, throttle LOCKED"
        else:
            title = "Servos: ARMED"
        if title != self._title:
            self._title = title
            # The legend rides on the title: the pane has no bottom border to put it on,
            # and 80x24 has no row to spare.
            self.border_title = f"{title}  {LEGEND}"

    def show_readback(self, snapshot: Snapshot) -> None:
        """Move the board's read-back marks (the app calls this at the read-back rate)."""
        for slider, servo in zip(self.sliders, snapshot.servos, strict=True):
            if slider.readback != servo.readback:
                slider.readback = servo.readback
            _mark_old(slider, snapshot, servo)  # news too as the others' values come in


def _mark_old(slider: ServoSlider, snapshot: Snapshot, servo: ServoView) -> None:
    """The slider's read-back mark is old when every read-back is (the link lost) or this
    servo's alone is (its reads fail while the others' come in)."""
    stale = snapshot.readback_stale or servo.readback_old
    if slider.readback_stale != stale:
        slider.readback_stale = stale
