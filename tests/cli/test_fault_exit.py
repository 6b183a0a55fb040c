"""Headless commands after an internal error on the link thread: failsafe, exit 70, one line."""

from __future__ import annotations

import itertools
import re
import threading
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

import emulator
from emulator import get_board
from fap_console.config import ConsoleConfig
from fap_console.protocol import ReplyDecoder, SetServo

FAILSAFE = [SetServo(i + 1, v).encode() for i, v in enumerate(ConsoleConfig().failsafe)]
LINE = re.compile(
    r"fap-console: internal error in the link thread: failsafe sent \(not confirmed\); "
    r"details in (\S+)"
)
_names = itertools.count()


@pytest.fixture
def board_name() -> Iterator[str]:
    name = f"fault{next(_names)}"
    yield name
    emulator.forget_board(name)


def _decoder_raises_after(monkeypatch: pytest.MonkeyPatch, replies: int) -> None:
    """The reply decoder raises on the link thread once `replies` chunks were fed."""
    original = ReplyDecoder.feed
    fed = itertools.count()

    def feed(self: ReplyDecoder, data: bytes) -> Any:
        if threading.current_thread().name == "fap-link" and next(fed) >= replies:
            raise RuntimeError("injected fault in the reply decoder")
        return original(self, data)

    monkeypatch.setattr(ReplyDecoder, "feed", feed)


def _crash_file(error_line: str) -> Path:
    match = LINE.fullmatch(error_line)
    assert match, error_line
    path = Path(match.group(1))
    assert "RuntimeError: injected fault in the reply decoder" in path.read_text()
    return path


def test_a_fault_mid_sweep_sends_the_failsafe_and_exits_70(
    cli, board_name: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    board = get_board(board_name)
    _decoder_raises_after(monkeypatch, 100)
    run = cli("sweep", "--port", f"fapemu://{board_name}?baud=0", "--no-record",
              "--servo", "3", "--yes")  # fmt: skip
    assert run.code == 70
    _crash_file(run.error_line())
    # The board's side: the throttle went up, then the four failsafe frames were the last.
    received = board.requests()
    assert any(f[0] == 0x02 and f[1] >= 20 for f in received), "the sweep was under way"
    assert received[-4:] == FAILSAFE
    assert board.commanded == ConsoleConfig().failsafe


def test_a_fault_during_send_exits_70_with_one_line_and_json(
    cli, board_name: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    board = get_board(board_name)
    _decoder_raises_after(monkeypatch, 0)
    run = cli("send", "--port", f"fapemu://{board_name}?baud=0", "--no-record", "--json",
              "1", "200")  # fmt: skip
    assert run.code == 70
    _crash_file(run.error_line())
    assert '"ok": false' in run.out and "internal error in the link thread" in run.out
    assert board.requests() == [SetServo(1, 200).encode(), *FAILSAFE]
