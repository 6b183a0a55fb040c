"""The safety table alone (client/safety.py): every row does what it says, and only echoes pay."""

from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st

from fap_console.client.safety import (
    OWED_RETRY,
    RETRY_SOON,
    TABLE,
    Debt,
    Event,
    SafetyTable,
    Subject,
)
from fap_console.state import (
    ArmState,
    Corrupted,
    Echoed,
    Garble,
    NotSent,
    Refused,
    Silence,
    Unanswered,
)

FAILSAFE = (128, 128, 0, 128)
OUTCOMES = st.sampled_from(
    [
        Echoed(),
        Refused(),
        *[Corrupted(g) for g in Garble],
        *[Unanswered(s) for s in Silence],
        NotSent(),
    ]
)


def table_in(arm: ArmState) -> SafetyTable:
    t = SafetyTable(FAILSAFE, probe_hz=2.0)
    if arm is ArmState.ARMED:
        t.handle(Event.ARM)
        for frame in t.take_round():
            t.answered(frame, Echoed(), 0.0)
    assert t.arm is arm and not t.owed
    return t


@pytest.mark.parametrize(("state", "event"), list(TABLE), ids=[f"{a}-{e.name}" for a, e in TABLE])
def test_every_row_of_the_table_is_what_happens(state: ArmState, event: Event) -> None:
    row = TABLE[(state, event)]
    t = table_in(state)
    epoch = t.epoch
    assert t.handle(event) is row
    assert t.arm is row.arm
    if row.debt is Debt.OWE:
        assert t.epoch == epoch + 1 and t.owed
        assert t.due(0.0, silent=False)
        assert [f.servo for f in t.take_round()] == [0, 1, 2, 3]
    else:
        assert t.epoch == epoch and not t.owed


def test_a_pair_the_table_does_not_name_is_refused() -> None:
    with pytest.raises(ValueError, match="ARM is no transition while ARMED"):
        table_in(ArmState.ARMED).handle(Event.ARM)
    with pytest.raises(ValueError, match="DISARM is no transition while DISARMED"):
        table_in(ArmState.DISARMED).handle(Event.DISARM)


@given(st.lists(st.tuples(st.integers(0, 3), OUTCOMES), max_size=30))
def test_only_an_echo_pays_and_the_latest_outcome_stands(answers) -> None:
    t = table_in(ArmState.DISARMED)
    t.handle(Event.STOP)
    frames = {f.servo: f for f in t.take_round()}
    latest: dict[int, object] = {}
    for servo, outcome in answers:
        t.answered(frames[servo], outcome, 0.0)
        kept = isinstance(outcome, Refused) or outcome == Corrupted(Garble.CHECKSUM)
        if not (kept and isinstance(latest.get(servo), Echoed)):
            latest[servo] = outcome
    paid = {s for s, o in latest.items() if isinstance(o, Echoed)}
    assert {s for s, _ in t.unpaid} == set(range(4)) - paid
    assert t.owed == (paid != set(range(4)))


def test_the_unpaid_frames_go_again_by_how_they_were_answered() -> None:
    t = table_in(ArmState.DISARMED)
    t.handle(Event.STOP)
    for frame in t.take_round():
        t.answered(frame, Refused() if frame.servo else Corrupted(Garble.CHECKSUM), 1.0)
    assert t.due(1.0 + RETRY_SOON, silent=False) and not t.due(1.0 + RETRY_SOON / 2, False)
    assert [f.servo for f in t.take_round()] == [0, 1, 2, 3]  # all four are unpaid
    t2 = table_in(ArmState.DISARMED)
    t2.handle(Event.STOP)
    for frame in t2.take_round():
        t2.answered(frame, Refused(), 1.0)
    assert not t2.due(1.0 + 0.4, silent=False) and t2.due(1.0 + 0.5, silent=False)  # 2 Hz
    assert not t2.due(1.0 + 0.5, silent=True) and t2.due(1.0 + OWED_RETRY, silent=True)


def test_a_new_debt_starts_paid_for_what_the_board_is_known_to_hold() -> None:
    t = table_in(ArmState.ARMED)
    t.handle(Event.STOP, held=frozenset({0, 1, 3}))
    assert [s for s, _ in t.unpaid] == [2]
    frames = t.take_round()
    assert [f.servo for f in frames] == [0, 1, 2, 3]  # the first round sends all four
    report = None
    for f in frames:
        report = t.answered(f, Refused(), 0.0) or report
    assert report is not None and report.subject is Subject.STOP and not report.paid
    assert [s for s, _ in t.unpaid] == [2]  # 0xFE applies nothing: the held stay paid
