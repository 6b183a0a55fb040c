"""Every command through the client, on the in-process board and on a real pseudo-terminal."""

from __future__ import annotations

import pytest
from benches import Bench, connected
from waiting import DEADLINE

from fap_console.errors import NotSent
from fap_console.preflight.probes import MANUAL, Hands
from fap_console.protocol import (
    ErrorCode,
    ErrorReply,
    FastRead,
    FastReadReply,
    FastWrite,
    FastWriteEcho,
    ReadIn,
    ReadInReply,
    ServoEcho,
    SetServo,
)
from fap_console.state import Control, ErrorKind


def test_every_command_in_auto(bench: Bench, make_client) -> None:
    c = make_client(bench.url)
    c.wait_for(connected, 10)
    for servo in range(1, 5):
        assert c.request(SetServo(servo, 0x10 * servo)) == ServoEcho(servo, 0x10 * servo)
    assert bench.commanded() == (0x10, 0x20, 0x30, 0x40)
    for index in range(4):
        assert c.request(ReadIn(index)) == ReadInReply(0x10 * (index + 1))
    assert c.request(FastWrite((7, 8, 9))) == FastWriteEcho((7, 8, 9))
    assert c.request(FastRead()) == FastReadReply((7, 8, 9))
    s = c.snapshot()
    assert [v.acknowledged for v in s.servos] == [7, 8, 9, 0x40]
    assert [v.readback for v in s.servos] == [7, 8, 9, 0x40]
    assert s.control is Control.AUTOPILOT
    assert s.rtt.count == 10 and s.rtt.p99 is not None and s.rtt.p99 < 0.25
    assert (s.counters.tx_frames, s.counters.rx_frames) == (10, 10)
    assert s.counters.tx_bytes == s.counters.rx_bytes == 8 * 3 + 2 * 5
    assert s.counters.errors == {}


def test_error_paths_return_error_replies_as_values(bench: Bench, make_client) -> None:
    c = make_client(bench.url)
    c.wait_for(connected, 10)
    assert c.request_raw(bytes([0x00, 0x3A, 0x00])) == ErrorReply(ErrorCode.CHECKSUM)
    assert c.request_raw(bytes([0x07, 0x00, 0xAA])) == ErrorReply(ErrorCode.GENERAL)
    assert c.request_raw(bytes([0x04, 0x04, 0xAA])) == ErrorReply(ErrorCode.GENERAL)
    # A raw frame that is a valid request is that request, echo checked.
    assert c.request_raw(SetServo(2, 9).encode()) == ServoEcho(2, 9)
    errors = c.snapshot().counters.errors
    assert errors == {ErrorKind.CHECKSUM: 1, ErrorKind.GENERAL: 2}


def test_manual_refuses_writes_and_reads_the_sticks(bench: Bench, make_client) -> None:
    c = make_client(bench.url)
    c.wait_for(connected, 10)
    assert c.request(SetServo(1, 5)) == ServoEcho(1, 5)
    bench.set_mode("manual")
    assert c.request(SetServo(1, 0x3A)) == ErrorReply(ErrorCode.SAFETY_PILOT)
    assert c.request(FastWrite((1, 2, 3))) == ErrorReply(ErrorCode.SAFETY_PILOT)
    assert c.request(FastRead()) == FastReadReply((11, 22, 33))
    assert c.request(ReadIn(3)) == ReadInReply(44)
    s = c.snapshot()
    assert s.control is Control.SAFETY_PILOT
    assert s.counters.error_count(ErrorKind.SAFETY_PILOT) == 2
    assert [ch.control for ch in s.control_timeline] == [Control.AUTOPILOT, Control.SAFETY_PILOT]
    assert bench.commanded()[0] == 5  # the refused command changed nothing


@pytest.mark.parametrize("window", [1, 2, 4])
def test_pipelined_requests_are_answered_in_order(fapemu, make_client, window: int) -> None:
    from fap_console.config import ConsoleConfig

    c = make_client(fapemu("baud=0").url, ConsoleConfig(poll_hz=0, window=window))
    c.wait_for(connected, DEADLINE)
    futures = [c.submit(SetServo(1 + i % 4, i)) for i in range(200)]
    assert [f.result(5) for f in futures] == [ServoEcho(1 + i % 4, i) for i in range(200)]


def test_a_client_can_start_with_polling_off(fapemu, make_client) -> None:
    from fap_console.config import ConsoleConfig
    from fap_console.events import Traffic

    c = make_client(fapemu().url, ConsoleConfig(poll_hz=50), polling=False)
    s = c.wait_for(connected, DEADLINE)
    assert s.polling is False and s.poll_hz == 50
    assert c.request(SetServo(1, 3)) == ServoEcho(1, 3)
    _, events = c.events_since(0)
    sent = [e.frame for e in events if isinstance(e, Traffic) and e.dir == "tx"]
    assert sent == [SetServo(1, 3)]  # not one read-back poll before it
    c.set_polling(True)
    c.wait_for(lambda s: s.servos[0].readback == 3, DEADLINE)


def test_a_probe_refused_in_manual_is_an_answer_it_asked_for(fapemu, make_client) -> None:
    """The pre-flight finds MANUAL by a probe's 0xFE (issue 20 item 6): counted apart from
    the board's errors; the same refusal to a plain command is one."""
    c = make_client(fapemu("mode=manual&rc=11,22,33,44").url)
    c.wait_for(connected, DEADLINE)
    hands = Hands(c)
    hands.held[0], hands.read_at = 11, c.read_mark  # as if read from the board just now
    assert hands.probe(1) == MANUAL
    counters = c.snapshot().counters
    assert counters.expected == {ErrorKind.SAFETY_PILOT: 1}
    assert counters.error_count(ErrorKind.SAFETY_PILOT) == 0
    assert c.request(SetServo(1, 11)) == ErrorReply(ErrorCode.SAFETY_PILOT)
    assert c.snapshot().counters.error_count(ErrorKind.SAFETY_PILOT) == 1


def test_a_probe_read_before_a_failsafe_is_not_sent(bench: Bench, make_client) -> None:
    """The pre-flight's probe re-sends what the board held when it was read; a STOP since
    then put the failsafe values there, and the old value would move the servo away from
    them (seen: the console's STOP mid-switch-step, then a probe drove servo 1 from its
    failsafe 128 back to 0). The client refuses it, in the same lock as the STOP: nothing
    is sent, and the board keeps the failsafe."""
    c = make_client(bench.url)
    c.wait_for(connected, DEADLINE)
    assert c.request(SetServo(1, 0)) == ServoEcho(1, 0)
    hands = Hands(c)
    hands.learn_held()
    assert hands.held[0] == 0
    assert hands.probe(1) == "AUTO"  # read since the last failsafe: sent, moves nothing
    c.stop()
    # All four failsafe frames answered: servo 1's echo alone left the others going out
    # while the count below was taken (1 run in 6-8 under load).
    failsafe = tuple(c.config.failsafe)
    c.wait_for(
        lambda s: not s.failsafe_owed and tuple(v.acknowledged for v in s.servos) == failsafe,
        DEADLINE,
    )
    sent = c.snapshot().counters.tx_frames
    with pytest.raises(NotSent, match="servo 1 = 0 not sent: a failsafe went out"):
        hands.probe(1)
    assert c.snapshot().counters.tx_frames == sent
    assert bench.commanded()[0] == c.config.failsafe[0]
    hands.learn_held()  # read again: the failsafe value is what it re-sends now
    assert hands.held[0] == c.config.failsafe[0] and hands.probe(1) == "AUTO"


def test_the_pre_flights_read_waits_for_an_owed_failsafe(bench: Bench, make_client) -> None:
    """Values read while a failsafe is owed may be the ones it replaces, and the client
    refuses to re-send them; so the check's read waits for the debt to be paid (a disarm
    just before, a reconnect) and then probes with the failsafe's values."""
    c = make_client(bench.url)
    c.wait_for(connected, DEADLINE)
    assert c.request(SetServo(1, 0)) == ServoEcho(1, 0)
    hands = Hands(c)
    c.stop()
    assert c.snapshot().failsafe_owed  # asked for, not paid yet: 25 ms of wire at 9600
    assert hands.learn_held() == "AUTO"
    assert hands.held[0] == c.config.failsafe[0]
    assert bench.commanded()[0] == c.config.failsafe[0]
