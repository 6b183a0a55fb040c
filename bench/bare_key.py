"""The machine's floor for key -> wire: a key read from the terminal, its servo frame
written to the serial port, and nothing else (no textual, no client, no threads).

Run by `tui_latency.py` beside the console, on the same kind of terminal (a pty of its
own, raw) and the same kind of board (a paced model behind a pty), so the console's
key -> wire can be read against what this machine gives a bare pyserial loop at that
moment: `python bench/bare_key.py PORT`. A right arrow moves servo 1 up one count, a
left arrow down one, from 128, as the console's slider does; `q` ends it. The board's
replies are read and dropped (the frames go one per key, far apart: nothing waits for
an echo). It prints `bare ready` once the port is open and the terminal raw.
"""

from __future__ import annotations

import os
import select
import sys
import termios
import tty

import serial

from fap_console.protocol import SetServo

RIGHT = b"\x1b[C"
LEFT = b"\x1b[D"


def main(port_url: str) -> int:
    port = serial.serial_for_url(port_url, baudrate=9600, timeout=0)
    fd = sys.stdin.fileno()
    before = termios.tcgetattr(fd)
    tty.setraw(fd)
    try:
        os.write(sys.stdout.fileno(), b"bare ready\r\n")
        value = 128
        pending = b""
        while True:
            ready, _, _ = select.select([fd, port.fileno()], [], [])
            if port.fileno() in ready:
                port.read(4096)
            if fd not in ready:
                continue
            pending += os.read(fd, 4096)
            while pending:
                if pending.startswith((RIGHT, LEFT)):
                    value += 1 if pending.startswith(RIGHT) else -1
                    port.write(SetServo(1, value).encode())
                    pending = pending[3:]
                elif pending[:1] == b"q":
                    return 0
                elif pending[:1] == b"\x1b" and len(pending) < 3:
                    break  # the rest of the sequence is still on its way
                else:
                    pending = pending[1:]
    finally:
        termios.tcsetattr(fd, termios.TCSANOW, before)
        port.close()


if __name__ == "__main__":
    sys.exit(main(sys.argv[1]))
