"""`BoardClient.watch_changes`: a view is told of what it shows, not of every poll's bytes
(issue 19: the console's screen refreshes on news, not on a 20 Hz timer)."""

from __future__ import annotations

import threading
from dataclasses import replace

from benches import QUIET, Bench, connected
from waiting import DEADLINE

from fap_console.state import ArmState, Snapshot

POLLING = replace(QUIET, poll_hz=20)


class Told:
    """Counts the client's calls (made under its lock: nothing here calls back)."""

    def __init__(self) -> None:
        self.count = 0
        self._lock = threading.Lock()

    def __call__(self) -> None:
        with self._lock:
            self.count += 1


def read_backs_known(s: Snapshot) -> bool:
    return connected(s) and all(v.readback is not None for v in s.servos)


def polled(client, frames: int) -> None:  # type: ignore[no-untyped-def]
    rx = client.snapshot().counters.rx_frames
    client.wait_for(lambda s: s.counters.rx_frames >= rx + frames, DEADLINE)


def test_polls_alone_are_no_news_to_a_view_but_an_arm_is(bench: Bench, make_client) -> None:
    c = make_client(bench.url, POLLING)
    c.wait_for(read_backs_known, DEADLINE)
    told = Told()
    c.watch_changes(told)
    assert told.count == 1  # at once: the view mirrors what it has not seen yet
    polled(c, 16)  # 8 polls' replies, each counted, the round trip and the wire share moved
    assert told.count == 1
    c.arm()
    c.wait_for(lambda s: s.arm is ArmState.ARMED, DEADLINE)
    assert told.count > 1


def test_every_change_tells_a_view_that_shows_the_traffic(bench: Bench, make_client) -> None:
    c = make_client(bench.url, POLLING)
    c.wait_for(read_backs_known, DEADLINE)
    told = Told()
    c.watch_changes(told, every=True)
    polled(c, 16)
    assert told.count >= 16  # each reply's bytes at least, and each poll sent
    c.watch_changes(None)
    now = told.count
    polled(c, 4)
    assert told.count == now
