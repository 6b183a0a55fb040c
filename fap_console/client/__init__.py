"""The board client: `BoardClient` (the facade any UI or script uses) over `ClientCore`.

`BoardClient` runs the sans-I/O `ClientCore` on the link thread (the only code
that touches the port), turns intents from any thread into wake-ups of that
thread, records every byte to the capture file, and offers blocking one-shot
requests for the command line. Each rule has one home (see core.py):
safety (the failsafe's table), matching, control, writes, messages.
"""

from __future__ import annotations

from .core import ClientCore
from .facade import BoardClient, Record
from .faults import CLOSE_FAILSAFE_WAIT, FAULT_LOCK_WAIT
from .matching import GUARD_TURNAROUND, REPLY_MARGIN, parse_raw
from .process import install_signal_handlers
from .requests import REQUEST_GRACE
from .safety import NO_RESPONSE_AFTER, SafetyTable
from .view import ClientView

__all__ = [
    "CLOSE_FAILSAFE_WAIT",
    "FAULT_LOCK_WAIT",
    "GUARD_TURNAROUND",
    "NO_RESPONSE_AFTER",
    "REPLY_MARGIN",
    "REQUEST_GRACE",
    "SafetyTable",
    "BoardClient",
    "ClientCore",
    "ClientView",
    "Record",
    "install_signal_handlers",
    "parse_raw",
]
