"""The client's record of an internal error (FAULT) and the snapshot it shows then.

The link thread writes the failsafe by the minimal path (link/failsafe.py) and hands
over a `FaultReport`; the client (facade.py) keeps it in a `FaultState` and answers
with a snapshot built here, outside the core, so the screen says FAULT even when the
core itself cannot make a snapshot any more.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any

from ..config import ConsoleConfig
from ..link.failsafe import FaultReport
from ..state import (
    ArmState,
    Control,
    Counters,
    ErrorKind,
    LinkState,
    RoundTrip,
    ServoView,
    Snapshot,
)

PENDING = "sending the failsafe"
REFUSAL = "the console had an internal error (FAULT): restart it"
"""Why every intent is refused after a fault (the console cannot vouch for itself)."""

CLOSE_FAILSAFE_WAIT = 1.5
"""Seconds `close()` waits for the failsafe frames to be answered before closing anyway
(long enough for all four to go out one by one even if every echo times out)."""

FAULT_LOCK_WAIT = 1.0
"""Seconds the fault report waits for the client's lock; after that it goes on without it
(the failsafe is on the wire already: only the words are left)."""


def fault_snapshot(
    base: Snapshot | None,
    config: ConsoleConfig,
    port: str,
    detail: str,
    seq: int,
    sent: bool,
) -> Snapshot:
    """The client's state after a fault: FAULT, DISARMED, control unknown, nothing live.

    Built from the last good snapshot when there is one (its counters, port,
    capture path), else from the config alone. Servos show the failsafe values
    as commanded when they were sent (never as acknowledged: nothing was read).
    """
    servos = tuple(
        ServoView(
            name=cfg.name,
            range=cfg.range,
            failsafe=cfg.failsafe,
            commanded=cfg.failsafe if sent else (old.commanded if old else None),
            readback=old.readback if old else None,
        )
        for cfg, old in zip(
            config.servos, base.servos if base else (None,) * len(config.servos), strict=True
        )
    )
    counters = base.counters if base is not None else Counters()
    errors = dict(counters.errors)
    errors[ErrorKind.INTERNAL] = errors.get(ErrorKind.INTERNAL, 0) + 1
    fields: dict[str, Any] = {
        "seq": seq,
        "link": LinkState.FAULT,
        "link_detail": detail,
        "control": Control.UNKNOWN,
        "arm": ArmState.DISARMED,
        "servos": servos,
        "counters": replace(counters, errors=errors),
        "wire_share": 0.0,
        "polling": False,
        "readback_stale": True,
    }
    if base is not None:
        return replace(base, **fields)
    return Snapshot(
        port=port,
        baud=config.baud,
        rtt=RoundTrip(),
        poll_hz=config.poll_hz,
        fast_write=False,
        capture_path=None,
        **fields,
    )


class FaultState:
    """A client's record of an internal error, kept outside the core (which may be what broke)."""

    def __init__(self, config: ConsoleConfig, port: str) -> None:
        self._config = config
        self._port = port
        self.report: FaultReport | None = None
        """How the link thread contained it, once it has."""
        self.error: BaseException | None = None
        """An internal error seen outside the link thread, until the link reports on it."""
        self.good: Snapshot | None = None
        """The last snapshot the core made, the base of the FAULT one."""
        self._changes = 0
        self._base = 0
        self._snap: Snapshot | None = None

    @property
    def active(self) -> bool:
        return self.report is not None or self.error is not None

    def text(self) -> str:
        """The one line a refused request fails with."""
        return self.report.line if self.report is not None else f"internal error: {REFUSAL}"

    def changed(self) -> None:
        """Something a view shows changed (the report came, an intent was refused)."""
        self._changes += 1

    def snapshot(self) -> Snapshot:
        """The FAULT snapshot; its seq is above every seq a view has seen and grows with
        every change here, so a view repaints."""
        if self._snap is None:
            self._base = (self.good.seq if self.good is not None else 0) + 1
        seq = self._base + self._changes
        if self._snap is not None and self._snap.seq == seq:
            return self._snap
        report = self.report
        detail = report.detail if report is not None else f"internal error, {PENDING}"
        self._snap = fault_snapshot(
            self.good,
            self._config,
            self._port,
            detail,
            seq,
            sent=report is not None and report.sent,
        )
        return self._snap
