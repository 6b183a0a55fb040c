"""A bad board or line: silence, wrong echoes, garbage, corrupted, split and late replies."""

from __future__ import annotations

import contextlib
import os
import re
import threading
import tty
from collections.abc import Callable, Iterator

import pytest
from benches import connected, results_or_errors
from waiting import DEADLINE

from fap_console.config import ConsoleConfig
from fap_console.errors import CorruptReply, EchoMismatch, RequestTimeout
from fap_console.events import Problem
from fap_console.protocol import ReadIn, ReadInReply, RequestDecoder, ServoEcho, SetServo
from fap_console.state import ErrorKind, LinkState


def test_a_silent_board_times_out_in_bounded_time(fapemu, make_client) -> None:
    c = make_client(fapemu("drop=all").url)
    c.wait_for(connected, DEADLINE)
    with pytest.raises(RequestTimeout, match="no answer to servo 1 = 5 within") as raised:
        c.request(SetServo(1, 5))
    # Longer than any healthy round trip at 9600 baud (6.25 ms), and under a second: the
    # timeout the request waited, as the error says it.
    found = re.search(r"within (\d+) ms", str(raised.value))
    assert found and 100 < int(found[1]) < 1000, raised.value
    assert c.snapshot().counters.error_count(ErrorKind.TIMEOUT) == 1


def test_silence_makes_the_link_no_response_and_an_answer_clears_it(fapemu, make_client) -> None:
    bench = fapemu("drop=all")
    c = make_client(bench.url, ConsoleConfig(poll_hz=10))
    s = c.wait_for(lambda s: s.link is LinkState.NO_RESPONSE, DEADLINE)
    assert "does not answer" in s.link_detail
    bench.board.clear_faults()
    s = c.wait_for(lambda s: s.link is LinkState.CONNECTED, DEADLINE)
    # The first reply that answers clears it (a read-back of some servo).
    assert s.link_detail == "" and any(v.readback is not None for v in s.servos)


@pytest.fixture
def scripted_board() -> Iterator[Callable[[Callable[[object], bytes]], str]]:
    """A real pty whose far end answers each request with `answer(request)` (a broken board)."""
    stop = threading.Event()
    fds: list[int] = []

    def make(answer: Callable[[object], bytes]) -> str:
        master, slave = os.openpty()
        fds.extend((master, slave))
        tty.setraw(master)
        tty.setraw(slave)
        os.set_blocking(master, False)

        def serve() -> None:
            decoder = RequestDecoder()
            while not stop.is_set():
                try:
                    data = os.read(master, 256)
                except BlockingIOError:
                    stop.wait(0.001)
                    continue
                except OSError:
                    return
                for request in decoder.feed(data):
                    os.write(master, answer(request))

        threading.Thread(target=serve, daemon=True).start()
        return os.ttyname(slave)

    yield make
    stop.set()
    for fd in fds:
        os.close(fd)


def test_an_echo_that_differs_is_an_error(scripted_board, make_client) -> None:
    def wrong_echo(req: object) -> bytes:
        assert isinstance(req, SetServo)
        return ServoEcho(req.servo, (req.value + 1) % 256).encode()

    c = make_client(scripted_board(wrong_echo))
    c.wait_for(connected, DEADLINE)
    with pytest.raises(EchoMismatch) as e:
        c.request(SetServo(2, 40))
    assert e.value.sent == SetServo(2, 40) and e.value.received == ServoEcho(2, 41)
    assert "sent servo 2 = 40" in str(e.value) and "\n" not in str(e.value)
    s = c.snapshot()
    assert s.counters.error_count(ErrorKind.ECHO_MISMATCH) == 1
    assert s.servos[1].acknowledged is None  # a wrong echo acknowledges nothing
    _, events = c.events_since(0)
    assert any(isinstance(ev, Problem) and ev.kind is ErrorKind.ECHO_MISMATCH for ev in events)


def test_a_reply_that_matches_no_request_is_counted_not_fatal(scripted_board, make_client) -> None:
    def two_replies(req: object) -> bytes:
        # An extra read reply after each echo: nobody asked for it.
        return ServoEcho(1, 1).encode() + ReadInReply(9).encode()

    c = make_client(scripted_board(two_replies))
    c.wait_for(connected, DEADLINE)
    assert c.request(SetServo(1, 1)) == ServoEcho(1, 1)
    c.wait_for(lambda s: s.counters.error_count(ErrorKind.UNMATCHED) == 1, DEADLINE)
    assert c.request(SetServo(1, 1)) == ServoEcho(1, 1)


def test_garbage_before_replies_is_skipped_and_counted(fapemu, make_client) -> None:
    c = make_client(fapemu("garbage=3").url)
    c.wait_for(connected, DEADLINE)
    for i in range(5):
        assert c.request(SetServo(1, i)) == ServoEcho(1, i)
    counters = c.snapshot().counters
    # Counted like every other kind, in events (runs); the bytes are counted apart.
    assert counters.error_count(ErrorKind.GARBAGE) == 5 and counters.garbage_bytes == 15


def test_after_a_corrupted_reply_the_next_exchange_starts_clean(fapemu, make_client) -> None:
    # Every 2nd reply has a bad checksum. Its leftover bytes (05 55: the start of
    # a 5-byte frame) must not be glued to the next echo.
    c = make_client(fapemu("corrupt=2").url)
    c.wait_for(connected, DEADLINE)
    results = []
    for i in range(4):
        try:
            results.append(c.request(SetServo(1, i)))
        except RequestTimeout:
            results.append(None)
    assert results == [ServoEcho(1, 0), None, ServoEcho(1, 2), None]
    counters = c.snapshot().counters
    errors = counters.errors
    assert errors[ErrorKind.CORRUPT_REPLY] == 2
    assert ErrorKind.ECHO_MISMATCH not in errors and ErrorKind.UNMATCHED not in errors


def test_each_corrupted_reply_is_reported_once_as_a_corrupted_reply(fapemu, make_client) -> None:
    # fault corrupt 3: every 3rd reply has a bad checksum. Its 3 bytes are one
    # corrupted reply: one CORRUPT_REPLY, not also a "skipped 3 bytes" garbage run.
    c = make_client(fapemu("corrupt=3").url)
    c.wait_for(connected, DEADLINE)
    for i in range(6):
        with contextlib.suppress(RequestTimeout):
            c.request(ReadIn(i % 4))
    counters = c.snapshot().counters
    assert counters.errors == {ErrorKind.CORRUPT_REPLY: 2}
    assert counters.garbage_bytes == 6  # documented: a corrupted reply's bytes are counted here
    _, events = c.events_since(0)
    problems = [e for e in events if isinstance(e, Problem)]
    assert [p.kind for p in problems] == [ErrorKind.CORRUPT_REPLY] * 2
    for p in problems:
        assert "bad checksum" in p.message and "\n" not in p.message
        assert p.message.endswith("(04 00 55)")


def test_garbage_before_a_good_reply_is_still_garbage(fapemu, make_client) -> None:
    c = make_client(fapemu("garbage=2").url)
    c.wait_for(connected, DEADLINE)
    assert c.request(ReadIn(0)) == ReadInReply(0)
    _, events = c.events_since(0)
    problems = [(e.kind, e.message) for e in events if isinstance(e, Problem)]
    assert problems == [(ErrorKind.GARBAGE, "skipped 2 bytes: 3c 99")]


def test_a_reply_with_a_bad_checksum_is_reported_as_such(fapemu, make_client) -> None:
    c = make_client(fapemu("corrupt=2").url)
    c.wait_for(connected, DEADLINE)
    assert c.request(ReadIn(0)) == ReadInReply(0)
    with pytest.raises(CorruptReply) as e:
        c.request(SetServo(1, 7))
    msg = str(e.value)
    assert "reply had a bad checksum (00 07 55)" in msg and "\n" not in msg
    assert "may still take effect" in msg  # it was a write
    assert isinstance(e.value, RequestTimeout)  # callers that catch timeouts still do
    errors = c.snapshot().counters.errors
    assert errors[ErrorKind.CORRUPT_REPLY] == 1 and ErrorKind.TIMEOUT not in errors
    assert c.snapshot().link is LinkState.CONNECTED  # the board is answering
    _, events = c.events_since(0)
    assert any(
        isinstance(ev, Problem)
        and ev.kind is ErrorKind.CORRUPT_REPLY
        and "bad checksum" in ev.message
        for ev in events
    )


def test_a_timeout_says_no_reply_and_a_write_may_still_take_effect(fapemu, make_client) -> None:
    c = make_client(fapemu("drop=all").url)
    c.wait_for(connected, DEADLINE)
    with pytest.raises(RequestTimeout) as e:
        c.request(SetServo(2, 9))
    assert "no reply" in str(e.value) and "may still take effect" in str(e.value)
    with pytest.raises(RequestTimeout) as e:
        c.request(ReadIn(1))
    assert "no reply" in str(e.value) and "take effect" not in str(e.value)
    assert not isinstance(e.value, CorruptReply)


@pytest.mark.parametrize("window", [1, 2])
def test_corrupted_replies_in_a_stream_fail_only_their_frames(
    fapemu, make_client, window: int
) -> None:
    c = make_client(fapemu("baud=0&corrupt=10").url, ConsoleConfig(poll_hz=0, window=window))
    c.wait_for(connected, DEADLINE)
    frames = [SetServo(1, i) for i in range(40)]
    futures = [c.submit(f) for f in frames]
    outcomes = results_or_errors(futures, RequestTimeout)
    failed = [i for i, o in enumerate(outcomes) if o != ServoEcho(1, i)]
    assert failed == [9, 19, 29, 39]
    assert all(isinstance(outcomes[i], CorruptReply) for i in failed)
    errors = c.snapshot().counters.errors
    assert errors[ErrorKind.CORRUPT_REPLY] == 4 and ErrorKind.TIMEOUT not in errors


def test_split_replies_are_reassembled(bench_split_url: str, make_client) -> None:
    c = make_client(bench_split_url)
    c.wait_for(connected, 10)
    for i in range(4):
        assert c.request(ReadIn(i)) == ReadInReply(0)
    assert c.snapshot().rtt.last > 0.004  # the 2 ms gaps really were there


@pytest.fixture(params=["fapemu", pytest.param("pty", marks=pytest.mark.pty)])
def bench_split_url(request: pytest.FixtureRequest, fapemu, pty_emulator) -> str:
    if request.param == "fapemu":
        return fapemu("split=2ms").url
    return pty_emulator("--split", "2ms").url


def test_a_late_reply_is_unmatched_and_the_link_goes_on(fapemu, make_client) -> None:
    bench = fapemu("latency=600ms")
    c = make_client(bench.url)
    c.wait_for(connected, DEADLINE)
    with pytest.raises(RequestTimeout):
        c.request(SetServo(3, 7))
    c.wait_for(lambda s: s.counters.error_count(ErrorKind.UNMATCHED) == 1, DEADLINE)
    bench.board.clear_faults()
    assert c.request(SetServo(3, 8)) == ServoEcho(3, 8)
