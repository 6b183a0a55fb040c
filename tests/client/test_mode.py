"""Who has control: AUTO on an echo, SAFETY PILOT on 0xFE, takeover seen by probes, hand-back."""

from __future__ import annotations

import itertools
import time

from benches import connected

from fap_console.config import ConsoleConfig
from fap_console.events import ControlChanged
from fap_console.protocol import SetServo
from fap_console.state import Control, ErrorKind

FAILSAFE = (128, 128, 0, 128)
POLLING = ConsoleConfig(poll_hz=10)


def test_unknown_until_the_board_says(fapemu, make_client) -> None:
    c = make_client(fapemu().url)
    assert c.wait_for(connected, 5).control is Control.UNKNOWN
    c.request(SetServo(1, 1))
    assert c.snapshot().control is Control.AUTOPILOT


def test_every_change_is_a_timestamped_event(fapemu, make_client) -> None:
    bench = fapemu()
    stamps = itertools.count(1_000_000)
    c = make_client(bench.url, wall_clock=lambda: float(next(stamps)))
    c.wait_for(connected, 5)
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
    c.wait_for(connected, 5)
    c.arm()
    c.wait_for(lambda s: s.control is Control.AUTOPILOT, 2)
    t0 = time.monotonic()
    bench.set_mode("manual")
    c.wait_for(lambda s: s.control is Control.SAFETY_PILOT, 2)
    # Probes at 2 Hz, started at once by a read-back that contradicts the
    # command; a little slack for a loaded machine.
    assert time.monotonic() - t0 < 0.75


def test_hand_back_adopts_read_backs_and_never_replays_refusals(fapemu, make_client) -> None:
    bench = fapemu("rc=11,22,33,44")
    c = make_client(bench.url, POLLING)
    c.wait_for(connected, 5)
    c.arm()
    c.wait_for(lambda s: tuple(v.acknowledged for v in s.servos) == FAILSAFE, 2)
    bench.set_mode("manual")
    c.wait_for(lambda s: s.control is Control.SAFETY_PILOT, 2)
    assert c.set_servo(1, 200) is True  # sent: the board refuses it
    s = c.wait_for(lambda s: s.servos[0].readback == 11, 2)  # the safety pilot's stick
    assert s.counters.error_count(ErrorKind.SAFETY_PILOT) >= 1
    bench.set_mode("auto")
    s = c.wait_for(
        lambda s: (
            s.control is Control.AUTOPILOT and tuple(v.commanded for v in s.servos) == FAILSAFE
        ),
        2,
    )
    # Board and screen agree: the commanded values are what the board reports,
    # and the refused 200 never went out again.
    assert tuple(v.readback for v in s.servos) == FAILSAFE
    assert bench.commanded() == FAILSAFE
    assert [t.control for t in s.control_timeline][-3:] == [
        Control.AUTOPILOT,
        Control.SAFETY_PILOT,
        Control.AUTOPILOT,
    ]
