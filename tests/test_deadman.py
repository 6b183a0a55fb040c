"""The dead-man on virtual time: it never fires while keys keep coming, always fires one
timeout (plus at most one tick) after the last key while armed, and never while disarmed."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fap_console.client.deadman import Deadman, Fire, Warn

timeouts = st.floats(min_value=1.0, max_value=300.0)
ticks = st.floats(min_value=0.05, max_value=1.0)
"""The console ticks at 20 Hz; coarser ticks are a slow, loaded machine."""


def run(
    deadman: Deadman,
    keys: list[float],
    tick: float,
    until: float,
    armed: bool | list[bool] = True,
    start: float = 0.0,
) -> list[tuple[float, Warn | Fire | None]]:
    """Tick from `start` to `until`, the keys pressed at their times; every verdict."""
    pending = sorted(keys)
    out = []
    n = 0
    while (now := start + n * tick) <= until:
        while pending and pending[0] <= now:
            deadman.operator(pending.pop(0))
        on = armed if isinstance(armed, bool) else armed[n % len(armed)]
        out.append((now, deadman.tick(now, on)))
        n += 1
    return out


@settings(deadline=None)
@given(timeouts, ticks, st.lists(st.floats(min_value=0.0, max_value=0.99), max_size=40))
def test_it_never_fires_while_keys_keep_coming(timeout: float, tick: float, gaps: list[float]):
    # Every gap between keys (and from arming to the first key) is under the timeout
    # by at least a tick, so no tick can see `timeout` s without a key.
    spacing = [g * (timeout - tick) for g in gaps if timeout > tick]
    keys, t = [], 0.0
    for gap in spacing:
        t += gap
        keys.append(t)
    verdicts = run(Deadman(timeout), keys, tick, until=t + max(0.0, timeout - 2 * tick))
    assert not [v for _, v in verdicts if isinstance(v, Fire)]


@settings(deadline=None)
@given(timeouts, ticks, st.floats(min_value=0.0, max_value=500.0))
def test_it_fires_once_within_a_tick_of_the_timeout_after_the_last_key(
    timeout: float, tick: float, last_key: float
) -> None:
    verdicts = run(Deadman(timeout), [last_key], tick, until=last_key + timeout + 3 * tick)
    # (Armed from 0: a last key later than the timeout comes after an earlier STOP.)
    fired = [now for now, v in verdicts if isinstance(v, Fire) and now >= last_key]
    assert len(fired) == 1
    assert last_key + timeout - 1e-9 <= fired[0] <= last_key + timeout + tick + 1e-9


@settings(deadline=None)
@given(timeouts, ticks, st.lists(st.booleans(), min_size=1, max_size=20))
def test_it_never_fires_or_warns_while_disarmed(timeout: float, tick: float, armed: list[bool]):
    deadman = Deadman(timeout)
    n = 0
    for n in range(int(3 * timeout / tick) + 2):
        on = armed[n % len(armed)]
        verdict = deadman.tick(n * tick, on)
        if not on:
            assert verdict is None


@settings(deadline=None)
@given(timeouts, ticks)
def test_arming_starts_the_window(timeout: float, tick: float) -> None:
    """A key pressed long before arming does not shorten the time an armed operator has."""
    deadman = Deadman(timeout)
    deadman.operator(0.0)
    verdicts = run(deadman, [], tick, until=2 * timeout, armed=False)
    assert all(v is None for _, v in verdicts)
    armed_at = verdicts[-1][0] + tick
    later = run(deadman, [], tick, until=armed_at + timeout + 2 * tick, start=armed_at)
    fired = [now for now, v in later if isinstance(v, Fire)]
    assert fired and fired[0] >= armed_at + timeout - 1e-9


def test_the_last_ten_seconds_count_down_on_the_warning() -> None:
    deadman = Deadman(120)
    assert deadman.tick(0.0, True) is None
    assert deadman.tick(109.9, True) is None
    warning = deadman.tick(110.0, True)
    assert isinstance(warning, Warn)
    assert warning.text == "no key for 110 s: STOP in 10 s, any key keeps control"
    warning = deadman.tick(119.5, True)
    assert isinstance(warning, Warn)
    assert warning.text == "no key for 119 s: STOP in 1 s, any key keeps control"
    fire = deadman.tick(120.0, True)
    assert isinstance(fire, Fire)
    assert fire.reason == "dead-man: no key for 120 s while armed: STOP (failsafe), DISARMED"
    assert deadman.tick(120.05, True) is None  # once: the STOP is on its way


def test_zero_turns_it_off() -> None:
    deadman = Deadman(0)
    assert all(deadman.tick(t, True) is None for t in range(0, 100_000, 1000))


@pytest.mark.parametrize("bad", [-1.0, float("nan"), float("inf")])
def test_a_bad_timeout_is_refused(bad: float) -> None:
    with pytest.raises(ValueError, match="dead-man timeout"):
        Deadman(bad)
