"""Errors where they happen: only the port's own calls are a link loss (issue 15, item 6).

An OSError the console's own code raises on the link thread (the core here) is an
internal error: the minimal path, FAULT, a crash file; never "board disconnected"
and a reconnect that would hide the bug. And the minimal path's write cannot be
held for ever by a port nobody reads.
"""

from __future__ import annotations

import errno
import os
import time
import tty
from typing import Any

import pytest
from benches import connected, wait_until
from waiting import DEADLINE

from fap_console.client import BoardClient, ClientCore
from fap_console.config import ConsoleConfig
from fap_console.events import LinkChanged
from fap_console.link import MINIMAL_WRITE_TIMEOUT
from fap_console.protocol import ReplyDecoder, SetServo
from fap_console.state import ErrorKind, LinkState

CONFIG = ConsoleConfig(poll_hz=0, boot_wait=0)
FAILSAFE = [SetServo(i + 1, v).encode() for i, v in enumerate(CONFIG.failsafe)]


def eio(self: object, *args: object) -> Any:
    raise OSError(errno.EIO, "Input/output error (the console's own)")


@pytest.mark.parametrize(
    ("owner", "name"),
    [(ClientCore, "service"), (ReplyDecoder, "feed")],
    ids=["the core", "the reply decoder"],
)
def test_an_oserror_from_the_console_s_own_code_is_an_internal_error_not_a_link_loss(
    monkeypatch: pytest.MonkeyPatch, fapemu, make_client, owner: type, name: str
) -> None:
    bench = fapemu("baud=0")
    c = make_client(bench.url, CONFIG)
    c.wait_for(connected, DEADLINE)
    c.arm()
    c.wait_for(lambda s: s.servos[2].acknowledged == 0, DEADLINE)
    c.set_servo(3, 200)
    c.wait_for(lambda s: s.servos[2].acknowledged == 200, DEADLINE)
    monkeypatch.setattr(owner, name, eio)
    c.read_once()  # a reply to decode
    c.wait_for(lambda s: s.link is LinkState.FAULT, DEADLINE)
    wait_until(
        lambda: bench.board.commanded == CONFIG.failsafe, DEADLINE, "the minimal path's failsafe"
    )
    assert bench.board.requests()[-4:] == FAILSAFE
    _, events = c.events_since(0)
    links = [e.state for e in events if isinstance(e, LinkChanged)]
    assert LinkState.DISCONNECTED not in links  # no link loss, no reconnect
    fault = c.fault
    assert fault is not None and fault.crash_path is not None
    crash = fault.crash_path.read_text()
    assert "OSError: [Errno 5] Input/output error (the console's own)" in crash
    assert c.snapshot().counters.error_count(ErrorKind.DISCONNECT) == 0


@pytest.mark.pty
def test_the_minimal_path_s_write_gives_up_on_a_port_nobody_reads(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """A pty whose other end is never read, its buffer full: a write would block for
    ever. The failsafe's write gives up and the fault report says it was NOT sent."""
    master, slave = os.openpty()
    tty.setraw(slave)
    path = os.ttyname(slave)
    os.set_blocking(slave, False)
    full_since = None
    while full_since is None or time.monotonic() - full_since < 0.2:
        # Fill what the far end would read until the kernel takes no more for a while
        # (it moves bytes to the master's side in the background, making room again).
        try:
            os.write(slave, b"\x00" * 256)
            full_since = None
        except BlockingIOError:
            full_since = full_since or time.monotonic()
            time.sleep(0.005)
    monkeypatch.setattr(ClientCore, "service", eio)
    c = BoardClient(path, CONFIG, record=False, reconnect=False, share=True)
    try:
        c.start()
        # The report comes although the write never can: FAULT says what went out.
        c.wait_for(lambda s: s.link is LinkState.FAULT and "NOT sent" in s.link_detail, 10)
        fault: Any = c.fault
        assert fault is not None
        assert fault.wire == (
            f"failsafe NOT sent (the write failed: it did not finish within "
            f"{MINIMAL_WRITE_TIMEOUT:g} s)"
        )
        assert c.close() == fault.line
    finally:
        os.close(master)
        os.close(slave)
