"""Every sentence the board client says: problems, arm and link reasons, failsafe outcomes.

The rules (matching, safety, control, writes) decide; this module words it. Nothing
here decides anything, and no other layer reads these words back (reasons between
layers are typed: `Corruption`, `errors.LinkDown.kind`).
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum

from ..events import Subject
from ..protocol import SERVO_COUNT, Command, Reply, Request, frame_length
from ..protocol.words import frame_hex, reply_text, request_words
from ..state import (
    Corrupted,
    Echoed,
    ErrorKind,
    Garble,
    LinkState,
    Outcome,
    Refused,
    Silence,
    Unanswered,
)

_SUBJECTS = {
    Subject.ARMING: "arming: failsafe",
    Subject.STOP: "STOP: failsafe",
    Subject.DISARM: "disarmed: failsafe",
    Subject.LINK_BACK: "link back: failsafe sent,",
    Subject.AGAIN: "failsafe sent again,",
}
"""How a failsafe round's outcome line starts (closing names the port: `subject`)."""

STOP_REASON = "STOP: sending failsafe values"
ARMED = "armed: sending failsafe values first"
DISARMED_BY_USER = "disarmed by user: sending failsafe values"
LINK_LOST = "link lost"
LINK_LOST_ARMED = "link lost while ARMED: the failsafe goes out first when the link is back"
NO_RESPONSE_ARMED = (
    "NO RESPONSE while ARMED: the board does not answer; "
    "the failsafe goes out first when it answers again"
)
OWED = (
    "the board may still hold the last commands: sending the failsafe values before anything else"
)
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


def stale_probe(frame: Request | None, while_owed: bool = False) -> str:
    when = (
        "the board's values were read while a failsafe was still owed"
        if while_owed
        else "a failsafe went out since the board's values were read"
    )
    return f"{what(frame)} not sent: {when}, so it could move a servo"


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


_GARBLES = {
    Garble.CHECKSUM: "checksum (0xFD)",
    Garble.GENERAL: "general error (0xFF)",
    Garble.UNKNOWN_CODE: "an unknown error code",
    Garble.WRONG_ECHO: "a wrong echo",
    Garble.CORRUPT_REPLY: "a corrupted reply",
}
_SILENCES = {
    Silence.TIMEOUT: "no answer",
    Silence.LINK_LOST: "link lost before {} answered",
    Silence.CLOSED: "the port was closed before {} answered",
}
"""Why a frame was not confirmed, in a round's line ("{}": the servos it names)."""
_OWED_WHY = {
    Silence.TIMEOUT: "no answer",
    Silence.LINK_LOST: "link lost",
    Silence.CLOSED: "port closed",
}


def subject(which: Subject, port: str) -> str:
    if which is Subject.CLOSING:
        return f"failsafe sent to {port} before closing:"
    return _SUBJECTS[which]


def closing(port: str, armed: bool) -> str:
    """Why a closing client sends the failsafe: it was armed, or the failsafe is still owed."""
    if armed:
        return f"console closing: sending failsafe values to {port} first"
    return f"console closing: sending the failsafe still owed to {port} first"


def _why_not(outcome: Outcome) -> str:
    """Why a frame that was not refused is not confirmed, in a round's line."""
    if isinstance(outcome, Corrupted):
        return _GARBLES[outcome.why]
    if isinstance(outcome, Unanswered):
        return _SILENCES[outcome.why]
    return "not sent"


def owed_words(owed: tuple[tuple[int, Outcome], ...]) -> str:
    """The debt in one line, for the mode bar and stderr: "FAILSAFE OWED: servo 3 not
    confirmed (checksum (0xFD))"; empty when nothing is owed."""
    if not owed:
        return ""
    groups: dict[str, list[int]] = {}
    for i, outcome in owed:
        if isinstance(outcome, Refused):
            said = PILOT
        elif isinstance(outcome, Corrupted):
            said = f"not confirmed ({_GARBLES[outcome.why]})"
        elif isinstance(outcome, Unanswered):
            said = f"not confirmed ({_OWED_WHY[outcome.why]})"
        else:
            said = "not sent yet"
        groups.setdefault(said, []).append(i)
    return "FAILSAFE OWED: " + "; ".join(f"{servos(ix)} {said}" for said, ix in groups.items())


def owed_fields(owed: tuple[tuple[int, Outcome], ...]) -> dict[str, object]:
    """The debt as a final JSON object's `"failsafe"` value."""
    return {
        "owed": bool(owed),
        "servos": [i + 1 for i, _ in owed],
        "why": owed_words(owed),
    }


def failsafe_line(which: Subject, outcomes: tuple[tuple[int, Outcome], ...], port: str = "") -> str:
    """A failsafe round's outcome in one line: (servo index, outcome) for each of its frames."""
    head = subject(which, port)
    ok = [i for i, o in outcomes if isinstance(o, Echoed)]
    refused_ = [i for i, o in outcomes if isinstance(o, Refused)]
    whys: dict[str, list[int]] = {}
    for i, o in outcomes:
        if not isinstance(o, Echoed | Refused):
            whys.setdefault(_why_not(o), []).append(i)
    if len(ok) == len(outcomes):
        return f"{head} confirmed by the board"
    if not whys:
        if not ok and len(outcomes) == SERVO_COUNT:
            return f"{head} {PILOT}: the servos are where the safety pilot put them"
        return (
            f"{head} {PILOT} for {servos(refused_)}: "
            f"{'it is' if len(refused_) == 1 else 'they are'} where the safety pilot put them"
        )
    parts = [
        why.format(servos(indexes)) if "{}" in why else f"{why} for {servos(indexes)}"
        for why, indexes in whys.items()
    ]
    if refused_:
        parts.append(f"{PILOT} for {servos(refused_)}")
    return f"{head} NOT confirmed by the board ({'; '.join(parts)})"
