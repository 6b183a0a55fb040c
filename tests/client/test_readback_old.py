"""A read-back that stops coming while the others come is old news (a user trial: every
read of servo 4 damaged on a noisy line, its row showed the first value as fresh for 30 s
under the SAFETY PILOT's live inputs)."""

from __future__ import annotations

from virtual import VirtualBench

from fap_console.client.control import READBACK_OLD_MIN
from fap_console.config import ConsoleConfig

POLLING = ConsoleConfig(poll_hz=10, boot_wait=0)


def old(v: VirtualBench) -> tuple[bool, ...]:
    return tuple(s.readback_old for s in v.core.snapshot(v.t, None).servos)


def test_a_servo_whose_reads_all_fail_is_old_and_fresh_again_once_read() -> None:
    v = VirtualBench(POLLING)
    v.run(1.0)
    assert old(v) == (False,) * 4
    # Every second reply lost: a poll is a 0x06 (servos 1-3), then a 0x04 (servo 4), so
    # one of the two requests loses every answer and the other gets every one.
    v.model.injector.set("drop", 2)
    v.run(READBACK_OLD_MIN - 0.2)
    assert old(v) == (False,) * 4, "a second's failed reads are not old yet"
    v.run(1.0)
    assert old(v) in ((False, False, False, True), (True, True, True, False))
    v.model.injector.set("drop", 0)
    v.run(0.5)
    assert old(v) == (False,) * 4


def test_polling_off_nothing_is_old_however_long_ago_it_was_read() -> None:
    """Only a servo left behind by the others is old: with no reads at all the link's own
    states say what the values are."""
    v = VirtualBench(POLLING)
    v.run(1.0)
    v.core.set_polling(False, v.t)
    v.run(5.0)
    assert old(v) == (False,) * 4
