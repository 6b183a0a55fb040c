"""The console after an internal error on the link thread: FAULT in words, refusals, q quits."""

from __future__ import annotations

import threading
from typing import Any

import pytest
from textual.pilot import Pilot
from tui_support import armed, badge, drive, fast_app, log_text, say_yes, shown, until

import emulator
from fap_console.protocol import ReplyDecoder
from fap_console.state import ArmState
from fap_console.tui.screens.confirm import UnlockConfirm
from fap_console.tui.screens.ports import PortPicker
from fap_console.tui.widgets.errorlog import ErrorLog

BOARD = "tuifault"


@pytest.fixture
def board() -> Any:
    emulator.forget_board(BOARD)
    yield emulator.get_board(BOARD)
    emulator.forget_board(BOARD)


def test_after_a_fault_the_screen_says_fault_refuses_and_q_quits_at_once(
    board: Any, monkeypatch: pytest.MonkeyPatch
) -> None:
    app = fast_app(f"fapemu://{BOARD}?baud=0")
    failsafe = [bytes([i, v, 0xAA]) for i, v in enumerate(app.config.failsafe)]
    sent_before_q: list[int] = []
    mark_at: list[int] = []

    async def scenario(pilot: Pilot[Any]) -> None:
        await armed(pilot)
        await say_yes(pilot, UnlockConfirm, "u")
        await pilot.press("3", "end")  # the throttle unlocked, to 255
        await until(pilot, lambda: board.commanded[2] == 255, "the throttle at 255")
        mark_at.append(board.request_mark())
        mark = mark_at[0]
        original = ReplyDecoder.feed

        def feed(self: ReplyDecoder, data: bytes) -> Any:
            if threading.current_thread().name == "fap-link":
                raise RuntimeError("injected fault in the reply decoder")
            return original(self, data)

        monkeypatch.setattr(ReplyDecoder, "feed", feed)
        await until(pilot, lambda: badge(app, "link") == "FAULT", "FAULT")
        assert badge(app, "arm") == "DISARMED"
        detail = shown(app.query_one("#mode-detail"))
        assert detail == (
            "FAULT: internal error, failsafe sent (not confirmed); restart the console"
        )
        await until(pilot, lambda: board.requests(mark)[-4:] == failsafe, "the failsafe")
        log = app.query_one(ErrorLog)
        await until(pilot, lambda: "details in " in log_text(log), "the crash file in the log")
        await pilot.press("a")  # no question: refused at once, in one line
        await until(
            pilot,
            lambda: (
                "cannot arm: the console had an internal error (FAULT): restart it" in log_text(log)
            ),
            "the refusal",
        )
        await pilot.press("o")
        assert not isinstance(app.screen, PortPicker)
        assert "cannot switch ports after an internal error" in log_text(log)
        assert app.client.snapshot().arm is ArmState.DISARMED
        sent_before_q.append(len(board.requests(mark)))
        await pilot.press("q")

    drive(app, scenario)
    # q after a FAULT sends nothing more (the minimal path sent the failsafe), so it has no
    # echo to wait for: it quits at once.
    assert sent_before_q and len(board.requests(mark_at[0])) == sent_before_q[0]
    assert board.commanded == app.config.failsafe
