"""The check's reads and harmless probes on a BoardClient: who has control, and the sticks.

A probe re-sends a value the board holds (read in AUTO, or echoed since), so in
AUTO it moves nothing and in MANUAL the board refuses it (0xFE): the only
servo commands the switch and stick steps send. A failsafe after the read (the
console's STOP while a step probes), or one still owed while it read, changes what the
board holds: the client then refuses the probe (NotSent) instead of sending a value that
would move the servo. So the read waits for an owed failsafe to be paid first.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

from ..client import NEVER_READ
from ..errors import EchoMismatch, LinkDown, RequestTimeout
from ..protocol import (
    SERVO_COUNT,
    ErrorCode,
    ErrorReply,
    FastRead,
    FastReadReply,
    ReadIn,
    ReadInReply,
    SetServo,
)

AUTO, MANUAL = "AUTO", "MANUAL"
REQUEST_TIMEOUT = 0.5
PAID_WAIT = 1.0
"""Seconds a read for a probe waits for an owed failsafe to be paid (a round takes 25 ms
at 9600 baud; one refused goes again every half second)."""


class NoAnswer(Exception):
    """The board did not answer a read or probe: the message says which."""


class Hands:
    """Reads and probes for the steps; `held` is what the board was last seen to hold."""

    def __init__(
        self,
        client: Any,
        clock: Callable[[], float] = time.monotonic,
        check: Callable[[], None] = lambda: None,
    ) -> None:
        self.client = client
        self.clock = clock
        self.check = check
        """Raises when the run is stopped (the TUI's STOP); called in every wait."""
        self.held: list[int | None] = [None] * SERVO_COUNT
        self.read_at = NEVER_READ
        """The client's `read_mark` when `held` was read: a failsafe since then (a STOP
        the check did not see yet), or one owed then, changed what the board holds, and a
        probe with `held` would move a servo, so the client does not send it."""

    def _ask(
        self, frame: Any, expect: frozenset[ErrorCode] = frozenset(), probe: bool = False
    ) -> Any:
        self.check()
        try:
            return self.client.request(
                frame,
                timeout=REQUEST_TIMEOUT,
                expect=expect,
                read_at=self.read_at if probe else None,
            )
        except RequestTimeout:
            raise NoAnswer(f"no answer to {type(frame).__name__} (timeout)") from None
        except LinkDown as e:
            raise NoAnswer(str(e)) from None

    def read_all(self) -> tuple[int, ...]:
        """The four read-backs: 0x06 for servos 1-3, 0x04 for servo 4."""
        fast = self._ask(FastRead())
        last = self._ask(ReadIn(SERVO_COUNT - 1))
        if not isinstance(fast, FastReadReply) or not isinstance(last, ReadInReply):
            raise NoAnswer(f"read answered with {fast!r}, {last!r}")
        return (*fast.values, last.value)

    def probe(self, servo: int = 1) -> str | None:
        """AUTO (echoed), MANUAL (0xFE), or None when no held value is known to re-send."""
        value = self.held[servo - 1]
        if value is None:
            return None
        try:
            # 0xFE is how a probe finds MANUAL: an answer it asks for, not a board error.
            reply = self._ask(
                SetServo(servo, value), frozenset({ErrorCode.SAFETY_PILOT}), probe=True
            )
        except EchoMismatch:
            return AUTO  # accepted, if wrongly echoed: the servos step says so
        if reply == ErrorReply(ErrorCode.SAFETY_PILOT):
            return MANUAL
        if isinstance(reply, ErrorReply):
            raise NoAnswer(f"the board answered {reply.label} to a probe")
        return AUTO

    def learn_held(self) -> str:
        """Read what the board holds and probe with it: AUTO (held known) or MANUAL."""
        self._wait_for_the_failsafe()
        self.read_at = self.client.read_mark  # before the read: a failsafe during it counts
        values = self.read_all()
        self.held[0] = values[0]
        mode = self.probe(1)
        if mode == AUTO:
            self.held = list(values)
        else:
            self.held = [None] * SERVO_COUNT
        return mode or MANUAL

    def _wait_for_the_failsafe(self) -> None:
        """Until the failsafe owed (a disarm just before, a reconnect) is paid, or PAID_WAIT:
        values read before it lands are the ones it replaces."""
        deadline = self.clock() + PAID_WAIT
        while self.client.snapshot().failsafe_owed and self.clock() < deadline:
            self.check()
            try:
                self.client.wait_for(lambda s: not s.failsafe_owed, 0.05)
            except RequestTimeout:
                continue

    def refusals(self) -> int:
        """Probe every servo with its held value: how many the board refused."""
        return sum(self.probe(n) == MANUAL for n in range(1, SERVO_COUNT + 1))
