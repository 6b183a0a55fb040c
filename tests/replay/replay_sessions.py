"""Real recorded sessions: a BoardClient on the in-process emulator, its capture kept."""

from __future__ import annotations

import itertools
import time
from dataclasses import dataclass
from pathlib import Path

from emulator import forget_board, get_board
from fap_console.client import BoardClient
from fap_console.config import ConsoleConfig
from fap_console.events import ClientEvent, Traffic
from fap_console.state import ErrorKind, Snapshot

_names = itertools.count(1)
WAIT = 5.0


@dataclass
class Live:
    path: Path
    snapshot: Snapshot
    """The live client's last snapshot, after it closed."""
    events: list[ClientEvent]
    """Every event the live client emitted but traffic."""
    moments: list[tuple[float, Snapshot]]
    """(wall time, snapshot) taken during the run."""


def record_session(path: Path, *, options: str = "baud=0") -> Live:
    """Connect, refuse a write while disarmed, arm, sweep servo 1, fast-write servo 2, let
    the safety pilot take over (a write refused meanwhile) and hand back, STOP and close:
    what a bench session does."""
    name = f"replay-{next(_names)}"
    client = BoardClient(f"fapemu://{name}?{options}", ConsoleConfig(), record=path)
    moments: list[tuple[float, Snapshot]] = []

    def wait(predicate) -> None:  # type: ignore[no-untyped-def]
        snap = client.wait_for(predicate, WAIT)
        moments.append((client._wall(), snap))

    try:
        client.start()
        wait(lambda s: s.link == "CONNECTED" and s.servos[3].readback is not None)
        client.set_servo(1, 10)  # refused: DISARMED
        client.arm()
        wait(lambda s: s.servos[0].acknowledged == 128)
        for value in range(0, 256, 51):
            client.set_servo(1, value)
            wait(lambda s, v=value: s.servos[0].acknowledged == v)
        client.set_fast_write(True)
        client.set_servo(2, 50)
        wait(lambda s: s.servos[1].acknowledged == 50)
        get_board(name).set_mode("manual")
        wait(lambda s: s.control == "SAFETY PILOT")
        wait(lambda s: s.counters.probe_refusals >= 1)
        client.set_servo(1, 10)  # the board refuses it: a board error for the replay to mark
        wait(lambda s: s.counters.error_count(ErrorKind.SAFETY_PILOT) >= 1)
        get_board(name).set_mode("auto")
        wait(lambda s: s.control == "AUTOPILOT")
        client.stop()
        wait(lambda s: s.arm == "DISARMED")
        _wait_event(client, "STOP: failsafe confirmed by the board")
        client.close()
        return Live(path, client.snapshot(), _events(client), moments)
    finally:
        client.close()
        forget_board(name)


def _wait_event(client: BoardClient, text: str) -> None:
    """Until an arm event says `text` (the outcome of a failsafe batch), on the client's
    own condition variable."""
    deadline = time.monotonic() + WAIT
    with client._cond:
        while not any(getattr(e, "reason", "") == text for e in _events(client)):
            left = deadline - time.monotonic()
            assert left > 0, f"no {text!r} within {WAIT} s"
            client._cond.wait(left)


def _events(client: BoardClient) -> list[ClientEvent]:
    return [e for e in client.events_since(0)[1] if not isinstance(e, Traffic)]


def record_short(path: Path, options: str) -> Live:
    """Connect, arm, one write, STOP, close: for boards that lose replies (no boot wait:
    its read's silent timeouts would eat the lost replies this is about)."""
    name = f"replay-{next(_names)}"
    config = ConsoleConfig(boot_wait=0.0)
    client = BoardClient(f"fapemu://{name}?{options}", config, record=path)
    try:
        client.start()
        client.wait_for(lambda s: s.counters.error_count("timeout") >= 2, WAIT)  # type: ignore[arg-type]
        client.wait_for(lambda s: s.link == "CONNECTED" and s.servos[3].readback is not None, WAIT)
        client.arm()
        client.wait_for(lambda s: s.servos[0].acknowledged == 128, WAIT)
        client.set_servo(1, 200)
        client.wait_for(lambda s: s.servos[0].acknowledged == 200, WAIT)
        client.stop()
        client.wait_for(lambda s: s.arm == "DISARMED" and s.servos[0].acknowledged == 128, WAIT)
        client.close()
        return Live(path, client.snapshot(), _events(client), [])
    finally:
        client.close()
        forget_board(name)
