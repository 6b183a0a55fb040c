"""A console process for the signal and kill -9 tests: connects, arms, moves the throttle, waits.

Usage: python armed_client.py PORT CAPTURE [--churn]
Prints "armed" once the throttle's 230 is acknowledged; with --churn it then
keeps the wire busy with acknowledged requests (for the kill -9 capture test).
"""

from __future__ import annotations

import signal
import sys

from fap_console import signals
from fap_console.client import BoardClient
from fap_console.config import ConsoleConfig
from fap_console.link.ports import register_emulator
from fap_console.protocol import SetServo
from fap_console.state import LinkState

register_emulator()  # fapemu:// for this script, as the CLI does


def main() -> None:
    port, capture = sys.argv[1], sys.argv[2]
    client = BoardClient(port, ConsoleConfig(poll_hz=0, boot_wait=0), record=capture)
    # SIGTERM and SIGHUP raise SystemExit(128 + N) in the main thread, as in a headless
    # command (fap_console.signals): the `finally` sends the failsafe as the client closes.
    with signals.raising():
        client.start()
        try:
            client.wait_for(lambda s: s.link is LinkState.CONNECTED, 10)
            client.arm()
            client.wait_for(lambda s: s.servos[2].acknowledged == 0, 10)
            client.set_servo(3, 230)
            client.wait_for(lambda s: s.servos[2].acknowledged == 230, 10)
            print("armed", flush=True)
            if "--churn" in sys.argv:
                i = 0
                while True:
                    client.request(SetServo(1, i % 256))
                    i += 1
                    if i % 100 == 0:
                        print(i, flush=True)
            signal.pause()  # the signal raises here
        finally:
            client.close()


if __name__ == "__main__":
    main()
