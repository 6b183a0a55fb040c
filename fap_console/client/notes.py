"""Capture notes: what the bytes do not show (link, arming, console problems), for replay."""

from __future__ import annotations

from ..events import ArmChanged, ClientEvent, LinkChanged, Problem
from ..state import ErrorKind

NOTED = (ErrorKind.REFUSED, ErrorKind.CONSOLE, ErrorKind.INTERNAL)
"""Problems the capture's bytes cannot show, so the client notes them in it."""

NOT_TROUBLE = (ErrorKind.REFUSED, ErrorKind.CONSOLE)
"""The console's own refusals and its own trouble: not the board's or the link's errors."""


def note_of(event: ClientEvent | None, port: str, baud: int) -> dict[str, object] | None:
    """The extra keys of the note `event` makes (a record with no bytes), or None."""
    if isinstance(event, LinkChanged):
        link: dict[str, object] = {"note": "link", "state": event.state.value}
        if event.loss is not None:
            link["loss"] = event.loss.value  # what a reader decides on (records.link_loss)
        return {**link, "detail": event.detail, "port": port, "baud": baud}
    if isinstance(event, ArmChanged):
        note: dict[str, object] = {
            "note": "arm",
            "state": event.state.value,
            "reason": event.reason,
        }
        if event.failsafe is not None:
            note["failsafe"] = event.failsafe.value
        if event.round is not None:
            note["round"] = event.round.name
        if event.confirmed is not None:
            note["confirmed"] = event.confirmed
            note["refused"] = [i + 1 for i in event.refused]  # servo numbers, as people say
        return note
    if isinstance(event, Problem) and event.kind in NOTED:
        return {"note": "problem", "kind": event.kind.name, "message": event.message}
    return None


def closing_counts(
    tx_frames: int, rx_frames: int, errors: dict[ErrorKind, int], closed_by_client: bool
) -> dict[str, object]:
    """The client's own counts for the capture's closing summary: frames each way, and
    errors by kind (the board's and the link's, not the console's refusals or its own
    trouble, and not the link closing because the client closed it)."""
    counted = {k.name: n for k, n in errors.items() if k not in NOT_TROUBLE}
    if closed_by_client and counted.get("DISCONNECT"):
        counted["DISCONNECT"] -= 1  # the clean close itself
        if not counted["DISCONNECT"]:
            del counted["DISCONNECT"]
    return {"frames": {"tx": tx_frames, "rx": rx_frames}, "errors": counted}
