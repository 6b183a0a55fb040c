"""Which servo is a motor (the throttle), and which a self-centring stick: one rule for the
throttle's lock (on the console's first screen) and the preflight's stick steps.

Its own module so the console's start (the throttle's lock is built with the app) does not
import the preflight's stick analysis (statistics, its model) to ask it.
"""

from __future__ import annotations

from typing import Literal

Kind = Literal["centring", "motor"]

MOTOR_NAMES = ("throttle", "motor", "esc")


def kind_of(name: str, failsafe: int) -> Kind:
    """A motor when the console treats it as one (failsafe 0: --yes, [y/n], the LOCK), or
    when its name says so: a config that once took a wrong rest as the throttle's failsafe
    must not turn the throttle into a self-centring stick."""
    if failsafe == 0 or any(word in name.lower() for word in MOTOR_NAMES):
        return "motor"
    return "centring"
