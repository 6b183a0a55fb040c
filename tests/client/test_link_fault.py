"""An internal error on the link thread ends in the failsafe, FAULT on screen, a crash file.

Each fault is a real component made to raise (the reply decoder, the core's
service(), the capture writer, an explicit request's done-callback) while the
client talks to an emulated board; what reached the board is read from the
board's own record of the requests it decoded.
"""

from __future__ import annotations

import concurrent.futures
import threading
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest
from benches import FapemuBench, connected, wait_until
from waiting import DEADLINE

from fap_console.capture import CaptureWriter
from fap_console.client import BoardClient, ClientCore, facade, faults
from fap_console.config import ConsoleConfig
from fap_console.errors import LinkDown
from fap_console.events import LinkChanged, Problem
from fap_console.protocol import ReadIn, ReplyDecoder, SetServo
from fap_console.state import ArmState, ErrorKind, LinkState

CONFIG = ConsoleConfig(poll_hz=20)
FAILSAFE = [SetServo(i + 1, v).encode() for i, v in enumerate(CONFIG.failsafe)]


class Trigger:
    """Makes a patched component raise on the link thread once `fire()` was called."""

    def __init__(self) -> None:
        self.armed = threading.Event()

    def fire(self) -> None:
        self.armed.set()

    def check(self, where: str) -> None:
        if self.armed.is_set() and threading.current_thread().name == "fap-link":
            raise RuntimeError(f"injected fault in {where}")


@pytest.fixture
def trigger() -> Trigger:
    return Trigger()


def _wrap(cls: Any, name: str, trigger: Trigger, where: str) -> Callable[..., Any]:
    original = getattr(cls, name)

    def patched(*args: Any, **kwargs: Any) -> Any:
        trigger.check(where)
        return original(*args, **kwargs)

    return patched


POINTS: dict[str, tuple[Any, str]] = {
    "decoder": (ReplyDecoder, "feed"),
    "service": (ClientCore, "service"),
    "capture": (CaptureWriter, "write"),
    # An explicit request's Outgoing.done sets its future's result.
    "done-callback": (concurrent.futures.Future, "set_result"),
}


@pytest.fixture(params=list(POINTS))
def point(
    request: pytest.FixtureRequest, trigger: Trigger, monkeypatch: pytest.MonkeyPatch
) -> Iterator[str]:
    cls, name = POINTS[request.param]
    monkeypatch.setattr(cls, name, _wrap(cls, name, trigger, request.param))
    yield request.param


def _moved_and_armed(c: BoardClient) -> None:
    c.arm()
    c.wait_for(lambda s: s.arm is ArmState.ARMED and s.servos[2].acknowledged == 0, DEADLINE)
    c.set_servo(3, 200)  # the throttle up
    c.set_servo(1, 40)
    c.wait_for(
        lambda s: s.servos[2].acknowledged == 200 and s.servos[0].acknowledged == 40, DEADLINE
    )


def _armed_and_moved(
    fapemu: Callable[..., FapemuBench], make_client: Callable[..., BoardClient]
) -> tuple[FapemuBench, BoardClient]:
    """A client on a fast board, connected, armed, the throttle up and servo 1 moved."""
    bench = fapemu("baud=0")
    c = make_client(bench.url, CONFIG)
    c.wait_for(connected, DEADLINE)
    _moved_and_armed(c)
    return bench, c


@pytest.fixture(autouse=True)
def _endless_close_wait(monkeypatch: pytest.MonkeyPatch) -> None:
    """close()'s bounded wait for the failsafe's echoes made longer than any test: a close
    that waits for it instead of returning once the failsafe is out fails, on any machine."""
    monkeypatch.setattr(facade, "CLOSE_FAILSAFE_WAIT", 100 * DEADLINE)
    monkeypatch.setattr(faults, "CLOSE_FAILSAFE_WAIT", 100 * DEADLINE)


def _closed_at_once(c: BoardClient) -> str | None:
    """`c.close()`, which must not wait out its bounded wait; the line it closed with."""
    result: list[str | None] = []
    closer = threading.Thread(target=lambda: result.append(c.close()), daemon=True)
    closer.start()
    closer.join(DEADLINE)
    assert result, "close() waited for the failsafe's echoes after the fault"
    return result[0]


def _crash_file(c: BoardClient) -> Path:
    fault = c.fault
    assert fault is not None and fault.crash_path is not None
    return fault.crash_path


@pytest.mark.parametrize("phase", ["disarmed", "armed"])
def test_an_internal_error_sends_the_failsafe_and_shows_fault(
    phase: str, point: str, trigger: Trigger, fapemu, make_client, tmp_path: Path
) -> None:
    bench = fapemu("baud=0")
    c = make_client(bench.url, CONFIG, record=tmp_path / "capture.jsonl")
    c.wait_for(connected, DEADLINE)
    if phase == "armed":
        _moved_and_armed(c)
        assert bench.board.commanded == (40, 128, 200, 128)
    mark = bench.board.request_mark()
    trigger.fire()
    pending = c.submit(ReadIn(0))  # traffic for every point, and a request that must not hang

    snap = c.wait_for(lambda s: s.link is LinkState.FAULT, DEADLINE)
    assert snap.link_detail == "internal error, failsafe sent (not confirmed)"
    assert snap.arm is ArmState.DISARMED
    assert snap.counters.error_count(ErrorKind.INTERNAL) == 1
    # The board's side: the four failsafe frames came after the fault, and are the last.
    wait_until(lambda: bench.board.requests(mark)[-4:] == FAILSAFE, DEADLINE, "the failsafe frames")
    assert bench.board.commanded == CONFIG.failsafe
    with pytest.raises(LinkDown, match="internal error in the link thread"):
        pending.result(timeout=2)

    crash = _crash_file(c)
    text = crash.read_text()
    assert f"RuntimeError: injected fault in {point}" in text and "Traceback" in text
    _, events = c.events_since(0)
    assert any(
        isinstance(e, Problem) and e.kind is ErrorKind.INTERNAL and str(crash) in e.message
        for e in events
    )
    assert any(isinstance(e, LinkChanged) and e.state is LinkState.FAULT for e in events)

    # Refused until restarted, with the reason; nothing of it reaches the board.
    c.arm()
    assert c.set_servo(3, 255) is False
    assert c.snapshot().arm is ArmState.DISARMED
    _, events = c.events_since(0)
    refusals = [e.message for e in events if isinstance(e, Problem) and e.kind is ErrorKind.REFUSED]
    assert refusals[-2:] == [
        "cannot arm: the console had an internal error (FAULT): restart it",
        "servo 3 = 255 not sent: the console had an internal error (FAULT): restart it",
    ]

    line = _closed_at_once(c)
    assert line == (
        f"internal error in the link thread: failsafe sent (not confirmed); details in {crash}"
    )
    assert bench.board.requests(mark)[-4:] == FAILSAFE  # close sent nothing after it


def test_a_fault_mid_sweep_of_explicit_requests_fails_them_at_once(
    trigger: Trigger, monkeypatch: pytest.MonkeyPatch, fapemu, make_client
) -> None:
    monkeypatch.setattr(ReplyDecoder, "feed", _wrap(ReplyDecoder, "feed", trigger, "decoder"))
    bench = fapemu("baud=0")
    c = make_client(bench.url, ConsoleConfig(poll_hz=0, window=4))
    c.wait_for(connected, DEADLINE)
    futures = [c.submit(SetServo(3, v)) for v in range(0, 256)]
    futures[10].result(timeout=5)
    trigger.fire()
    _, not_done = concurrent.futures.wait(futures, timeout=2)
    assert not not_done, "requests left hanging after the fault"
    assert isinstance(futures[-1].exception(), LinkDown)
    assert c.snapshot().link is LinkState.FAULT
    assert "injected fault in decoder" in _crash_file(c).read_text()
    wait_until(lambda: bench.board.requests()[-4:] == FAILSAFE, DEADLINE, "the failsafe frames")
    assert bench.board.commanded == CONFIG.failsafe
    _closed_at_once(c)


def test_a_core_whose_snapshot_raises_shows_fault_and_the_link_sends_the_failsafe(
    monkeypatch: pytest.MonkeyPatch, fapemu, make_client
) -> None:
    bench, c = _armed_and_moved(fapemu, make_client)

    def broken(self: ClientCore, now: float, capture_path: str | None) -> Any:
        raise RuntimeError("snapshot exploded")

    monkeypatch.setattr(ClientCore, "snapshot", broken)
    # The next change (a poll) makes the client ask the core; it never raises to the view.
    wait_until(lambda: c.snapshot().link is LinkState.FAULT, DEADLINE, "FAULT")
    assert c.snapshot().arm is ArmState.DISARMED
    c.wait_for(lambda s: s.link_detail.endswith("failsafe sent (not confirmed)"), 3)
    wait_until(lambda: bench.board.commanded == CONFIG.failsafe, DEADLINE, "the failsafe values")
    assert bench.board.requests()[-4:] == FAILSAFE
    assert "RuntimeError: snapshot exploded" in _crash_file(c).read_text()
    _closed_at_once(c)


def test_a_core_whose_close_failsafe_raises_still_gets_the_failsafe_out(
    monkeypatch: pytest.MonkeyPatch, fapemu, make_client
) -> None:
    bench, c = _armed_and_moved(fapemu, make_client)

    def broken(self: ClientCore, *args: Any, **kwargs: Any) -> None:
        raise RuntimeError("stop exploded")

    monkeypatch.setattr(ClientCore, "close_failsafe", broken)
    line = _closed_at_once(c)  # never raises
    assert line is not None and line.startswith("internal error in the link thread: failsafe sent")
    assert bench.board.commanded == CONFIG.failsafe
    assert bench.board.requests()[-4:] == FAILSAFE


def test_a_fault_with_the_port_closed_sends_nothing_and_says_so(
    monkeypatch: pytest.MonkeyPatch, trigger: Trigger, fapemu, make_client
) -> None:
    monkeypatch.setattr(ClientCore, "link_down", _wrap(ClientCore, "link_down", trigger, "down"))
    bench, c = _armed_and_moved(fapemu, make_client)
    mark = bench.board.request_mark()
    trigger.fire()
    bench.board.unplug()  # the link thread closes the port, then link_down raises
    snap = c.wait_for(lambda s: s.link is LinkState.FAULT, DEADLINE)
    assert snap.link_detail == "internal error, nothing sent: the port was not open"
    bench.board.replug()
    line = c.close()
    assert line is not None and "failsafe sent" not in line
    assert "nothing sent: the port was not open" in line
    assert bench.board.requests(mark) == []


def test_a_fault_while_the_close_failsafe_goes_out_still_closes_at_once(
    trigger: Trigger, monkeypatch: pytest.MonkeyPatch, fapemu, make_client
) -> None:
    monkeypatch.setattr(ReplyDecoder, "feed", _wrap(ReplyDecoder, "feed", trigger, "decoder"))
    bench, c = _armed_and_moved(fapemu, make_client)
    trigger.fire()  # the first echo of close()'s failsafe makes the decoder raise
    line = _closed_at_once(c)
    assert line is not None and line.startswith("internal error in the link thread: failsafe sent")
    assert bench.board.requests()[-4:] == FAILSAFE
    assert bench.board.commanded == CONFIG.failsafe
