"""ThrottleLock: once armed, a motor still needs its own yes before a key can move it.

A motor is a servo whose failsafe is 0, or one named as a motor (throttle, motor,
esc): the same servos the headless commands guard with `--yes` and the pre-flight
with its own [y/n]. Arming does not unlock them; `u` and a `y` do, once per arming.
STOP, disarming and anything else that leaves the console DISARMED lock them again.
This is the console's gate on what it asks the client: a locked motor's moves never
reach the client at all.
"""

from __future__ import annotations

from ..config import ConsoleConfig
from ..motors import kind_of
from ..state import ArmState

UNLOCK_KEY = "u"


class ThrottleLock:
    """Which servos are motors, and whether this arming has unlocked them."""

    def __init__(self, config: ConsoleConfig, *, enabled: bool = True) -> None:
        """`enabled` False: no motor is held (a view that drives nothing: the replay)."""
        self.motors: tuple[int, ...] = tuple(
            n
            for n, servo in enumerate(config.servos, start=1)
            if enabled and kind_of(servo.name, servo.failsafe) == "motor"
        )
        self.names = tuple(config.servos[n - 1].name for n in self.motors)
        self.unlocked = False

    def holds(self, servo: int) -> bool:
        """True while a key may not move `servo` even armed (it is a locked motor)."""
        return servo in self.motors and not self.unlocked

    @property
    def guarded(self) -> frozenset[int]:
        """The servos held now."""
        return frozenset(self.motors) if not self.unlocked else frozenset()

    @property
    def hint(self) -> str:
        """What the track of a held motor says: `u unlocks the throttle`."""
        return f"{UNLOCK_KEY} unlocks the {' and '.join(self.names)}" if self.names else ""

    def can_unlock(self, arm: ArmState) -> bool:
        return arm is ArmState.ARMED and bool(self.motors) and not self.unlocked

    def unlock(self) -> None:
        self.unlocked = True

    def lock(self) -> bool:
        """Hold the motors again; True if they were unlocked."""
        was, self.unlocked = self.unlocked, False
        return was

    def observe(self, arm: ArmState) -> bool:
        """The client's arm state: anything but ARMED locks again. True if that changed it."""
        return arm is not ArmState.ARMED and self.lock()
