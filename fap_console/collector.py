"""Python's cyclic garbage collector held off while the console starts, back once its screen is up.

Start-up makes about 100,000 objects that live as long as the process (modules, classes,
textual's styles, the widgets) and little garbage (some 8,000 objects in cycles, 1-2 MB).
Collecting as it went, the collector walked the ones that live on again and again: about
150 collections, 0.15 s of the replay's 1 s of CPU to its first screen on a 2-core machine.
`hold` stops it (the command line, first thing); `release` (the console once its first
frame is drawn, or the command line before a command that draws no screen) freezes what
start-up made, so no later collection walks it again (a full one took 0.11 s), its little
garbage kept, and collection goes on as before for everything made after.
"""

from __future__ import annotations

import gc

_held = False
"""True while `hold` stopped a collector that was running (so `release` owes it back)."""


def hold() -> None:
    """Collect nothing until `release` (a no-op if the collector is already off)."""
    global _held
    if gc.isenabled():
        gc.disable()
        _held = True


def release() -> None:
    """Freeze what exists and collect again, if `hold` stopped the collector (else nothing)."""
    global _held
    if _held:
        _held = False
        gc.freeze()
        gc.enable()


def settle() -> None:
    """Put what is alive now out of the collector's sight (a long-lived structure just
    built, such as a replay's index): later full collections no longer walk it."""
    gc.freeze()
