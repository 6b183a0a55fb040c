"""A stall of the console's own link thread is not the board's fault.

On a loaded machine the link thread can be descheduled between reading a reply's first
byte and reading the rest; the rest sits in the port's buffer meanwhile. When the thread
runs again past the request's deadline, the bytes already waiting are the board's answer
in time: they are read and fed before any deadline is judged, so the request is answered,
not ended as a corrupted reply (with the rest as garbage and an unmatched reply). The
capture says so too: its replay and its plot reach the same conclusion as the live client.

A real pty and a real BoardClient; the stall is the link thread held inside its handling
of the first byte (a view's change callback that blocks, where the OS would deschedule
it), and time is a clock the test moves.
"""

from __future__ import annotations

import fcntl
import os
import select
import termios
import threading
import tty
from collections.abc import Callable, Iterator
from dataclasses import replace
from pathlib import Path

import pytest
from virtual import VirtualBench
from waiting import DEADLINE, wait_for

from fap_console.client import BoardClient
from fap_console.client.scheduler import Origin, Outgoing
from fap_console.config import ConsoleConfig
from fap_console.errors import LossKind
from fap_console.link.thread import Link, open_port
from fap_console.protocol import ReadIn, ReadInReply, RequestDecoder
from fap_console.replay.player import Player
from fap_console.replay.series import core_plot_data, plot_data
from fap_console.replay.source import CaptureSource
from fap_console.state import LinkState

CONFIG = ConsoleConfig(poll_hz=0.0, probe_hz=0.0, boot_wait=0.0)
"""Nothing goes out but what the test asks: one request, one reply."""
WALL = 1_700_000_000.0


class Stall:
    """A change callback that, once armed, holds the link thread at its first call after
    `read` holds until released (the thread descheduled in the middle of handling what it
    read)."""

    def __init__(self) -> None:
        self.read: Callable[[], bool] = lambda: False
        self.armed = False
        self.holding = threading.Event()
        self.release = threading.Event()

    def __call__(self) -> None:
        if self.armed and threading.current_thread().name == "fap-link" and self.read():
            self.armed = False
            self.holding.set()
            self.release.wait(DEADLINE)


@pytest.fixture
def pty() -> Iterator[tuple[int, int, str]]:
    master, slave = os.openpty()
    tty.setraw(master)
    tty.setraw(slave)
    yield master, slave, os.ttyname(slave)
    os.close(master)
    os.close(slave)


def read_request(master: int) -> object:
    decoder = RequestDecoder()
    while True:
        ready, _, _ = select.select([master], [], [], DEADLINE)
        assert ready, "the client sent nothing"
        events = decoder.feed(os.read(master, 64))
        if events:
            return events[0]


def waiting_at(slave: int) -> int:
    """Bytes waiting in the port's input buffer (what `in_waiting` asks)."""
    buf = bytearray(4)
    fcntl.ioctl(slave, termios.FIONREAD, buf)
    return int.from_bytes(buf, "little")


@pytest.mark.parametrize("first", [1, 0], ids=["after-its-first-byte", "after-the-request"])
def test_a_reply_waiting_in_the_buffer_through_a_stall_answers_its_request(
    pty: tuple[int, int, str], tmp_path: Path, first: int
) -> None:
    # Held after the reply's first byte: it was a corrupted reply, garbage and an unmatched
    # one. Held after writing the request (the whole reply waits): a timeout, then a late
    # reply (armed, a failsafe frame the board had echoed went again).
    master, slave, path = pty
    now = [100.0]
    capture = tmp_path / "stall.jsonl"
    client = BoardClient(
        path,
        CONFIG,
        clock=lambda: now[0],
        wall_clock=lambda: WALL + now[0],
        record=capture,
        polling=False,
        share=True,
        reconnect=False,
    )
    stall = Stall()
    # (Asked on the link thread, which holds the client's lock then.)
    if first:
        stall.read = lambda: client.snapshot().counters.rx_bytes > 0
    else:
        stall.read = lambda: client.snapshot().counters.tx_frames > 0
    client.watch_changes(stall, every=True)
    client.start()
    try:
        client.wait_for(lambda s: s.link is LinkState.CONNECTED, DEADLINE)
        stall.armed = not first
        future = client.submit(ReadIn(1))
        assert read_request(master) == ReadIn(1)
        reply = ReadInReply(77).encode()
        if first:
            client.wait_for(lambda s: s.counters.tx_frames == 1, DEADLINE)
            stall.armed = True
            os.write(master, reply[:1])
        assert stall.holding.wait(DEADLINE), "the link thread was never held"
        # While the thread is held: the (rest of the) reply comes, and time passes well
        # beyond the deadline before the thread runs again.
        os.write(master, reply[first:])
        wait_for(lambda: waiting_at(slave) == len(reply) - first, "the reply in the port's buffer")
        now[0] += 1.0
        stall.release.set()
        assert future.result(DEADLINE) == ReadInReply(77)
        snap = client.wait_for(lambda s: s.counters.rx_bytes == len(reply), DEADLINE)
        assert snap.counters.errors == {}
        assert snap.counters.garbage_bytes == 0
    finally:
        client.watch_changes(None)
        stall.release.set()
        client.close()
    live = client.snapshot()
    # The replay's mirror and the plot judge the capture as the live client judged it.
    player = Player(CaptureSource.open(capture), CONFIG)
    player.seek(player.end)
    replayed = player.snapshot()
    assert replayed.counters.rx_frames == live.counters.rx_frames == 1
    assert replayed.counters.errors == {}
    assert replayed.counters.garbage_bytes == 0
    # Played on to a moment past the deadline, before the rest of the reply's record, and
    # then to the end: the same (that record says the deadline was judged after it came).
    player = Player(CaptureSource.open(capture), CONFIG)
    player.seek(player.start + 0.5)
    assert player.snapshot().counters.errors == {}
    player.seek(player.end)
    assert player.snapshot().counters == replayed.counters
    plotted = plot_data(CaptureSource.open(capture), CONFIG)
    assert plotted.errors == core_plot_data(CaptureSource.open(capture), CONFIG).errors == []


class HeldHandler:
    """A link handler held inside its handling of the first bytes read, until released."""

    def __init__(self) -> None:
        self.up = threading.Event()
        self.holding = threading.Event()
        self.release = threading.Event()
        self.read: list[bytes] = []
        self.at_service: list[bytes] = []
        """What `waiting()` gave each service after the hold."""

    def link_up(self) -> None:
        self.up.set()

    def link_down(self, detail: str, kind: LossKind) -> None:
        pass

    def received(self, data: bytes) -> None:
        self.read.append(data)
        if len(self.read) == 1:
            self.holding.set()
            self.release.wait(DEADLINE)

    def service(self, waiting: Callable[[], bytes]) -> bytes:
        if self.holding.is_set():  # (before, the bytes are left to the thread's own read)
            self.at_service.append(waiting())
        return b""

    def next_read(self) -> tuple[float, int]:
        return 3600.0, 1

    def sent(self, data: bytes) -> None:
        pass


def test_bytes_waiting_after_a_stall_are_read_before_the_service_even_after_a_wake(
    pty: tuple[int, int, str],
) -> None:
    # A wake (an intent) while the thread was held cancels the port's next read: the
    # bytes waiting must still reach the service that follows, not the read after it.
    master, slave, path = pty
    handler = HeldHandler()
    link = Link(path, handler, opener=lambda url, baud: open_port(url, baud, share=True))
    link.start()
    try:
        assert handler.up.wait(DEADLINE)
        os.write(master, b"\xff")
        assert handler.holding.wait(DEADLINE)
        os.write(master, b"\xfe\xaa")
        wait_for(lambda: waiting_at(slave) == 2, "the rest in the port's buffer")
        link.wake()
        handler.release.set()
        wait_for(lambda: handler.at_service, "a service after the hold")
        assert handler.at_service[0] == b"\xfe\xaa"
        assert handler.read == [b"\xff"]
    finally:
        handler.release.set()
        link.stop()


def test_a_stall_between_deciding_a_request_and_writing_it_does_not_shorten_its_wait() -> None:
    # The link thread took a request from the core, then was descheduled a second before
    # writing it: its wait starts at the write (the capture's time for it, which a replay
    # waits from), so the board's prompt answer is no timeout and late reply.
    v = VirtualBench(replace(CONFIG, boot_wait=0.0))
    outcomes: list[object] = []
    frame = ReadIn(1)
    v.core.submit(
        Outgoing(Origin.EXPLICIT, frame, frame.encode(), lambda r, e: outcomes.append(e or r))
    )
    out = v.core.service(0.0, 0.0)
    assert out == frame.encode()
    v.t = 1.0
    v.model.write(out, v.t)
    v.core.sent(out, v.t, v.t)
    v.run(0.1)
    assert len(outcomes) == 1 and isinstance(outcomes[0], ReadInReply), outcomes
    assert v.core.errors == {}
