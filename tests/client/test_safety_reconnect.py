"""A link lost (or silent) while ARMED: DISARMED, then the failsafe first on the new link.

On virtual time in the core, then end to end: a fapemu:// board unplugged and
plugged back, and `fap-emulator --pty PATH` killed and started again at the
same path. The board's own record of the requests it decoded says what came first.
"""

from __future__ import annotations

from collections.abc import Callable

import pytest
from benches import PtyEmulator, connected, wait_until
from virtual import VirtualBench
from waiting import DEADLINE

from emulator import Mode
from fap_console.client import BoardClient
from fap_console.config import ConsoleConfig
from fap_console.events import ArmChanged
from fap_console.protocol import SetServo
from fap_console.state import ArmState, LinkState

POLLING = ConsoleConfig(poll_hz=10)
FAILSAFE_VALUES = POLLING.failsafe
FAILSAFE = [SetServo(i + 1, v).encode() for i, v in enumerate(FAILSAFE_VALUES)]
CONFIRMED = "link back: failsafe sent, confirmed by the board"


def reasons(events: list) -> list[str]:
    return [e.reason for e in events if isinstance(e, ArmChanged)]


def armed_with_throttle_up(v: VirtualBench) -> None:
    v.core.arm_now(v.t, v.t)
    v.run(0.5)
    v.core.set_servo(3, 32, v.t, v.t)
    v.run(0.5)
    assert v.model.firmware.commanded[2] == 32 and v.core.acknowledged[2] == 32


def test_after_a_loss_while_armed_the_failsafe_is_first_on_the_new_link() -> None:
    v = VirtualBench(POLLING)
    v.run(0.5)
    # Lost while DISARMED (and no failsafe unanswered): nothing is owed.
    v.core.link_down("board disconnected: virtual (unplugged)", v.t, v.t)
    mark = v.model.firmware.log.total
    v.core.link_up(v.t, v.t)
    v.run(0.5)
    assert not any(f[0] <= 0x03 for f in v.model.firmware.log.since(mark))  # no servo writes
    assert not any(r.startswith("link back") for r in reasons(v.events))
    armed_with_throttle_up(v)
    v.core.link_down("board disconnected: virtual (unplugged)", v.t, v.t)
    assert v.core.arm is ArmState.DISARMED
    assert reasons(v.events)[-1] == (
        "link lost while ARMED: the failsafe goes out first when the link is back"
    )
    v.run(0.5)  # nothing goes out while the link is down
    v.model.reset_link(v.t)
    mark = v.model.firmware.log.total
    since = v.t
    v.core.link_up(v.t, v.t)
    v.run(1.0)
    assert v.model.firmware.log.since(mark)[:4] == FAILSAFE  # before any poll
    assert [f.encode() for f in v.tx(since)[:4]] == FAILSAFE
    assert reasons(v.events)[-1] == CONFIRMED
    assert v.core.arm is ArmState.DISARMED
    assert v.model.firmware.commanded == FAILSAFE_VALUES
    assert len(v.model.firmware.log.since(mark)) > 4  # and then polling goes on


def test_a_link_back_to_the_safety_pilot_says_the_failsafe_was_refused() -> None:
    v = VirtualBench(POLLING)
    armed_with_throttle_up(v)
    v.core.link_down("board disconnected: virtual (unplugged)", v.t, v.t)
    v.model.firmware.set_mode(Mode.MANUAL)
    v.core.link_up(v.t, v.t)
    v.run(1.0)
    assert reasons(v.events)[-1] == (
        "link back: failsafe sent, refused by the safety pilot (0xFE): "
        "the servos are where the safety pilot put them"
    )
    assert v.core.arm is ArmState.DISARMED
    # A refusal pays nothing: still owed, the failsafe keeps going at the probe rate.
    assert v.core.failsafe_owed
    assert v.tx(v.t - 0.6).count(SetServo(3, 0)) >= 1


def test_no_response_while_armed_disarms_and_the_failsafe_comes_first_when_it_answers() -> None:
    v = VirtualBench(POLLING)
    armed_with_throttle_up(v)
    v.model.injector.set("drop", 1)  # the board goes silent
    v.run(2.0)
    assert v.core.link is LinkState.NO_RESPONSE and v.core.arm is ArmState.DISARMED
    assert (
        "NO RESPONSE while ARMED: the board does not answer; "
        "the failsafe goes out first when it answers again"
    ) in reasons(v.events)
    # While it is silent only failsafe frames go (a batch a second), never a poll.
    silent = v.tx(v.t - 1.5)
    assert silent and all(f.encode() in FAILSAFE for f in silent)
    mark = v.model.firmware.log.total
    v.model.injector.clear()
    v.run(2.0)
    assert v.core.link is LinkState.CONNECTED and v.core.arm is ArmState.DISARMED
    assert reasons(v.events)[-1] == "failsafe sent again, confirmed by the board"
    got = v.model.firmware.log.since(mark)
    first_other = next(i for i, f in enumerate(got) if f not in FAILSAFE)
    assert set(got[:first_other]) == set(FAILSAFE)  # a whole batch before any poll
    assert v.model.firmware.commanded == FAILSAFE_VALUES


def test_unplugged_and_plugged_back_while_armed(fapemu, make_client) -> None:
    bench = fapemu("baud=0")
    c = make_client(bench.url, POLLING)
    c.wait_for(connected, DEADLINE)
    arm_throttle_up(c)
    assert bench.board.commanded[2] == 32
    bench.board.unplug()
    c.wait_for(lambda s: s.link is LinkState.DISCONNECTED, DEADLINE)
    assert c.snapshot().arm is ArmState.DISARMED
    bench.board.replug()
    wait_for_reason(c, CONFIRMED)
    assert bench.board.requests(bench.board.session_mark)[:4] == FAILSAFE
    assert bench.board.commanded == FAILSAFE_VALUES
    assert c.snapshot().arm is ArmState.DISARMED


@pytest.mark.pty
def test_the_pty_emulator_killed_and_restarted_at_the_same_path(
    pty_emulator: Callable[..., PtyEmulator], make_client
) -> None:
    emu = pty_emulator()
    c = make_client(emu.url, POLLING)
    c.wait_for(connected, 10)
    arm_throttle_up(c)
    emu.kill()
    c.wait_for(lambda s: s.link is LinkState.DISCONNECTED, DEADLINE)
    emu.start()  # a new board process behind the same path
    wait_for_reason(c, CONFIRMED, 10)
    got = emu.requests()
    assert got[:4] == FAILSAFE, got
    assert c.snapshot().arm is ArmState.DISARMED


def arm_throttle_up(c: BoardClient) -> None:
    c.arm()
    c.wait_for(lambda s: s.arm is ArmState.ARMED and s.servos[2].acknowledged == 0, DEADLINE)
    c.set_servo(3, 32)
    c.wait_for(lambda s: s.servos[2].acknowledged == 32, DEADLINE)


def wait_for_reason(c: BoardClient, reason: str, timeout: float = 5.0) -> None:
    def said() -> bool:
        return reason in reasons(c.events_since(0)[1])

    wait_until(said, timeout, repr(reason))
