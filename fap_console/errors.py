"""Errors the console raises to its callers; `str(e)` is one line that says what to do.

Bad bytes from the board never raise (they are counted and reported as events);
these are for callers: a port that cannot be opened, a link that is down, a
request that got no answer or a wrong one.
"""

from __future__ import annotations

from enum import StrEnum


class FapError(Exception):
    """Base of every console error; the CLI prints `str(e)` and exits 1."""


class PortError(FapError):
    """The port cannot be opened: no such port, permission denied, busy, bad URL."""


class LossKind(StrEnum):
    """Why a link is down, as a value (no layer reads another's wording)."""

    LOST = "lost"
    """The open port was lost (unplugged, EOF, EIO): the link words it itself."""
    OPEN_FAILED = "open failed"
    CLOSED = "closed"
    """The client was closed, not started, or stopped the link."""
    FAULT = "fault"
    """An internal error stopped the client."""


class LinkDown(FapError):
    """The link to the board is down (unplugged, closed, not started); `kind` says which."""

    def __init__(self, message: str, kind: LossKind = LossKind.CLOSED) -> None:
        super().__init__(message)
        self.kind = kind


class RequestTimeout(FapError):
    """The board (or a state the caller waited for) did not answer in time."""


class CorruptReply(RequestTimeout):
    """The board answered in time, but with bytes that made no valid frame (a bad checksum).

    A RequestTimeout, so callers that treat "no valid answer" alike need no change.
    """


class NotSent(FapError):
    """A queued request was withdrawn before it reached the wire (nothing was sent)."""


class EchoMismatch(FapError):
    """The board echoed something other than what was sent."""

    def __init__(self, message: str, sent: object, received: object) -> None:
        super().__init__(message)
        self.sent = sent
        self.received = received


class CaptureError(FapError):
    """A capture file cannot be written, or a line of one cannot be read."""


class InternalFault(Exception):
    """An internal error ended the link thread (FAULT); `str(e)` is the one line naming
    the crash file. Not a FapError: no command may take it for a board or link failure;
    the CLI exits 70 with it."""
