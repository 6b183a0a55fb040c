"""The machine's floor for the idle console's CPU: the console's poll, and nothing else.

A pyserial loop asks the board what the console asks it when disarmed (a 0x06 fast read
for servos 1-3 and, once it is answered, a 0x04 read of servo 4) at the console's default
rate, and reads each answer (no client, no capture, no screen, no threads). Run by
`tui_latency.py` beside the console on a board of its own of the same kind, so that the
console's idle CPU can be read against what the same wire work costs this machine at that
moment: a neighbour that slows every call slows this too. `python bench/bare_poll.py PORT
[HZ]`; it prints `bare poll ready` once the port is open, and ends at EOF on stdin.
"""

from __future__ import annotations

import select
import sys
import time

import serial

from fap_console.config import ConsoleConfig
from fap_console.protocol import FastRead, ReadIn

EXCHANGES = ((FastRead().encode(), 5), (ReadIn(3).encode(), 3))


def main(port_url: str, hz: float) -> int:
    port = serial.serial_for_url(port_url, baudrate=9600, timeout=0.2)
    try:
        print("bare poll ready", flush=True)
        due = time.monotonic()
        while True:
            for request, reply in EXCHANGES:
                port.write(request)
                port.read(reply)
            due += 1.0 / hz
            wait = max(0.0, due - time.monotonic())
            if select.select([sys.stdin], [], [], wait)[0] and not sys.stdin.buffer.read1(64):
                return 0
    finally:
        port.close()


if __name__ == "__main__":
    hz = float(sys.argv[2]) if len(sys.argv) > 2 else ConsoleConfig().poll_hz
    sys.exit(main(sys.argv[1], hz))
