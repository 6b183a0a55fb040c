"""Headless commands after an internal error on the link thread: failsafe, exit 70, one line."""

from __future__ import annotations

import concurrent.futures
import re
import threading
from pathlib import Path
from typing import Any

import pytest

from emulator import get_board
from fap_console.capture.records import CaptureWriter
from fap_console.client import ClientCore
from fap_console.config import ConsoleConfig
from fap_console.protocol import ReplyDecoder, SetServo

FAILSAFE = [SetServo(i + 1, v).encode() for i, v in enumerate(ConsoleConfig().failsafe)]
LINE = re.compile(
    r"fap-console: internal error in the link thread: failsafe sent \(not confirmed\); "
    r"details in (\S+)"
)
POINTS: dict[str, tuple[Any, str]] = {
    "the reply decoder": (ReplyDecoder, "feed"),
    "the core's service": (ClientCore, "service"),
    "the capture write": (CaptureWriter, "write"),
    "a done-callback": (concurrent.futures.Future, "set_result"),  # an Outgoing.done's
}


def _raises_after(monkeypatch: pytest.MonkeyPatch, point: str, calls: int) -> None:
    """`point` raises on the link thread once it was called `calls` times there (the reply
    decoder: once it was fed `calls` frames' worth of bytes, since one read may hold many
    frames: an unpaced board on a loaded machine answered a whole sweep in under 100 reads)."""
    cls, name = POINTS[point]
    original = getattr(cls, name)
    seen = 0

    def patched(*args: Any, **kwargs: Any) -> Any:
        nonlocal seen
        if threading.current_thread().name == "fap-link":
            if seen >= calls:
                raise RuntimeError(f"injected fault in {point}")
            seen += max(1, len(args[1]) // 3) if cls is ReplyDecoder else 1
        return original(*args, **kwargs)

    monkeypatch.setattr(cls, name, patched)


def _crash_file(error_line: str, point: str = "the reply decoder") -> Path:
    match = LINE.fullmatch(error_line)
    assert match, error_line
    path = Path(match.group(1))
    assert f"RuntimeError: injected fault in {point}" in path.read_text()
    return path


@pytest.mark.parametrize("point", list(POINTS))
def test_a_fault_mid_sweep_sends_the_failsafe_and_exits_70(
    cli, board_name: str, monkeypatch: pytest.MonkeyPatch, point: str, tmp_path: Path
) -> None:
    board = get_board(board_name)
    _raises_after(monkeypatch, point, 100)
    run = cli("sweep", "--port", f"fapemu://{board_name}?baud=0", "--record",
              str(tmp_path / "capture.jsonl"), "--servo", "3", "--yes")  # fmt: skip
    assert run.code == 70
    _crash_file(run.error_line(), point)
    # The board's side: the throttle went up, then the four failsafe frames were the last.
    received = board.requests()
    assert any(f[0] == 0x02 and f[1] >= 20 for f in received), "the sweep was under way"
    assert received[-4:] == FAILSAFE
    assert board.commanded == ConsoleConfig().failsafe


def test_a_fault_during_send_exits_70_with_one_line_and_json(
    cli, board_name: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    board = get_board(board_name)
    _raises_after(monkeypatch, "the reply decoder", 0)
    run = cli("send", "--port", f"fapemu://{board_name}?baud=0", "--no-record", "--json",
              "--boot-wait", "0", "1", "200")  # fmt: skip
    assert run.code == 70
    _crash_file(run.error_line())
    assert '"ok": false' in run.out and "internal error in the link thread" in run.out
    assert board.requests() == [SetServo(1, 200).encode(), *FAILSAFE]
