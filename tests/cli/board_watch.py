"""Watching an in-process fapemu:// board from a thread of the test, as a person at it would."""

from __future__ import annotations

from waiting import wait_for

from emulator import Board


def requests_served(board: Board) -> int:
    return int(board.status()["counters"]["requests"])


def wait_for_requests(board: Board, count: int, timeout: float) -> None:
    """Until `board` has served `count` requests (AssertionError after `timeout` s)."""
    wait_for(lambda: requests_served(board) >= count, f"{count} requests served", timeout)
