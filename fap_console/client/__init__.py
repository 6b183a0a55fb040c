"""The board client: `BoardClient` (the facade any UI or script uses) over `ClientCore`.

`BoardClient` runs the sans-I/O `ClientCore` on the link thread (the only code
that touches the port), turns intents from any thread into wake-ups of that
thread, records every byte to the capture file, and offers blocking one-shot
requests for the command line. `ClientCore` owns its parts, each rule in one
home (see core.py): safety (the failsafe's table), matching, control, writes, the
scheduler, the boot wait; messages.py holds every sentence. `ClientView` is what a
view needs of a client.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from .core import ClientCore
from .matching import GUARD_TURNAROUND, REPLY_MARGIN, parse_raw
from .safety import NEVER_READ, NO_RESPONSE_AFTER, ReadMark, SafetyTable
from .view import ClientView

if TYPE_CHECKING:
    from .facade import REQUEST_GRACE, BoardClient, Record
    from .faults import CLOSE_FAILSAFE_WAIT, FAULT_LOCK_WAIT

_ON_FIRST_USE = {
    "BoardClient": "facade",
    "Record": "facade",
    "REQUEST_GRACE": "facade",
    "CLOSE_FAILSAFE_WAIT": "faults",
    "FAULT_LOCK_WAIT": "faults",
}
"""Names imported when first asked for: the facade brings the link thread,
`concurrent.futures` and `logging`, which a replay (the core alone, on captured bytes)
never uses, and its first screen waited for them (~20 ms of a 2-core machine's CPU)."""


def __getattr__(name: str) -> Any:
    module = _ON_FIRST_USE.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f".{module}", __name__), name)
    globals()[name] = value  # asked once: later uses are plain module attributes
    return value


__all__ = [
    "CLOSE_FAILSAFE_WAIT",
    "FAULT_LOCK_WAIT",
    "GUARD_TURNAROUND",
    "NEVER_READ",
    "NO_RESPONSE_AFTER",
    "REPLY_MARGIN",
    "REQUEST_GRACE",
    "ReadMark",
    "SafetyTable",
    "BoardClient",
    "ClientCore",
    "ClientView",
    "Record",
    "parse_raw",
]
