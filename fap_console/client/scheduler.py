"""The link budget: what goes on the sending wire next, highest priority first.

Priorities: STOP/failsafe frames, then explicit one-shot requests (the CLI's,
in order), then servo writes (latest value wins: at most one queued write per
servo, its value read at send time), then read-back polls. Probes are the
lowest and decided by the client core, which asks only when this is empty.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from enum import StrEnum

from ..protocol import ErrorCode, FastRead, FastWrite, ReadIn, Reply, Request, SetServo

FAST = 0
"""Write-slot key for a 0x05 frame carrying servos 1-3."""


class Origin(StrEnum):
    """Why a frame is on the wire."""

    FAILSAFE = "failsafe"
    EXPLICIT = "explicit"
    WRITE = "write"
    POLL = "poll"
    PROBE = "probe"
    SYNC = "sync"
    """A read sent after a timeout, before the next read, to prove no late reply is left."""
    BOOT = "boot"
    """The boot wait's read after the port opened (boot.py)."""


Done = Callable[[Reply | None, BaseException | None], None]
"""Called once with the reply (ErrorReply included) or the error that ended a request."""


@dataclass(eq=False)
class Outgoing:
    """One frame to send, and whom to tell when it is answered."""

    origin: Origin
    frame: Request | None
    """The request, or None for raw bytes that are no valid request (any reply answers)."""
    data: bytes
    done: Done | None = None
    timeout: float | None = None
    """Seconds to wait for the reply, from when it is sent; None = derived from the baud."""
    expect: frozenset[ErrorCode] = frozenset()
    """Error answers this request is sent to get (a deliberate bad frame's 0xFD, a mode
    probe's 0xFE in MANUAL): counted apart from the board's errors."""


class Scheduler:
    """Queues by priority; nothing here sends, times or reads a clock."""

    def __init__(self) -> None:
        self.failsafe: deque[Outgoing] = deque()
        self.explicit: deque[Outgoing] = deque()
        self.polls: deque[Outgoing] = deque()
        self._writes: dict[int, None] = {}  # insertion-ordered set of slot keys

    # -- servo writes (latest value wins) -----------------------------------------
    def queue_write(self, key: int) -> None:
        """Mark servo `key` (1-4, or FAST) as having a newer value to send."""
        self._writes.setdefault(key, None)

    def unqueue_write(self, key: int) -> None:
        self._writes.pop(key, None)

    def drop_writes(self) -> None:
        self._writes.clear()

    @property
    def writes(self) -> tuple[int, ...]:
        return tuple(self._writes)

    # -- queues (changed only through these) ------------------------------------------
    @property
    def has_failsafe(self) -> bool:
        return bool(self.failsafe)

    @property
    def has_polls(self) -> bool:
        return bool(self.polls)

    def replace_failsafe(self, frames: list[Outgoing], keep_writes: bool = False) -> None:
        """A new failsafe round: it replaces any unsent one; no queued write goes after it
        unless `keep_writes` (the unpaid frames again: the latest values still wait)."""
        if not keep_writes:
            self._writes.clear()
        self.failsafe = deque(frames)

    def take_failsafe(self) -> Outgoing | None:
        return self.failsafe.popleft() if self.failsafe else None

    def take_failsafe_or_read(self) -> Outgoing | None:
        """While a failsafe is owed: its frames first, else a read-back poll, else the next
        explicit request if it is a read (reads move nothing); never a write. A read is
        taken only at the head of its queue: explicit requests keep their order."""
        if self.failsafe:
            return self.failsafe.popleft()
        if self.polls:
            return self.polls.popleft()
        if self.explicit and isinstance(self.explicit[0].frame, FastRead | ReadIn):
            return self.explicit.popleft()
        return None

    def add_explicit(self, out: Outgoing) -> None:
        self.explicit.append(out)

    def add_polls(self, outs: list[Outgoing]) -> None:
        self.polls.extend(outs)

    def clear_polls(self) -> None:
        self.polls.clear()

    def put_back(self, out: Outgoing) -> None:
        """`out` was taken but must wait (a sync goes first): it is next again in its queue."""
        (self.polls if out.origin is Origin.POLL else self.explicit).appendleft(out)

    def take_explicit_writes(self) -> list[Outgoing]:
        """Take the queued explicit writes (and raw bytes) out, in order; reads stay queued."""
        taken = [
            o for o in self.explicit if isinstance(o.frame, SetServo | FastWrite) or o.frame is None
        ]
        self.explicit = deque(o for o in self.explicit if not any(o is t for t in taken))
        return taken

    def take_all(self) -> list[Outgoing]:
        """Empty every queue; return the frames that were queued (failsafe, explicit, polls)."""
        taken = [*self.failsafe, *self.explicit, *self.polls]
        self.failsafe.clear()
        self.explicit.clear()
        self.polls.clear()
        self._writes.clear()
        return taken

    # -- the next frame -----------------------------------------------------------
    def next(self, build_write: Callable[[int], Outgoing | None] | None) -> Outgoing | None:
        """Take the highest-priority frame; `build_write` None means writes are held."""
        if self.failsafe:
            return self.failsafe.popleft()
        if self.explicit:
            return self.explicit.popleft()
        if build_write is not None:
            while self._writes:
                key = next(iter(self._writes))
                del self._writes[key]
                out = build_write(key)
                if out is not None:
                    return out
        if self.polls:
            return self.polls.popleft()
        return None

    def pending(self) -> int:
        return len(self.failsafe) + len(self.explicit) + len(self._writes) + len(self.polls)


def write_frame(key: int, commanded: list[int | None]) -> Request | None:
    """The frame for write slot `key` from the current commanded values."""
    if key == FAST:
        a, b, c = commanded[0], commanded[1], commanded[2]
        if a is None or b is None or c is None:
            return None
        return FastWrite((a, b, c))
    value = commanded[key - 1]
    return None if value is None else SetServo(key, value)
