"""Capture notes: what the bytes do not show (link, arming, console problems), for replay."""

from __future__ import annotations

from ..events import ArmChanged, ClientEvent, LinkChanged, Problem
from ..state import ErrorKind

NOTED = (ErrorKind.REFUSED, ErrorKind.CONSOLE, ErrorKind.INTERNAL)
"""Problems the capture's bytes cannot show, so the client notes them in it."""


def note_of(event: ClientEvent | None, port: str, baud: int) -> dict[str, object] | None:
    """The extra keys of the note `event` makes (a record with no bytes), or None."""
    if isinstance(event, LinkChanged):
        return {
            "note": "link",
            "state": event.state.value,
            "detail": event.detail,
            "port": port,
            "baud": baud,
        }
    if isinstance(event, ArmChanged):
        return {"note": "arm", "state": event.state.value, "reason": event.reason}
    if isinstance(event, Problem) and event.kind in NOTED:
        return {"note": "problem", "kind": event.kind.name, "message": event.message}
    return None
