"""`create_app`: the console built the way the CLI builds it (also for your own pilot tests)."""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

from ..config import ConsoleConfig
from ..link.ports import register_emulator
from .app import READBACK_HZ, REFRESH_HZ, SPARK_HZ, ConsoleApp
from .session import Opener
from .widgets.status import VOLATILE_PERIOD

if TYPE_CHECKING:
    from ..client import BoardClient, Record


def create_app(
    port: str | None = None,
    config: ConsoleConfig | None = None,
    *,
    clock: Callable[[], float] | None = None,
    wall_clock: Callable[[], float] | None = None,
    record: Record = None,
    client: BoardClient | None = None,
    emulator: str = "",
    refresh_hz: float = REFRESH_HZ,
    spark_hz: float = SPARK_HZ,
    animations: bool = True,
    blink_cursors: bool = True,
    status_period: float = VOLATILE_PERIOD,
    readback_hz: float = READBACK_HZ,
    **client_options: Any,
) -> ConsoleApp:
    """The console on `port` (None: the config's port, else the built-in emulator).

    Args:
        port: Device path or pyserial URL; None for `config.port` or the built-in emulator.
        config: Servo names, ranges, failsafe values, rates; defaults if None.
        clock: Monotonic clock for the client (timeouts, round trips), default time.monotonic.
        wall_clock: Unix-time clock stamping events and log lines, default time.time.
        record: Capture file path, None for the default location, False for none.
        client: A BoardClient you built; the app starts it and closes it on exit.
        emulator: Options for the built-in emulator's URL, e.g. "baud=0&rc=128,128,0,128".
        refresh_hz: At most this many mirrors of the client's news a second (at most 30).
        spark_hz: Sparkline samples per second; 0 samples only on `sample_sparklines()`.
        animations: Textual's animations (False: none).
        blink_cursors: Text fields in dialogs blink their cursor.
        status_period: Seconds between repaints of the status line's jittery figures.
        readback_hz: Read-back repaints per second (0: every change at the next refresh).
        `fap_console.testing.STEADY` turns all four off for snapshot and pilot tests.
        client_options: Passed on to BoardClient (e.g. reconnect=False).
    """
    register_emulator()  # the built-in emulator is a pyserial URL: fapemu://
    config = config or ConsoleConfig()
    if port is None:
        port = config.port
    opener = Opener(config, clock, wall_clock, record, emulator, client_options)
    session = opener.adopt(client) if client is not None else opener(port)
    return ConsoleApp(
        session,
        opener,
        wall_clock=wall_clock or time.time,
        refresh_hz=refresh_hz,
        spark_hz=spark_hz,
        animations=animations,
        blink_cursors=blink_cursors,
        status_period=status_period,
        readback_hz=readback_hz,
    )
