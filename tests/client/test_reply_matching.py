"""Replies matched by type and content: late replies, replies lost inside a window."""

from __future__ import annotations

import pytest
from benches import connected, results_or_errors
from virtual import VirtualBench
from waiting import DEADLINE

from emulator import BoardConfig
from fap_console.client import GUARD_TURNAROUND, ClientCore
from fap_console.config import ConsoleConfig
from fap_console.errors import EchoMismatch, RequestTimeout
from fap_console.events import Problem, Traffic
from fap_console.protocol import (
    FastRead,
    FastReadReply,
    ReadIn,
    ReadInReply,
    Reply,
    ServoEcho,
    SetServo,
    echo_of,
)
from fap_console.scheduler import Origin, Outgoing
from fap_console.state import ErrorKind

QUIET = ConsoleConfig(poll_hz=0, boot_wait=0)  # a board already up: no boot read
VALUES = (11, 22, 33, 44)


def true_or_timeout(frame: object, outcome: Reply | BaseException) -> bool:
    """An outcome the user can trust: the right answer, or an honest timeout."""
    if isinstance(outcome, RequestTimeout):
        return True
    if isinstance(frame, SetServo):
        return outcome == echo_of(frame)
    if isinstance(frame, ReadIn):
        return outcome == ReadInReply(VALUES[frame.index])
    if isinstance(frame, FastRead):
        return outcome == FastReadReply(VALUES[:3])
    return False


def slow_board(latency: float) -> VirtualBench:
    """A 9600-baud board that knows VALUES, then starts answering `latency` s late."""
    v = VirtualBench(QUIET, BoardConfig())
    assert v.ask([SetServo(i + 1, x) for i, x in enumerate(VALUES)]) == [
        ServoEcho(i + 1, x) for i, x in enumerate(VALUES)
    ]
    v.model.injector.set("latency", latency)
    return v


# The default timeout for a 3-byte exchange at 9600 baud is about 269 ms, so
# these replies arrive 0-330 ms after their request has been given up: inside
# the guard, or during the sync read that goes out before the next read.
@pytest.mark.parametrize("latency", [0.27, 0.3, 0.4, 0.6])
def test_a_late_read_reply_is_never_the_next_reads_answer(latency: float) -> None:
    v = slow_board(latency)
    frames = [ReadIn(0), ReadIn(1), ReadIn(2), ReadIn(3), FastRead(), FastRead(), ReadIn(1)]
    outcomes = v.ask(frames)
    assert [true_or_timeout(f, o) for f, o in zip(frames, outcomes, strict=True)] == [True] * 7
    assert v.core.errors.get(ErrorKind.UNMATCHED, 0) >= 1  # the late replies, counted


@pytest.mark.parametrize("latency", [0.3, 0.6])
def test_a_late_echo_is_neither_a_mismatch_nor_the_next_writes_answer(latency: float) -> None:
    v = slow_board(latency)
    frames = [SetServo(1, 11), SetServo(2, 22), SetServo(1, 11), ReadIn(0), ReadIn(1), ReadIn(2)]
    outcomes = v.ask(frames)
    assert not any(isinstance(o, EchoMismatch) for o in outcomes)
    assert [true_or_timeout(f, o) for f, o in zip(frames, outcomes, strict=True)] == [True] * 6
    assert ErrorKind.ECHO_MISMATCH not in v.core.errors
    assert v.core.errors.get(ErrorKind.UNMATCHED, 0) >= 2


def test_after_a_timeout_a_quiet_line_and_a_sync_come_before_the_next_read() -> None:
    v = slow_board(0.3)
    t0 = v.t
    assert all(isinstance(o, RequestTimeout) for o in v.ask([ReadIn(0), ReadIn(1)]))
    tx = [(e.t, e.frame) for e in v.events if isinstance(e, Traffic) and e.dir == "tx"]
    tx = [(t, f) for t, f in tx if t >= t0]
    assert [f for _, f in tx] == [ReadIn(0), FastRead(), ReadIn(1)]
    late = next(e.t for e in v.events if isinstance(e, Traffic) and e.frame == ReadInReply(11))
    timeout = next(e.t for e in v.events if isinstance(e, Problem) and e.t > t0)
    # ReadIn(0)'s late reply came inside the guard after its timeout (so it was
    # counted, not matched), and nothing went out until the line had been quiet
    # for a whole guard after it.
    assert timeout < late < tx[1][0]
    assert tx[1][0] - late >= 2 * 5 * 10 / 9600 + GUARD_TURNAROUND
    assert v.core.errors[ErrorKind.UNMATCHED] >= 1


def test_a_reply_of_the_wrong_type_does_not_consume_the_request() -> None:
    core = ClientCore(QUIET, [].append, "t")
    core.link_up(0.0, 0.0)
    answers: list = []
    frame = SetServo(1, 5)
    core.submit(
        Outgoing(Origin.EXPLICIT, frame, frame.encode(), lambda r, e: answers.append(r or e))
    )
    core.sent(core.service(0.0, 0.0), 0.0, 0.0)
    core.received(ReadInReply(5).encode(), 0.001, 0.001)  # a read reply cannot answer a write
    assert answers == [] and len(core.in_flight) == 1
    assert core.errors == {ErrorKind.UNMATCHED: 1}
    core.received(ServoEcho(1, 5).encode(), 0.002, 0.002)
    assert answers == [ServoEcho(1, 5)]


def test_reply_problems_say_the_frames_in_words_and_hex_never_a_class_name() -> None:
    events: list = []
    core = ClientCore(QUIET, events.append, "t")
    core.link_up(0.0, 0.0)
    answers: list = []
    frame = SetServo(1, 5)
    core.submit(Outgoing(Origin.EXPLICIT, frame, frame.encode(), lambda r, e: answers.append(e)))
    core.sent(core.service(0.0, 0.0), 0.0, 0.0)
    core.received(ReadInReply(51).encode(), 0.001, 0.001)
    core.received(ServoEcho(1, 40).encode(), 0.002, 0.002)
    assert [p.message for p in events if isinstance(p, Problem)] == [
        "got read reply 51 (04 33 AA), which does not answer servo 1 = 5",
        "echo mismatch: sent servo 1 = 5 (00 05 AA), got echo of servo 1 = 40 (00 28 AA)",
    ]
    assert isinstance(answers[0], EchoMismatch) and str(answers[0]).startswith("echo mismatch: ")


def test_an_echo_for_a_later_request_fails_the_earlier_ones_and_matches() -> None:
    core = ClientCore(ConsoleConfig(poll_hz=0, window=3, boot_wait=0), [].append, "t")
    core.link_up(0.0, 0.0)
    answers: dict[int, object] = {}
    for v in (1, 2, 3):
        f = SetServo(1, v)
        core.submit(
            Outgoing(
                Origin.EXPLICIT, f, f.encode(), lambda r, e, v=v: answers.__setitem__(v, r or e)
            )
        )
    core.sent(core.service(0.0, 0.0), 0.0, 0.0)
    core.received(ServoEcho(1, 3).encode(), 0.01, 0.01)  # the echoes of 1 and 2 were lost
    assert answers[3] == ServoEcho(1, 3)
    assert isinstance(answers[1], RequestTimeout) and isinstance(answers[2], RequestTimeout)
    assert "lost" in str(answers[1]) and not core.in_flight
    assert core.errors == {ErrorKind.TIMEOUT: 2}


@pytest.mark.parametrize("window", [2, 4])
def test_a_lost_reply_in_a_window_fails_only_its_own_frame(window: int) -> None:
    v = VirtualBench(ConsoleConfig(poll_hz=0, window=window), BoardConfig(faults={"drop": 10}))
    frames = [SetServo(1, i) for i in range(60)]
    outcomes = v.ask(frames)
    failed = [i for i, o in enumerate(outcomes) if o != echo_of(frames[i])]
    assert failed == list(range(9, 60, 10))
    assert all(isinstance(outcomes[i], RequestTimeout) for i in failed)
    assert ErrorKind.ECHO_MISMATCH not in v.core.errors


# -- the same through fapemu:// -------------------------------------------------------------


def test_fapemu_late_replies_give_no_false_answers(fapemu, make_client) -> None:
    bench = fapemu()
    c = make_client(bench.url)
    c.wait_for(connected, DEADLINE)
    for i, x in enumerate(VALUES):
        assert c.request(SetServo(i + 1, x)) == ServoEcho(i + 1, x)
    bench.board.set_fault("latency", "300ms")
    frames = [SetServo(1, 11), SetServo(2, 22), ReadIn(0), ReadIn(1)]
    outcomes: list[Reply | BaseException] = []
    for f in frames:
        try:
            outcomes.append(c.request(f))
        except (RequestTimeout, EchoMismatch) as e:
            outcomes.append(e)
    assert [true_or_timeout(f, o) for f, o in zip(frames, outcomes, strict=True)] == [True] * 4
    errors = c.snapshot().counters.errors
    assert ErrorKind.ECHO_MISMATCH not in errors and errors[ErrorKind.UNMATCHED] >= 2


@pytest.mark.parametrize("window", [2, 4])
def test_fapemu_drop_in_a_window_fails_only_the_dropped_frames(
    fapemu, make_client, window: int
) -> None:
    c = make_client(fapemu("baud=0&drop=10").url, ConsoleConfig(poll_hz=0, window=window))
    c.wait_for(connected, DEADLINE)
    frames = [SetServo(1 + i % 4, i) for i in range(100)]
    futures = [c.submit(f) for f in frames]
    outcomes = results_or_errors(futures, (RequestTimeout, EchoMismatch))
    failed = [i for i, o in enumerate(outcomes) if o != echo_of(frames[i])]
    assert failed == list(range(9, 100, 10))
    assert all(isinstance(outcomes[i], RequestTimeout) for i in failed)
    assert ErrorKind.ECHO_MISMATCH not in c.snapshot().counters.errors
