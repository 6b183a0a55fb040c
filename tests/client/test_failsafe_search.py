"""The stateful search for holes in the failsafe, the suite's share (bench/failsafe_search.py
runs 10,000+), and the three reproductions of issue 15 played through the same rules."""

from __future__ import annotations

from failsafe_machine import FailsafeSearch
from hypothesis import HealthCheck, settings

from emulator.faults import Once

SUITE = settings(
    max_examples=200,
    stateful_step_count=20,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow],
)

TestFailsafeSearch = FailsafeSearch.TestCase
TestFailsafeSearch.settings = SUITE


def play(steps: list[tuple[str, dict]]) -> FailsafeSearch:
    """Run `steps` (rule name, arguments) through the machine, invariants after each."""
    machine = FailsafeSearch()
    for name, args in steps:
        getattr(machine, name)(**args)
        for check in (
            machine.note_state,
            machine.a_disarmed_console_leaves_the_board_on_the_failsafe,
            machine.the_words_never_say_done_while_the_board_does_not_hold_it,
            machine.a_board_that_answers_is_not_shown_silent,
            machine.nothing_but_the_failsafe_while_it_is_owed,
            machine.closing_says_what_is_owed,
        ):
            check()
    machine.teardown()
    return machine


def test_report_1_refused_after_a_pulled_cable_then_the_hand_back() -> None:
    m = play(
        [
            ("arm", {}),
            ("set_servo", {"servo": 3, "value": 192}),
            ("unplug", {}),
            ("wait", {"seconds": 1.0}),
            ("switch", {"manual": True}),
            ("wait", {"seconds": 2.0}),
            ("replug", {}),
            ("wait", {"seconds": 3.0}),
            ("switch", {"manual": False}),
            ("wait", {"seconds": 3.0}),
        ]
    )
    assert m.line.model.firmware.outputs(m.line.t) == (128, 128, 0, 128)


def test_a_probe_read_while_the_failsafe_is_owed_moves_nothing() -> None:
    """Found by the search (bench/failsafe_search.py, 4,517 runs): the cable pulled and
    back (a failsafe owed), a STOP whose frame for servo 1 the line damaged (0xFD), the
    board read before that frame's re-send landed (servo 1 still at 0), then a probe
    with it once the failsafe was paid: servo 1 at 0, DISARMED. The read waits for the
    debt to be paid in the pre-flight (Hands), and the client refuses such a probe."""
    m = play(
        [
            ("pull_the_cable", {"manual": False, "seconds": 1.0}),
            ("noise", {"n": 1}),
            ("stop", {}),
            ("read_the_board", {}),
            ("probe", {"servo": 1}),
            ("wait", {"seconds": 2.0}),
        ]
    )
    assert m.line.model.firmware.outputs(m.line.t) == (128, 128, 0, 128)


def test_report_2_a_noisy_reconnect() -> None:
    for what in (Once.CORRUPT, Once.GENERAL, Once.DROP, Once.LATE):
        m = play(
            [
                ("arm", {}),
                ("set_servo", {"servo": 3, "value": 192}),
                ("unplug", {}),
                ("wait", {"seconds": 3.0}),
                ("next_replies", {"what": what, "n": 4, "delay": 0.5}),
                ("replug", {}),
                ("wait", {"seconds": 3.0}),
            ]
        )
        assert m.line.model.firmware.commanded == (128, 128, 0, 128), what
    m = play(
        [
            ("arm", {}),
            ("set_servo", {"servo": 3, "value": 192}),
            ("unplug", {}),
            ("noise", {"n": 4}),
            ("replug", {}),
            ("wait", {"seconds": 3.0}),
        ]
    )
    assert m.line.model.firmware.commanded == (128, 128, 0, 128)


def test_report_3_a_quiet_line_and_a_takeover() -> None:
    play(
        [
            ("arm", {}),
            ("set_servo", {"servo": 3, "value": 192}),
            ("silence", {"seconds": 0.5}),
            ("switch", {"manual": True}),
            ("silence", {"seconds": 2.5}),
            ("wait", {"seconds": 4.0}),
            ("switch", {"manual": False}),
            ("wait", {"seconds": 3.0}),
        ]
    )


def test_a_probe_read_before_a_stop_moves_nothing() -> None:
    """The pre-flight read the board (servo 1 at 0), the console STOPped, the step then
    probed with what it had read: that probe drove servo 1 off its failsafe. The same
    rules, played: the probe is not sent, the board keeps the failsafe (invariant (a))."""
    m = play(
        [
            ("arm", {}),
            ("set_servo", {"servo": 1, "value": 0}),
            ("wait", {"seconds": 0.5}),
            ("read_the_board", {}),
            ("stop", {}),
            ("wait", {"seconds": 1.5}),
            ("probe", {"servo": 1}),
            ("wait", {"seconds": 0.5}),
        ]
    )
    assert m.line.model.firmware.outputs(m.line.t) == (128, 128, 0, 128)
