"""Moved: the client core is `fap_console.client.ClientCore` (kept for old imports)."""

from __future__ import annotations

from .client.core import ClientCore
from .client.matching import GUARD_TURNAROUND, REPLY_MARGIN, parse_raw
from .client.safety import NO_RESPONSE_AFTER

__all__ = ["GUARD_TURNAROUND", "NO_RESPONSE_AFTER", "REPLY_MARGIN", "ClientCore", "parse_raw"]
