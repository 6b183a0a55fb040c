"""A write whose echo never came is re-sent while armed (latest value wins); a refused one never."""

from __future__ import annotations

import pytest
from virtual import VirtualBench

import fap_console.client.safety
from emulator import BoardConfig, Mode
from fap_console.client import REPLY_MARGIN
from fap_console.client.scheduler import Origin
from fap_console.config import ConsoleConfig
from fap_console.protocol import SetServo
from fap_console.state import Control

POLLING = ConsoleConfig(poll_hz=10)


def armed(config: ConsoleConfig = POLLING, board: BoardConfig | None = None) -> VirtualBench:
    v = VirtualBench(config, board)
    v.core.arm_now(0.0, 0.0)
    v.run(1.0)
    assert v.core.acknowledged == [128, 128, 0, 128]
    return v


def writes_of(v: VirtualBench, servo: int, since: float = 0.0) -> list[int]:
    return [f.value for f in v.tx(since) if isinstance(f, SetServo) and f.servo == servo]


@pytest.fixture
def never_no_response(monkeypatch: pytest.MonkeyPatch) -> None:
    """Re-sending is for a board that loses replies. A silent one is NO RESPONSE after two
    timeouts in a row, which disarms (tests/client/test_safety_reconnect.py); here the
    link never counts as silent, so the re-sends themselves can be watched."""
    monkeypatch.setattr(fap_console.client.safety, "NO_RESPONSE_AFTER", 10**6)


def test_a_timed_out_write_is_re_sent_until_the_board_echoes_it(never_no_response) -> None:
    v = armed()
    v.model.injector.set("drop", 1)  # fault drop all: the board takes writes, echoes nothing
    t0 = v.t
    v.core.set_servo(1, 255, v.t, v.t)  # End on the rudder
    v.run(2.0)
    sent = writes_of(v, 1, t0)
    # Re-sent, paced by the timeouts (one per ~270 ms, not a flood).
    assert 3 <= len(sent) <= 2.0 / REPLY_MARGIN + 1 and set(sent) == {255}
    v.model.injector.clear()
    v.run(1.0)
    s = v.core.snapshot(v.t, None).servos[0]
    assert s.commanded == s.acknowledged == s.readback == 255
    assert v.model.firmware.commanded[0] == 255
    origins: list[Origin] = []
    v.on_send = lambda t: origins.extend(
        p.out.origin for p in v.core.in_flight if p.sent_at == t and p.out.frame == SetServo(1, 255)
    )
    v.run(2.0)
    assert Origin.WRITE not in origins  # acknowledged: no more re-sends (probes only)


def test_only_the_latest_value_is_re_sent_and_one_at_a_time(never_no_response) -> None:
    v = armed(ConsoleConfig(poll_hz=10, window=3))
    v.model.injector.set("drop", 1)
    t0 = v.t
    most = [0]

    def count_in_flight(t: float) -> None:
        n = sum(
            isinstance(p.out.frame, SetServo) and p.out.frame.servo == 1 for p in v.core.in_flight
        )
        most[0] = max(most[0], n)

    v.on_send = count_in_flight
    v.core.set_servo(1, 200, v.t, v.t)
    v.run(0.6)
    v.core.set_servo(1, 50, v.t, v.t)
    t1 = v.t
    v.run(1.5)
    assert set(writes_of(v, 1, t1)) == {50}
    assert writes_of(v, 1, t0).count(200) <= 3
    assert most[0] == 1
    v.model.injector.clear()
    v.run(1.0)
    assert v.core.acknowledged[0] == 50 == v.model.firmware.commanded[0]


def test_re_sending_stops_on_disarm_and_on_stop() -> None:
    for end in ("disarm", "stop"):
        v = armed()
        v.model.injector.set("drop", 1)
        v.core.set_servo(2, 250, v.t, v.t)
        v.run(0.8)
        getattr(v.core, end)(v.t, v.t)
        t1 = v.t
        v.run(2.0)
        assert [x for x in writes_of(v, 2, t1) if x != 128] == [], end  # only a STOP's failsafe
        assert (
            not any(p.out.origin is Origin.WRITE for p in v.core.in_flight)
            and not v.core.sched.writes
        )


def test_a_refused_write_is_never_re_sent() -> None:
    v = armed(board=BoardConfig(rc=(11, 22, 33, 44), rc_given=True))
    v.model.firmware.set_mode(Mode.MANUAL)
    v.run(1.0)
    assert v.core.control is Control.SAFETY_PILOT
    t0 = v.t
    v.core.set_servo(1, 200, v.t, v.t)
    v.run(2.0)
    assert writes_of(v, 1, t0).count(200) == 1
