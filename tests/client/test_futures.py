"""A request's future is settled outside the client's lock: its callbacks are the caller's code."""

from __future__ import annotations

import threading
from collections.abc import Callable
from concurrent.futures import Future

from waiting import DEADLINE

from fap_console.client import BoardClient
from fap_console.errors import LinkDown, LossKind
from fap_console.protocol import Reply, SetServo
from fap_console.state import LinkState


def test_a_done_callback_can_use_the_client_from_another_thread(
    fapemu: Callable[..., object], make_client: Callable[..., BoardClient]
) -> None:
    """A callback that hands work to another thread which asks the client for its state
    (as a UI's thread does) must not wait on the link thread's lock: it would stall the link."""
    board = fapemu("baud=0")
    c = make_client(board.url)  # type: ignore[attr-defined]
    c.wait_for(lambda s: s.link is LinkState.CONNECTED, DEADLINE)
    answered = threading.Event()
    blocked: list[bool] = []

    def callback(fut: Future[Reply]) -> None:
        other = threading.Thread(target=lambda: (c.snapshot(), answered.set()))
        other.start()
        blocked.append(not answered.wait(1.0))
        other.join(5)

    fut = c.submit(SetServo(1, 100))
    fut.add_done_callback(callback)
    fut.result(timeout=5)
    c.wait_for(lambda s: bool(blocked), DEADLINE)
    assert blocked == [False], "the client's lock was held while the future's callback ran"


def test_a_request_on_a_closed_client_says_why_as_a_kind(
    fapemu: Callable[..., object], make_client: Callable[..., BoardClient]
) -> None:
    board = fapemu("baud=0")
    c = make_client(board.url)  # type: ignore[attr-defined]
    c.close()
    error = c.submit(SetServo(1, 100)).exception(timeout=5)
    assert isinstance(error, LinkDown) and error.kind is LossKind.CLOSED
    assert str(error) == f"client for {c.port} is closed"
