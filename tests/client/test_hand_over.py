"""An intent hands the GIL to the link thread: `Link.wake(hand_over)` waits for the write.

The UI thread, woken by a key, waits (holding no GIL) until the link thread has served
the intent and written what it handed out, at most `hand_over` seconds: a key's frame
is not held behind the UI's rendering, and a link thread that does not serve never
holds a key's handler for longer than that. On `loop://` (pyserial's own loopback).
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable

from fap_console.client.facade import HAND_OVER
from fap_console.errors import LossKind
from fap_console.link.thread import Link
from fap_console.protocol import SetServo

FRAME = SetServo(1, 42).encode()


class Handler:
    """A link handler that hands out FRAME once `intent` is set."""

    def __init__(self) -> None:
        self.intent = threading.Event()
        self.up = threading.Event()
        self.written: list[bytes] = []
        self.services = 0
        self.hold = threading.Event()
        self.hold.set()
        self.link: Link | None = None
        self.wake_from_service = False

    def link_up(self) -> None:
        self.up.set()

    def link_down(self, detail: str, kind: LossKind) -> None:
        pass

    def received(self, data: bytes) -> None:
        pass

    def service(self, waiting: Callable[[], bytes]) -> bytes:
        self.services += 1
        self.hold.wait()
        if self.wake_from_service and self.link is not None:
            self.wake_from_service = False
            self.link.wake(30.0)  # a done callback on the link thread asking again
        if self.intent.is_set():
            self.intent.clear()
            return FRAME
        return b""

    def next_read(self) -> tuple[float, int]:
        return 0.02, 1

    def sent(self, data: bytes) -> None:
        self.written.append(data)


def started() -> tuple[Link, Handler]:
    handler = Handler()
    link = Link("loop://", handler, reconnect=False)
    handler.link = link
    link.start()
    assert handler.up.wait(5)
    return link, handler


def test_the_hand_over_ends_once_the_intent_is_written() -> None:
    link, handler = started()
    try:
        for _ in range(20):
            handler.intent.set()
            link.wake(30.0)
            assert handler.written[-1:] == [FRAME]  # written before wake returned
            handler.written.clear()
    finally:
        link.stop()


def test_a_link_thread_that_does_not_serve_holds_the_caller_no_longer_than_the_hand_over() -> None:
    link, handler = started()
    try:
        handler.hold.clear()  # the link thread stalls inside its next service
        link.wake()
        start = time.monotonic()
        handler.intent.set()
        link.wake(0.05)
        assert time.monotonic() - start < 1.0
        assert HAND_OVER <= 0.005  # what a key's handler may wait, at most
    finally:
        handler.hold.set()
        link.stop()


def test_a_wake_from_the_link_thread_itself_does_not_wait_for_itself() -> None:
    link, handler = started()
    try:
        handler.wake_from_service = True
        link.wake()
        deadline = time.monotonic() + 5
        while handler.wake_from_service or handler.services < 3:
            assert time.monotonic() < deadline, "the link thread waited for itself"
            time.sleep(0.005)  # polling a counter the link thread moves
    finally:
        link.stop()
