"""Watching an in-process fapemu:// board from a thread of the test, as a person at it would."""

from __future__ import annotations

import time

from emulator import Board


def requests_served(board: Board) -> int:
    return int(board.status()["counters"]["requests"])


def wait_for_requests(board: Board, count: int, deadline: float) -> None:
    """Until `board` has served `count` requests, or `deadline` (time.monotonic) passed."""
    while requests_served(board) < count and time.monotonic() < deadline:
        time.sleep(0.002)  # watching another thread's progress: no event to wait on
