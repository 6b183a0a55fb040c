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

from .core import ClientCore
from .facade import REQUEST_GRACE, BoardClient, Record
from .faults import CLOSE_FAILSAFE_WAIT, FAULT_LOCK_WAIT
from .matching import GUARD_TURNAROUND, REPLY_MARGIN, parse_raw
from .safety import NEVER_READ, NO_RESPONSE_AFTER, ReadMark, SafetyTable
from .view import ClientView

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
