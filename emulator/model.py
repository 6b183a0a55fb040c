"""The board on its cable, sans-I/O: firmware + two paced wires + fault injection.

`BoardModel.write(data, now)` is the console writing; `read(now)` is what the
console can read by `now`. Bytes cross the console->board wire at the baud, the
firmware answers once a request's last byte is in, each reply waits a turnaround
(plus any injected latency) and then crosses the board->console wire at the
baud. So a stop-and-wait 3-byte exchange at 9600 baud takes 6.25 ms + turnaround.
`next_deadline()` says when something next happens, for callers that sleep.
A board with a boot time reboots on `reboot(now)` (each open, as an Arduino
resets on DTR): it forgets what it was commanded and drops every byte that
reaches it until the boot time has passed.
"""

from __future__ import annotations

from fap_console.protocol import FIXED_AA, ChecksumPolicy

from .faults import FaultInjector
from .firmware import Firmware, Mode, idle_gap_for
from .options import DEFAULT_BAUD, DEFAULT_TURNAROUND, BoardConfig
from .wire import Wire

RX_BUFFER = 4096
"""Bytes the console side holds unread before new ones are lost, like a UART driver's buffer."""


class BoardModel:
    """One board and its cable, driven by explicit times (seconds, any monotonic origin)."""

    def __init__(self, config: BoardConfig | None = None, *, checksum: ChecksumPolicy = FIXED_AA):
        config = config if config is not None else BoardConfig()
        self.baud = config.baud if config.baud is not None else DEFAULT_BAUD
        self.turnaround = config.turnaround if config.turnaround is not None else DEFAULT_TURNAROUND
        self.firmware = Firmware(
            mode=config.mode or Mode.AUTO,
            rc=config.rc,
            idle_gap=idle_gap_for(self.baud),
            ranges=config.ranges,
            checksum=checksum,
        )
        if config.defects is not None:
            self.firmware.defects = config.defects
            self.firmware.set_mode(self.firmware.mode)
        self.injector = FaultInjector()
        self.firmware.damaged = self.injector.damaged
        for name, value in config.faults.items():
            self.injector.set(name, value)
        self.boot = config.boot or 0.0
        self.deaf_until = float("-inf")
        self.to_board = Wire(self.baud)
        self.to_console = Wire(self.baud)
        self._rx = bytearray()
        self._now = float("-inf")
        self.counters = {
            "rx_bytes": 0,
            "tx_bytes": 0,
            "replies": 0,
            "overrun": 0,
            "reboots": 0,
            "boot_dropped": 0,
        }

    def configure(self, config: BoardConfig) -> None:
        """Apply the options `config` gives (mode, rc, ranges, faults; baud resets the wires)."""
        if config.mode is not None:
            self.firmware.set_mode(config.mode)
        if config.rc_given:
            self.firmware.sticks.set(config.rc)
        if config.baud is not None and config.baud != self.baud:
            self.baud = config.baud
            self.firmware.idle_gap = idle_gap_for(self.baud)
            self.to_board = Wire(self.baud)
            self.to_console = Wire(self.baud)
        if config.turnaround is not None:
            self.turnaround = config.turnaround
        if config.ranges is not None:
            self.firmware.ranges = config.ranges
        if config.boot is not None:
            self.boot = config.boot
        if config.defects is not None:
            self.firmware.defects = config.defects
            self.firmware.set_mode(self.firmware.mode)
        for name, value in config.faults.items():
            self.injector.set(name, value)

    # -- the console's side of the cable ------------------------------------------------
    def write(self, data: bytes, now: float) -> None:
        """The console sends `data` at `now`; the board sees each byte once it has crossed."""
        self.advance(now)
        self.counters["rx_bytes"] += len(data)
        self.to_board.send(data, now)

    def read(self, now: float, size: int | None = None) -> bytes:
        """Up to `size` (default: all) bytes that have reached the console by `now`."""
        self.advance(now)
        n = len(self._rx) if size is None else min(size, len(self._rx))
        out = bytes(self._rx[:n])
        del self._rx[:n]
        return out

    def in_waiting(self, now: float) -> int:
        """Bytes the console could read at `now`."""
        self.advance(now)
        return len(self._rx)

    def out_waiting(self, now: float) -> int:
        """Bytes the console wrote that are still crossing to the board."""
        self.advance(now)
        return len(self.to_board)

    def reset_input(self, now: float) -> None:
        """Discard what reached the console and was not read."""
        self.advance(now)
        self._rx.clear()

    def reset_output(self, now: float) -> None:
        """Discard what the console wrote that has not yet crossed."""
        self.advance(now)
        self.to_board.clear()

    def reset_link(self, now: float) -> None:
        """A new connection: both wires, the console's buffer and a partial request are gone."""
        self.advance(now)
        self.to_board.clear()
        self.to_console.clear()
        self._rx.clear()
        self.firmware.reset_input()

    def reboot(self, now: float) -> None:
        """The board resets: a new link, power-up values, deaf for `boot` seconds from `now`."""
        self.reset_link(now)
        self.firmware.power_up()
        self.deaf_until = now + self.boot
        self.counters["reboots"] += 1

    # -- time ---------------------------------------------------------------------------
    def next_deadline(self) -> float | None:
        """The next time anything happens on the cable or in the firmware, or None.

        Bytes already waiting for the console are due at once: a server that
        advanced the model (any call does) must not sleep on them.
        """
        if self._rx:
            return self._now
        times = [
            t
            for t in (
                self.to_board.next_arrival(),
                self.firmware.next_deadline(),
                self.to_console.next_arrival(),
            )
            if t is not None
        ]
        return min(times) if times else None

    def advance(self, now: float) -> None:
        """Run everything due by `now`, in time order (each byte handled at its own time)."""
        # Time never runs backwards for the model, even if a caller's clock is coarse.
        now = max(now, self._now)
        self._now = now
        fw = self.firmware
        while True:
            t_in = self.to_board.next_arrival()
            t_fw = fw.next_deadline()
            # A byte arriving exactly at the idle deadline still counts as "in time".
            if t_fw is not None and t_fw <= now and (t_in is None or t_fw < t_in):
                self._emit(fw.poll(t_fw), t_fw)
            elif t_in is not None and t_in <= now:
                t, data = self.to_board.take_next()
                if t < self.deaf_until:
                    self.counters["boot_dropped"] += len(data)  # the bootloader ignores it
                    continue
                self._emit(fw.receive(data, t), t)
            else:
                break
        arrived = self.to_console.take(now)
        if arrived:
            room = RX_BUFFER - len(self._rx)
            self._rx += arrived[:room]
            self.counters["overrun"] += max(0, len(arrived) - room)

    def _emit(self, frames: list[bytes], at: float) -> None:
        f = self.injector.faults
        for frame in frames:
            self.counters["replies"] += 1
            out, late = self.injector.apply(frame)
            if out is None:
                continue
            self.counters["tx_bytes"] += len(out)
            self.to_console.send(out, at + self.turnaround + f.latency + late, gap=f.split)
