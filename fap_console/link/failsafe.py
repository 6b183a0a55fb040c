"""The minimal-path failsafe: what the link thread writes after an internal error (FAULT).

When something the link thread runs raises what no link loss explains (a bug
in the core, the decoder, the capture, a callback), the link writes the bytes
of `failsafe_frames` straight to the port: computed once from the config when
the client is built, they need no decoder, scheduler or core, any of which may
be what broke. What it did is a `FaultReport`; the client keeps it and shows
FAULT (client/faults.py).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from ..config import ConsoleConfig
from ..protocol import SetServo
from .crash import crash_line

SENT = "failsafe sent (not confirmed)"
NOT_OPEN = "nothing sent: the port was not open"


def failsafe_frames(config: ConsoleConfig) -> bytes:
    """The four failsafe commands (servos 1-4) as the bytes that go on the wire."""
    return b"".join(SetServo(i + 1, v).encode() for i, v in enumerate(config.failsafe))


def write_failed(error: BaseException) -> str:
    return f"failsafe NOT sent (the write failed: {str(error) or type(error).__name__})"


@dataclass(frozen=True)
class FaultReport:
    """What the link thread did after an internal error."""

    error: BaseException
    wire: str
    """What went on the wire, in words: SENT, NOT_OPEN or `write_failed(...)`."""
    crash_path: Path | None
    where: str = "link thread"
    sent: bool = False
    """The failsafe's bytes were written (not confirmed: nothing is read back)."""

    @property
    def detail(self) -> str:
        """The link detail the mode bar shows after `FAULT: `."""
        return f"internal error, {self.wire}"

    @property
    def line(self) -> str:
        """One line: what happened, what went on the wire, where the traceback is."""
        return crash_line(self.where, self.crash_path, self.wire)
