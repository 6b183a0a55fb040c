"""Every sentence the board client says: problems, arm and link reasons, failsafe outcomes.

The rules (matching, safety, control, writes) decide; this module words it. Nothing
here decides anything, and no other layer reads these words back (reasons between
layers are typed: `Corruption`, `errors.LinkDown.kind`).
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum

from ..protocol import Command, Reply, Request, frame_length
from ..protocol.words import frame_hex, reply_text, request_words
from ..state import ErrorKind, LinkState

LINK_BACK = "link back: failsafe sent,"
"""How the outcome of the failsafe owed after a loss (or NO RESPONSE) starts."""

AGAIN = "failsafe sent again,"
"""... and of the one owed because a failsafe frame (a STOP's, say) got no answer."""

STOP_SUBJECT = "STOP: failsafe"
STOP_REASON = "STOP: sending failsafe values"
ARMED = "armed: sending failsafe values first"
ARMING_SUBJECT = "arming: failsafe"
DISARMED_BY_USER = "disarmed by user"
LINK_LOST = "link lost"
LINK_LOST_ARMED = "link lost while ARMED: the failsafe goes out first when the link is back"
NO_RESPONSE_ARMED = (
    "NO RESPONSE while ARMED: the board does not answer; "
    "the failsafe goes out first when it answers again"
)
OWED = (
    "the board may still hold the last commands: sending the failsafe values before anything else"
)
LOST_BEFORE = "link lost before {} answered"
"""What a failsafe outcome says about frames a lost link ended ("{}": their servos)."""
CLOSED_BEFORE = "the port was closed before {} answered"
PILOT = "refused by the safety pilot (0xFE)"
LOST_REPLY = "its reply was lost (the board answered a later request)"
SKIPPED_SHOWN = 16
"""Skipped bytes quoted in a corrupted-reply message."""


def what(frame: Request | None, data: bytes = b"") -> str:
    """A request as the user reads it in a message; raw bytes when it is no single request."""
    return request_words(frame) if frame is not None else f"raw bytes {frame_hex(data)}"


def servos(indexes: list[int]) -> str:
    return "servo " + ", ".join(str(i + 1) for i in sorted(indexes))


def cannot_arm(link: LinkState) -> str:
    return f"cannot arm: link is {link}"


def no_failsafe_sent(action: str, link: LinkState) -> str:
    """STOP (or a close) with the link down: `action` is the subject's name ("STOP")."""
    return f"{action}: link is {link}, no failsafe sent"


def not_sent_disarmed(servo: int, value: int) -> str:
    return f"servo {servo} = {value} not sent: console is DISARMED"


def no_response(timeouts: int) -> str:
    return f"the board does not answer ({timeouts} timeouts in a row)"


def link_down_error(detail: str, from_link: bool) -> str:
    """A LinkDown's words: the link words its own loss ("board disconnected: PORT (why)")."""
    return detail if from_link else f"link is down: {detail}"


class CorruptionKind(Enum):
    """What came instead of a reply: a frame with a bad checksum, or bytes making no frame."""

    BAD_CHECKSUM = "bad checksum"
    NO_FRAME = "no frame"


@dataclass(frozen=True)
class Corruption:
    """The bytes that came instead of a reply, classified once."""

    kind: CorruptionKind
    skipped: int
    head: bytes

    @classmethod
    def of(cls, head: bytes, skipped: int) -> Corruption:
        for i, b in enumerate(head):
            if (b <= Command.FAST_READ or b == Command.ERROR) and len(head) - i >= frame_length(b):
                return cls(CorruptionKind.BAD_CHECKSUM, skipped, head)
        return cls(CorruptionKind.NO_FRAME, skipped, head)

    @property
    def shown(self) -> str:
        return self.head.hex(" ") + (" ..." if self.skipped > len(self.head) else "")

    def why(self) -> str:
        """In the error a caller gets."""
        if self.kind is CorruptionKind.BAD_CHECKSUM:
            return f"the reply had a bad checksum ({self.shown})"
        n = self.skipped
        return f"{n} byte{'s' if n != 1 else ''} came but made no frame ({self.shown})"

    def problem(self, asked: str) -> str:
        """The one-line Problem (names its kind, so a log adds nothing)."""
        if self.kind is CorruptionKind.BAD_CHECKSUM:
            return f"{ErrorKind.CORRUPT_REPLY.value} to {asked} ({self.shown})"
        n = self.skipped
        many = "s" if n != 1 else ""
        return f"no valid reply to {asked}: {n} byte{many} made no frame ({self.shown})"


def skipped(data: bytes) -> str:
    return f"skipped {len(data)} bytes: {data.hex(' ')}"


def unmatched(reply: Reply, oldest: str | None) -> str:
    if oldest is None:
        return f"got {reply_text(reply)}, which matches no request"
    return f"got {reply_text(reply)}, which does not answer {oldest}"


def late(reply: Reply, lateness: float | None) -> str:
    after = f" {lateness * 1000:.0f} ms after a timeout" if lateness is not None else ""
    return f"got {reply_text(reply)}{after}: a late reply, not taken as an answer"


def board_error(label: str, asked: str) -> str:
    return f"board answered {label} to {asked}"


def refused(whose: str, asked: str) -> str:
    return f"board refused {whose}{asked}: safety pilot has control (0xFE)"


def failsafe_line(subject: str, outcomes: dict[int, str]) -> str:
    """A failsafe batch's outcome in one line: servo index -> "ok", "refused" or why not."""
    ok = [i for i, o in outcomes.items() if o == "ok"]
    refused_ = [i for i, o in outcomes.items() if o == "refused"]
    whys: dict[str, list[int]] = {}
    for i, o in sorted(outcomes.items()):
        if o not in ("ok", "refused"):
            whys.setdefault(o, []).append(i)
    if len(ok) == len(outcomes):
        return f"{subject} confirmed by the board"
    if not whys:
        if not ok:
            return f"{subject} {PILOT}: the servos are where the safety pilot put them"
        return (
            f"{subject} {PILOT} for {servos(refused_)}: "
            f"{'it is' if len(refused_) == 1 else 'they are'} where the safety pilot put them"
        )
    parts = [
        why.format(servos(indexes)) if "{}" in why else f"{why} for {servos(indexes)}"
        for why, indexes in whys.items()
    ]
    if refused_:
        parts.append(f"{PILOT} for {servos(refused_)}")
    return f"{subject} NOT confirmed by the board ({'; '.join(parts)})"
