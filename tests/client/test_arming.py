"""Arming rules: nothing before arming, failsafe first, STOP ahead of everything, disarm."""

from __future__ import annotations

from collections.abc import Callable

import pytest
from benches import QUIET, FapemuBench, connected
from virtual import VirtualBench
from waiting import DEADLINE

from emulator import BoardConfig, Mode
from fap_console.client import BoardClient
from fap_console.events import ArmChanged, Problem, Traffic
from fap_console.protocol import ReadIn, ServoEcho, SetServo
from fap_console.state import ArmState, Control, ErrorKind, LinkState

FAILSAFE = (128, 128, 0, 128)


def tx_frames(client) -> list:
    _, events = client.events_since(0)
    return [e.frame for e in events if isinstance(e, Traffic) and e.dir == "tx"]


def failsafe_acked(s) -> bool:
    return tuple(v.acknowledged for v in s.servos) == FAILSAFE


def _armed_on(bench: FapemuBench, make_client: Callable[..., BoardClient]) -> BoardClient:
    """A client on `bench`, connected and armed, the failsafe values echoed."""
    c = make_client(bench.url)
    c.wait_for(connected, DEADLINE)
    c.arm()
    c.wait_for(failsafe_acked, DEADLINE)
    return c


def test_disarmed_at_start_and_servo_intents_send_nothing(fapemu, make_client) -> None:
    bench = fapemu()
    c = make_client(bench.url)
    s = c.wait_for(connected, DEADLINE)
    assert s.arm is ArmState.DISARMED
    assert c.set_servo(3, 200) is False
    s = c.snapshot()
    assert s.counters.tx_bytes == 0 and s.servos[2].commanded is None
    assert s.counters.error_count(ErrorKind.REFUSED) == 1
    _, events = c.events_since(0)
    assert [e.message for e in events if isinstance(e, Problem)] == [
        "servo 3 = 200 not sent: console is DISARMED"
    ]
    assert bench.commanded() == (0, 0, 0, 0)


def test_arming_sends_failsafe_before_any_servo_command(fapemu, make_client) -> None:
    bench = fapemu()
    c = make_client(bench.url)
    c.wait_for(connected, DEADLINE)
    assert c.request(SetServo(3, 200)) == ServoEcho(3, 200)  # throttle left high
    c.arm()
    assert c.set_servo(3, 255) is True  # asked at once: still goes after the failsafe
    c.wait_for(lambda s: s.servos[2].acknowledged == 255, DEADLINE)
    assert tx_frames(c)[1:] == [SetServo(i + 1, v) for i, v in enumerate(FAILSAFE)] + [
        SetServo(3, 255)
    ]
    s = c.snapshot()
    assert s.arm is ArmState.ARMED
    assert [v.commanded for v in s.servos] == [128, 128, 255, 128]
    _, events = c.events_since(0)
    assert [e.state for e in events if isinstance(e, ArmChanged)] == [ArmState.ARMED] * 2


def test_disarm_stops_servo_commands(fapemu, make_client) -> None:
    bench = fapemu()
    c = _armed_on(bench, make_client)
    c.set_servo(3, 200)
    c.wait_for(lambda s: s.servos[2].acknowledged == 200, DEADLINE)
    c.disarm()
    assert c.snapshot().arm is ArmState.DISARMED
    assert c.set_servo(1, 1) is False
    # No command is left standing: a disarm sends the failsafe, and it is echoed.
    c.wait_for(lambda s: failsafe_acked(s) and not s.owed, DEADLINE)
    assert bench.commanded() == FAILSAFE


def test_stop_goes_ahead_of_everything_queued_then_disarms(fapemu, make_client) -> None:
    bench = fapemu("latency=30ms")  # a slow board, so requests really queue
    c = _armed_on(bench, make_client)
    reads = [c.submit(ReadIn(i % 4)) for i in range(5)]
    assert c.set_servo(1, 10) is True  # queued behind the reads
    c.stop()
    for f in reads:
        f.result(3)
    s = c.wait_for(failsafe_acked, DEADLINE)
    assert s.arm is ArmState.DISARMED
    after = tx_frames(c)[4:]  # past the arming failsafe
    first_failsafe = after.index(SetServo(1, 128))
    assert first_failsafe <= 1  # only the read already on the wire went before it
    assert after[first_failsafe : first_failsafe + 4] == [
        SetServo(i + 1, v) for i, v in enumerate(FAILSAFE)
    ]
    assert SetServo(1, 10) not in after  # the queued write was dropped, never sent
    assert sum(isinstance(f, ReadIn) for f in after) == 5
    assert bench.commanded() == FAILSAFE


def test_stop_sends_failsafe_even_when_disarmed(fapemu, make_client) -> None:
    bench = fapemu()
    c = make_client(bench.url)
    c.wait_for(connected, DEADLINE)
    c.request(SetServo(3, 250))
    c.stop()
    c.wait_for(failsafe_acked, DEADLINE)
    assert bench.commanded() == FAILSAFE


def test_close_while_armed_sends_failsafe_first(fapemu, make_client) -> None:
    bench = fapemu()
    c = make_client(bench.url)
    c.wait_for(connected, DEADLINE)
    c.arm()
    c.set_servo(3, 240)
    c.wait_for(lambda s: s.servos[2].acknowledged == 240, DEADLINE)
    c.close()
    assert bench.commanded() == FAILSAFE
    assert c.set_servo(3, 250) is False  # nothing reaches the wire after close


def test_bad_servo_intents_are_caller_errors(fapemu, make_client) -> None:
    c = make_client(fapemu().url)
    c.wait_for(connected, DEADLINE)
    c.arm()
    with pytest.raises(ValueError, match="servo must be"):
        c.set_servo(5, 1)
    with pytest.raises(ValueError, match="0-255"):
        c.set_servo(1, 256)


def test_arming_needs_a_link(make_client, tmp_path) -> None:
    c = make_client(str(tmp_path / "no-such-port"), reconnect=False)
    c.wait_for(lambda s: s.link is LinkState.DISCONNECTED, DEADLINE)
    c.arm()
    s = c.snapshot()
    assert s.arm is ArmState.DISARMED and s.counters.error_count(ErrorKind.REFUSED) == 1


def arm_reasons(events: list) -> list[tuple[ArmState, str]]:
    return [(e.state, e.reason) for e in events if isinstance(e, ArmChanged)]


def test_stop_on_a_silent_board_says_the_failsafe_is_not_confirmed() -> None:
    v = VirtualBench(QUIET)
    v.core.arm_now(0.0, 0.0)
    v.run(0.5)
    assert arm_reasons(v.events) == [
        (ArmState.ARMED, "armed: sending failsafe values first"),
        (ArmState.ARMED, "arming: failsafe confirmed by the board"),
    ]
    v.model.injector.set("drop", 1)  # fault drop all
    v.core.stop(v.t, v.t)
    v.run(3.0)
    assert arm_reasons(v.events)[2:6] == [
        (ArmState.DISARMED, "STOP: sending failsafe values"),
        (
            ArmState.DISARMED,
            "STOP: failsafe NOT confirmed by the board (no answer for servo 1, 2, 3, 4)",
        ),
        # The board may still hold the throttle: the failsafe is owed and sent again
        # (once a second; the same outcome again is not said again).
        (
            ArmState.DISARMED,
            "the board may still hold the last commands: "
            "sending the failsafe values before anything else",
        ),
    ]
    assert len(arm_reasons(v.events)) == 5
    assert v.core.failsafe_owed
    v.model.injector.clear()
    v.core.stop(v.t, v.t)
    v.run(0.5)
    assert arm_reasons(v.events)[-1] == (ArmState.DISARMED, "STOP: failsafe confirmed by the board")


def test_arming_while_the_safety_pilot_has_control_says_the_failsafe_was_refused() -> None:
    v = VirtualBench(QUIET, BoardConfig(mode=Mode.MANUAL, rc=(11, 22, 33, 44), rc_given=True))
    v.core.arm_now(0.0, 0.0)
    v.run(0.5)
    assert arm_reasons(v.events) == [
        (ArmState.ARMED, "armed: sending failsafe values first"),
        (
            ArmState.ARMED,
            "arming: failsafe refused by the safety pilot (0xFE): "
            "the servos are where the safety pilot put them",
        ),
    ]
    refused = [e.message for e in v.events if isinstance(e, Problem)]
    assert refused[0] == "board refused failsafe servo 1 = 128: safety pilot has control (0xFE)"
    assert v.core.control is Control.SAFETY_PILOT


def test_close_while_armed_says_where_the_failsafe_went(fapemu, make_client) -> None:
    bench = fapemu()
    c = _armed_on(bench, make_client)
    said = c.close()
    assert said == f"failsafe sent to {bench.url} before closing: confirmed by the board"
    assert c.close() is None  # idempotent
    _, events = c.events_since(0)
    assert arm_reasons(events)[-2:] == [
        (ArmState.DISARMED, f"console closing: sending failsafe values to {bench.url} first"),
        (ArmState.DISARMED, f"failsafe sent to {bench.url} before closing: confirmed by the board"),
    ]


def test_close_on_a_silent_board_says_the_failsafe_is_not_confirmed(fapemu, make_client) -> None:
    bench = fapemu()
    c = _armed_on(bench, make_client)
    bench.fault("drop", "1")
    said = c.close()
    _, events = c.events_since(0)
    state, reason = arm_reasons(events)[-1]
    assert reason == said
    assert reason.startswith(f"failsafe sent to {bench.url} before closing: NOT confirmed")


def test_close_while_disarmed_sends_no_failsafe_and_says_nothing(fapemu, make_client) -> None:
    c = make_client(fapemu().url)
    c.wait_for(connected, DEADLINE)
    assert c.close() is None
    assert c.snapshot().counters.tx_bytes == 0


def test_a_mixed_failsafe_outcome_names_each_servo() -> None:
    from fap_console.client.messages import failsafe_line
    from fap_console.client.safety import Subject
    from fap_console.state import Echoed, Refused, Silence, Unanswered

    mixed = ((0, Echoed()), (1, Refused()), (2, Unanswered(Silence.TIMEOUT)), (3, Echoed()))
    assert failsafe_line(Subject.STOP, mixed) == (
        "STOP: failsafe NOT confirmed by the board "
        "(no answer for servo 3; refused by the safety pilot (0xFE) for servo 2)"
    )
    refused = ((0, Echoed()), (1, Echoed()), (2, Refused()), (3, Refused()))
    assert failsafe_line(Subject.ARMING, refused) == (
        "arming: failsafe refused by the safety pilot (0xFE) for servo 3, 4: "
        "they are where the safety pilot put them"
    )
