"""`Board`: a thread-safe live board on a clock, its port sessions, and the named-board registry.

The serving layers (the `fapemu://` handler, the pty and TCP servers) own the
clock; `Board` passes its readings to the sans-I/O `BoardModel` under one lock,
so the console's UI thread can flip switches while the link thread reads.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from typing import Any

from serial import SerialException

from .faults import FAULT_NAMES, format_fault
from .firmware import Mode
from .model import BoardModel
from .options import BoardConfig, OptionError, parse_fault

Clock = Callable[[], float]


class Disconnected(SerialException):
    """The board was unplugged under an open port (as a pulled USB cable)."""


class Board:
    """A board you can plug a console into (one port session at a time) and poke at."""

    def __init__(
        self, name: str = "", config: BoardConfig | None = None, clock: Clock = time.monotonic
    ) -> None:
        self.name = name
        self._clock = clock
        self.clock = clock
        """The board's clock (seconds): servers compare `next_deadline()` with it."""
        self._cond = threading.Condition(threading.RLock())
        self._model = BoardModel(config)
        self._plugged = True
        self._session: int | None = None
        self._sessions = 0
        self._configured = config is not None
        self._session_mark = 0

    @property
    def url(self) -> str:
        return f"fapemu://{self.name}"

    # -- control API (the UI, the stdin control, tests) ---------------------------------
    def _now(self) -> float:
        now = self._clock()
        self._model.advance(now)
        return now

    @property
    def boot(self) -> float:
        """Seconds the board is deaf after each open (0: it does not reset on open)."""
        with self._cond:
            return self._model.boot

    @property
    def booting(self) -> bool:
        """Deaf after an open, its boot time not over yet (a test waits on this, not a sleep)."""
        with self._cond:
            return self._clock() < self._model.deaf_until

    @property
    def mode(self) -> Mode:
        with self._cond:
            return self._model.firmware.mode

    def set_mode(self, mode: Mode | str) -> None:
        """Flip the safety pilot's switch: "auto" or "manual"."""
        try:
            mode = Mode(mode)
        except ValueError:
            raise ValueError(f"mode: expected auto or manual, got {mode!r}") from None
        with self._cond:
            self._now()
            self._model.firmware.set_mode(mode)

    def set_rc(self, values: tuple[int, ...] | list[int] | None) -> None:
        """Hold the safety pilot's sticks at four values, or None to let them drift."""
        with self._cond:
            self._now()
            self._model.firmware.sticks.set(values)

    def move_stick(self, channel: int, value: int) -> None:
        """The person's hand: stick `channel` (1-4) to `value`; the others stay where they are."""
        with self._cond:
            self._model.firmware.sticks.move(channel, value, self._now())

    def rest_sticks(self) -> None:
        """The person's hands near the sticks: drifting sticks stop where they are now (a
        transmitter's rest there while its pilot reads); held or moving ones go on."""
        with self._cond:
            self._model.firmware.sticks.rest(self._now())

    def sweep_stick(self, channel: int, end: int | None = None) -> None:
        """The person's hand: stick `channel` (1-4) through its full travel and back to where
        it rested, or to `end` (a self-centring stick's centre, a throttle's low end)."""
        with self._cond:
            self._model.firmware.sticks.sweep(channel, self._now(), end)

    def set_defect(self, name: str, value: str) -> None:
        """Make the board faulty (see defects.py): ("swap", "1:2"), ("stuck_switch", "1")."""
        from .defects import apply_defect

        with self._cond:
            self._now()
            fw = self._model.firmware
            try:
                apply_defect(fw.defects, name, value)
            except ValueError as e:
                raise OptionError(str(e)) from None
            fw.set_mode(fw.mode)

    def set_fault(self, name: str, value: int | float | str) -> None:
        """Turn a fault on or off: ("drop", 3), ("drop", "all"), ("split", 0.002), (x, 0)."""
        if isinstance(value, str):
            value = parse_fault(name, value)
        with self._cond:
            self._now()
            try:
                self._model.injector.set(name, value)
            except ValueError as e:
                raise OptionError(str(e)) from None
            self._cond.notify_all()

    def clear_faults(self) -> None:
        """Every fault off."""
        with self._cond:
            self._now()
            self._model.injector.clear()
            self._cond.notify_all()

    @property
    def faults(self) -> dict[str, int | float]:
        with self._cond:
            return dict(self._model.injector.faults.items())

    @property
    def commanded(self) -> tuple[int, ...]:
        """The last values the autopilot commanded, servos 1-4."""
        with self._cond:
            self._now()
            return self._model.firmware.commanded

    @property
    def sticks(self) -> tuple[int, ...]:
        """The safety pilot's stick values now, servos 1-4."""
        with self._cond:
            return self._model.firmware.sticks.at(self._now())

    @property
    def outputs(self) -> tuple[int, ...]:
        """What the servos are driven to now: sticks in MANUAL, commands in AUTO."""
        with self._cond:
            return self._model.firmware.outputs(self._now())

    @property
    def angles(self) -> tuple[float, ...]:
        """Servo output angles in degrees now."""
        with self._cond:
            return self._model.firmware.angles(self._now())

    @property
    def plugged(self) -> bool:
        with self._cond:
            return self._plugged

    def unplug(self) -> None:
        """Pull the cable: the open port fails with "disconnected"; opening fails until replug."""
        with self._cond:
            self._now()
            self._plugged = False
            self._session = None
            self._model.reset_link(self._clock())
            self._cond.notify_all()

    def replug(self) -> None:
        """Plug the cable back in; the board kept its state (it has its own power)."""
        with self._cond:
            self._plugged = True
            self._cond.notify_all()

    def requests(self, since: int = 0) -> list[bytes]:
        """The request frames the board decoded after mark `since` (`request_mark()`)."""
        with self._cond:
            self._now()
            return self._model.firmware.log.since(since)

    def request_mark(self) -> int:
        """A mark for `requests(since=...)`: the number of requests decoded so far."""
        with self._cond:
            self._now()
            return self._model.firmware.log.total

    @property
    def session_mark(self) -> int:
        """The request mark when the current (or last) port session opened."""
        with self._cond:
            return self._session_mark

    def status(self) -> dict[str, Any]:
        """A snapshot of everything about the board, for UIs, `status` lines and tests."""
        with self._cond:
            now = self._now()
            m = self._model
            fw = m.firmware
            return {
                "name": self.name,
                "mode": str(fw.mode),
                "plugged": self._plugged,
                "connected": self._session is not None,
                "baud": m.baud,
                "turnaround": m.turnaround,
                "boot": m.boot,
                "rc": None if fw.sticks.fixed is None else list(fw.sticks.fixed),
                "commanded": list(fw.commanded),
                "sticks": list(fw.sticks.at(now)),
                "outputs": list(fw.outputs(now)),
                "angles": [round(a, 2) for a in fw.angles(now)],
                "ranges": [[r.low, r.high] for r in fw.ranges],
                "faults": dict(m.injector.faults.items()),
                "defects": fw.defects.describe(),
                "counters": {**fw.counters, **m.injector.counters, **m.counters},
            }

    # -- the port side (one session at a time) ----------------------------------------------
    def attach(self, config: BoardConfig | None = None) -> int:
        """Open a port session. `config` applies only on the board's first open."""
        with self._cond:
            if not self._plugged:
                raise SerialException(f"could not open {self.url}: board unplugged")
            if self._session is not None:
                raise SerialException(f"could not open {self.url}: already open")
            if config is not None and not self._configured:
                self._model.configure(config)
            self._configured = True
            self._sessions += 1
            self._session = self._sessions
            if self._model.boot > 0:
                self._model.reboot(self._clock())
            else:
                self._model.reset_link(self._clock())
            self._session_mark = self._model.firmware.log.total
            return self._session

    def reboot(self) -> None:
        """The console opened the port again (a pty server saw it): reboot, given a boot time."""
        with self._cond:
            if self._model.boot > 0:
                self._model.reboot(self._clock())
                self._cond.notify_all()

    def detach(self, session: int) -> None:
        """Close a port session (harmless if it is already gone)."""
        with self._cond:
            if self._session == session:
                self._session = None
                self._cond.notify_all()

    def _check(self, session: int) -> None:
        if self._session != session:
            raise Disconnected(f"{self.url} disconnected")

    def write(self, session: int, data: bytes) -> int:
        """The console writes: accepted at once, crossing the wire at the baud."""
        with self._cond:
            self._check(session)
            self._model.write(bytes(data), self._clock())
            self._cond.notify_all()
            return len(data)

    def read(
        self,
        session: int,
        size: int,
        timeout: float | None,
        cancelled: Callable[[], bool] = lambda: False,
    ) -> bytes:
        """Up to `size` bytes: wait for them up to `timeout` (None: for ever; 0: not at all)."""
        with self._cond:
            end = None if timeout is None else self._clock() + timeout
            data = bytearray()
            while True:
                self._check(session)
                now = self._clock()
                data += self._model.read(now, size - len(data))
                if len(data) >= size or cancelled() or (end is not None and now >= end):
                    return bytes(data)
                waits = [t - now for t in (self._model.next_deadline(), end) if t is not None]
                self._cond.wait(max(0.0, min(waits)) if waits else None)

    def in_waiting(self, session: int) -> int:
        with self._cond:
            self._check(session)
            return self._model.in_waiting(self._clock())

    def out_waiting(self, session: int) -> int:
        with self._cond:
            self._check(session)
            return self._model.out_waiting(self._clock())

    def reset_input(self, session: int) -> None:
        with self._cond:
            self._check(session)
            self._model.reset_input(self._clock())

    def reset_output(self, session: int) -> None:
        with self._cond:
            self._check(session)
            self._model.reset_output(self._clock())

    def drain(self, session: int) -> None:
        """Wait until everything written has crossed to the board (tcdrain)."""
        with self._cond:
            while True:
                self._check(session)
                now = self._clock()
                if not self._model.out_waiting(now):
                    return
                deadline = self._model.next_deadline()
                self._cond.wait(None if deadline is None else max(0.0, deadline - now))

    def next_deadline(self) -> float | None:
        """Clock time of the next thing the board will do, for servers that sleep."""
        with self._cond:
            self._now()
            return self._model.next_deadline()

    def wake(self) -> None:
        """Wake any blocked reader (cancel_read)."""
        with self._cond:
            self._cond.notify_all()


def describe(status: dict[str, Any]) -> str:
    """A board status as one line, for the `status` control line (no `client=` if unknown)."""
    faults = " ".join(
        f"{n}={format_fault(n, v)}" for n, v in status["faults"].items() if v and n in FAULT_NAMES
    )
    c = status["counters"]

    def join(values: list[int]) -> str:
        return ",".join(str(v) for v in values)

    return (
        f"mode={status['mode']} outputs={join(status['outputs'])}"
        f" commanded={join(status['commanded'])} sticks={join(status['sticks'])}"
        f" angles={','.join(f'{a:g}' for a in status['angles'])}"
        f" rc={'drift' if status['rc'] is None else join(status['rc'])}"
        f" faults={faults.replace(' ', ',') if faults else 'none'}"
        + (f" defects={status['defects']}" if status.get("defects", "none") != "none" else "")
        + f" baud={status['baud']} requests={c['requests']} replies={c['replies']}"
        f" checksum_errors={c['checksum_errors']}"
        + (
            f" boot={status['boot'] * 1000:g}ms reboots={c['reboots']}"
            if status.get("boot")
            else ""
        )
        + (
            ""
            if status["connected"] is None
            else f" client={'yes' if status['connected'] else 'no'}"
        )
    )


_boards: dict[str, Board] = {}
_boards_lock = threading.Lock()


def get_board(name: str, *, clock: Clock | None = None) -> Board:
    """The live board behind `fapemu://NAME`, created now if nothing has used the name yet.

    `clock` (seconds, monotonic) replaces time.monotonic for a board created by
    this call, so tests can run the board on virtual time; a port on such a board
    should read with timeout=0, since waiting is done in real seconds.
    """
    if not name:
        raise ValueError("get_board needs a name (unnamed fapemu:// boards are private)")
    with _boards_lock:
        board = _boards.get(name)
        if board is None:
            board = _boards[name] = Board(name, clock=clock or time.monotonic)
        elif clock is not None and board.clock is not clock:
            raise ValueError(f"board {name!r} already exists with another clock")
        return board


def forget_board(name: str) -> None:
    """Drop a named board from the registry (the next use of the name gets a fresh one)."""
    with _boards_lock:
        _boards.pop(name, None)
