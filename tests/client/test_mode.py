"""Who has control: AUTO on an echo, SAFETY PILOT on 0xFE, takeover seen by probes, hand-back."""

from __future__ import annotations

import itertools

from benches import connected
from virtual import VirtualBench
from waiting import DEADLINE

from emulator import BoardConfig, Mode
from fap_console.client.scheduler import Origin
from fap_console.config import ConsoleConfig
from fap_console.events import ControlChanged
from fap_console.protocol import SetServo
from fap_console.state import Control, ErrorKind, LinkState

FAILSAFE = (128, 128, 0, 128)
POLLING = ConsoleConfig(poll_hz=10)


def test_unknown_until_the_board_says(fapemu, make_client) -> None:
    c = make_client(fapemu().url)
    assert c.wait_for(connected, DEADLINE).control is Control.UNKNOWN
    c.request(SetServo(1, 1))
    assert c.snapshot().control is Control.AUTOPILOT


def test_every_change_is_a_timestamped_event(fapemu, make_client) -> None:
    bench = fapemu()
    stamps = itertools.count(1_000_000)
    c = make_client(bench.url, wall_clock=lambda: float(next(stamps)))
    c.wait_for(connected, DEADLINE)
    c.request(SetServo(1, 1))
    bench.set_mode("manual")
    c.request(SetServo(1, 1))
    _, events = c.events_since(0)
    changes = [e for e in events if isinstance(e, ControlChanged)]
    assert [(e.old, e.new) for e in changes] == [
        (Control.UNKNOWN, Control.AUTOPILOT),
        (Control.AUTOPILOT, Control.SAFETY_PILOT),
    ]
    assert all(e.t >= 1_000_000 for e in changes) and changes[0].t < changes[1].t
    timeline = c.snapshot().control_timeline
    assert [(t.t, t.control) for t in timeline] == [(e.t, e.new) for e in changes]


def test_a_takeover_while_armed_and_idle_is_seen_within_half_a_second(fapemu, make_client) -> None:
    bench = fapemu("rc=11,22,33,44")
    c = make_client(bench.url, POLLING)
    c.wait_for(connected, DEADLINE)
    c.arm()
    c.wait_for(lambda s: s.control is Control.AUTOPILOT, DEADLINE)
    bench.set_mode("manual")
    # Seen by the probes (2 Hz, started at once by a read-back that contradicts the
    # command); how soon, on any machine, is tests/client/test_core.py's (virtual time).
    c.wait_for(lambda s: s.control is Control.SAFETY_PILOT, DEADLINE)


def test_hand_back_adopts_read_backs_and_never_replays_refusals(fapemu, make_client) -> None:
    bench = fapemu("rc=11,22,33,44")
    c = make_client(bench.url, POLLING)
    c.wait_for(connected, DEADLINE)
    c.arm()
    c.wait_for(lambda s: tuple(v.acknowledged for v in s.servos) == FAILSAFE, DEADLINE)
    bench.set_mode("manual")
    c.wait_for(lambda s: s.control is Control.SAFETY_PILOT, DEADLINE)
    assert c.set_servo(1, 200) is True  # sent: the board refuses it
    # The refusal and the safety pilot's stick (11) in the read-back, in either order: a
    # poll's read-back can come before the refused frame's answer (seen on a loaded machine).
    c.wait_for(
        lambda s: (
            s.servos[0].readback == 11 and s.counters.error_count(ErrorKind.SAFETY_PILOT) >= 1
        ),
        DEADLINE,
    )
    bench.set_mode("auto")
    # Board and screen come to agree: the commanded values are what the board reports
    # (a read-back polled just before the hand-back may still show a stick: seen on a
    # loaded machine, servo 4 at 44 with everything else on the failsafe), and the
    # refused 200 never went out again.
    s = c.wait_for(
        lambda s: (
            s.control is Control.AUTOPILOT
            and tuple(v.commanded for v in s.servos) == FAILSAFE
            and tuple(v.readback for v in s.servos) == FAILSAFE
        ),
        DEADLINE,  # a bound for a broken run: 2 s ran out on a loaded machine
    )
    assert bench.commanded() == FAILSAFE
    assert [t.control for t in s.control_timeline][-3:] == [
        Control.AUTOPILOT,
        Control.SAFETY_PILOT,
        Control.AUTOPILOT,
    ]


def test_a_board_that_stops_answering_leaves_control_unknown_and_read_backs_stale() -> None:
    v = VirtualBench(POLLING, BoardConfig(rc=(11, 22, 33, 44), rc_given=True))
    v.core.arm_now(0.0, 0.0)
    v.run(1.0)
    s = v.core.snapshot(v.t, None)
    assert s.control is Control.AUTOPILOT and not s.readback_stale
    assert [x.readback for x in s.servos] == list(FAILSAFE)
    v.model.injector.set("drop", 1)  # fault drop all: a hung board
    v.run(1.0)
    s = v.core.snapshot(v.t, None)
    assert s.link is LinkState.NO_RESPONSE
    # Nobody knows who drives the servos now, and the read-backs are old news.
    assert s.control is Control.UNKNOWN and s.readback_stale
    assert [x.readback for x in s.servos] == list(FAILSAFE)  # kept, but marked stale
    changes = [(e.old, e.new) for e in v.events if isinstance(e, ControlChanged)]
    assert changes[-1] == (Control.AUTOPILOT, Control.UNKNOWN)
    v.model.injector.clear()
    v.run(1.0)
    s = v.core.snapshot(v.t, None)
    assert s.link is LinkState.CONNECTED and not s.readback_stale
    assert s.control is Control.AUTOPILOT  # learnt again from the board's answers


def test_safety_pilot_then_silence_then_autopilot_adopts_the_read_backs() -> None:
    # Control SAFETY PILOT -> UNKNOWN (no answer) -> AUTOPILOT is still a hand-back:
    # the refused value is not replayed, the board's values are adopted.
    v = VirtualBench(POLLING, BoardConfig(rc=(11, 22, 33, 44), rc_given=True))
    v.core.arm_now(0.0, 0.0)
    v.run(1.0)
    v.model.firmware.set_mode(Mode.MANUAL)
    v.run(1.0)
    assert v.core.set_servo(1, 200, v.t, v.t)
    v.run(0.5)
    assert v.core.control is Control.SAFETY_PILOT
    v.model.injector.set("drop", 1)
    v.run(1.0)
    assert v.core.control is Control.UNKNOWN
    v.model.firmware.set_mode(Mode.AUTO)
    v.model.injector.clear()
    v.run(1.5)
    assert v.core.control is Control.AUTOPILOT
    assert v.core.commanded == list(FAILSAFE) == list(v.model.firmware.commanded)
    assert SetServo(1, 200) not in v.tx(since=2.5)


def test_unplugged_read_backs_are_stale_until_read_again(fapemu, make_client) -> None:
    bench = fapemu("rc=11,22,33,44")
    c = make_client(bench.url, POLLING)
    c.wait_for(lambda s: s.servos[3].readback is not None and not s.readback_stale, DEADLINE)
    bench.board.unplug()
    s = c.wait_for(lambda s: s.link is LinkState.DISCONNECTED, DEADLINE)
    assert s.readback_stale and s.control is Control.UNKNOWN
    bench.board.replug()
    c.wait_for(connected, DEADLINE)
    c.wait_for(lambda s: not s.readback_stale, DEADLINE)


class ProbeWatch:
    """Checks every probe write as it is sent against what the board holds then."""

    def __init__(self, v: VirtualBench) -> None:
        self.v = v
        self.seen: list[tuple[float, SetServo, tuple[int, ...], Mode]] = []
        v.on_send = self.check

    def check(self, t: float) -> None:
        fw = self.v.model.firmware
        for p in self.v.core.in_flight:
            if (
                p.sent_at == t
                and p.out.origin is Origin.PROBE
                and isinstance(p.out.frame, SetServo)
            ):
                self.seen.append((t, p.out.frame, fw.commanded, fw.mode))

    def moving(self) -> list:
        """Probes the board would take (AUTO) with a value it does not hold: they move a servo."""
        return [
            (t, f, held)
            for t, f, held, mode in self.seen
            if mode is Mode.AUTO and f.value != held[f.servo - 1]
        ]


BOARD_HOLDS = (50, 60, 70, 80)
STICKS = (11, 22, 33, 44)


def armed_in_manual(offset: float) -> tuple[VirtualBench, ProbeWatch]:
    """The review's case: the safety pilot has control when the console arms."""
    v = VirtualBench(POLLING, BoardConfig(rc=STICKS, rc_given=True))
    # What the autopilot had commanded before this console (straight to the board:
    # the console has acknowledged nothing).
    for i, x in enumerate(BOARD_HOLDS):
        v.model.write(SetServo(i + 1, x).encode(), 0.0)
    v.model.read(0.1)
    v.t = 0.1
    assert v.model.firmware.commanded == BOARD_HOLDS
    v.model.firmware.set_mode(Mode.MANUAL)
    watch = ProbeWatch(v)
    v.run(0.3)
    v.core.arm_now(v.t, v.t)  # the failsafe is refused: nothing acknowledged
    v.run(1.0 + offset)
    return v, watch


def test_after_arming_in_manual_the_hand_back_lands_on_the_failsafe() -> None:
    # Arming sends the failsafe first; refused (0xFE), it stays owed and goes again at
    # the probe rate, so the first servo command the board takes after the hand-back
    # is the failsafe: the known starting point arming promised, never a value the
    # board held from before (nor a guessed one: no probe goes while it is owed).
    for offset in [i * 0.037 for i in range(14)]:  # hand-backs at many phases of the timers
        v, watch = armed_in_manual(offset)
        assert v.core.control is Control.SAFETY_PILOT and v.core.failsafe_owed
        mark = v.model.firmware.log.total
        v.model.firmware.set_mode(Mode.AUTO)
        v.run(2.0)
        assert v.core.control is Control.AUTOPILOT, offset
        assert watch.moving() == [], offset
        taken = [bytes(f) for f in v.model.firmware.log.since(mark) if f[0] <= 0x03]
        assert set(taken[:4]) == {SetServo(i + 1, x).encode() for i, x in enumerate(FAILSAFE)}
        assert v.model.firmware.commanded == FAILSAFE, offset
        assert tuple(v.core.commanded) == FAILSAFE
        assert not v.core.failsafe_owed


def test_no_probe_re_sends_a_value_a_timed_out_write_may_have_replaced() -> None:
    # drop=all: the board takes the write (255) but its echo is lost. The last
    # acknowledged value (128) is no longer known to be what the board holds.
    v = VirtualBench(POLLING)
    watch = ProbeWatch(v)
    v.core.arm_now(0.0, 0.0)
    v.run(1.0)
    v.model.injector.set("drop", 1)
    v.core.set_servo(1, 255, v.t, v.t)
    v.run(0.3)  # one timeout: a second in a row would be NO RESPONSE, which disarms
    v.model.injector.clear()
    v.run(3.0)
    assert watch.moving() == []
    assert v.model.firmware.commanded[0] == 255
    assert len(watch.seen) >= 2


def test_a_probe_knows_nothing_to_re_send_so_it_sends_nothing() -> None:
    # Armed in MANUAL with polling off: no servo has an acknowledged value or a
    # read-back, so no probe goes (no guessed value): only the refused failsafe, again
    # at the probe rate (2 Hz: a round of four every half second).
    v = VirtualBench(ConsoleConfig(poll_hz=0), BoardConfig(mode=Mode.MANUAL))
    v.core.arm_now(0.0, 0.0)
    v.run(3.0)
    sent = [f for f in v.tx() if isinstance(f, SetServo)]
    assert set(sent) == {SetServo(i + 1, x) for i, x in enumerate(FAILSAFE)}
    assert 4 * 5 <= len(sent) <= 4 * 7
