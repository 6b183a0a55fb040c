"""Stick analysis, sans-I/O: read-back samples in, min / centre / max, jitter, wiring out.

Two kinds of stick, judged by where they rest: a self-centring stick (rudder,
elevator, aileron) springs back to the middle of its travel; a motor's stick
(the throttle, or any servo whose failsafe is 0) stays where it is left, so it
must be left at its low end, and its failsafe is that end (0, motor off). A
channel that moves with the swept stick, in step with it, is coupled (mixed or
cross-wired); one that wanders on its own is only noisy, and named as such.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from statistics import fmean, median
from typing import NamedTuple

from ..motors import Kind
from .model import Limits


class Sample(NamedTuple):
    """One read of the four channels: its values are from some instant between `sent` (its
    first request written) and `answered` (its last reply read), seconds on any monotonic
    clock. On a loaded machine a read can take a second (the request waits for its thread,
    and channel 4 is a second request): its values are then from anywhere in that second,
    and no one instant stamps them."""

    sent: float
    answered: float
    values: tuple[int, ...]


def at(t: float, values: tuple[int, ...]) -> Sample:
    """A read whose values are known to be from the instant `t`."""
    return Sample(t, t, values)


MOVED = 32
"""A channel whose values spread this far has been moved (not jitter)."""
REST_SECONDS = 1.0
"""A stick rests once every channel has stayed within REST_BAND for this long."""
REST_BAND = 24
UNSEEN = 0.25
"""Seconds between two reads' values over which a moving stick may reach an end and leave
it unseen: a hand holds an end a few tenths of a second (the emulator's 0.4 s), and reads
at 9600 baud come every 20 ms."""
REST_SHARE = 0.10
"""How far from where it should rest (its centre, or a motor's low end) a stick may
rest, as a share of its measured travel."""
IN_STEP = 0.9
"""|Pearson r| between the swept stick and another channel, over the sweep, from which
the other channel is moving with it (a linear mix is 1.0; a wandering channel is far
below it, because over the sweep the swept stick covers its whole travel)."""


def spread(values: Sequence[int]) -> int:
    return max(values) - min(values) if values else 0


def rest_window(samples: Sequence[Sample], seconds: float = REST_SECONDS) -> list[Sample]:
    """The reads that surely span the last `seconds`: from the last one answered at or
    before `seconds` ahead of the last read's sending (empty until there is one).

    Reads can stall (a loaded machine, a slow link): after a gap longer than `seconds`
    the last second alone may hold one read, which would look still while the stick was
    mid-travel; and a read that took a second may hold values from its end, not its
    start. Counting from the first read's answer to the last read's sending, the window's
    values were read at least `seconds` apart, however long each read took.
    """
    if not samples:
        return []
    start = samples[-1].sent - seconds
    before = [i for i, s in enumerate(samples) if s.answered <= start]
    return list(samples[before[-1] :]) if before else []


def unseen(samples: Sequence[Sample]) -> float:
    """The longest time between two successive reads' values (at most, each read's values
    being from anywhere in it): a stick moving then was not seen."""
    return max(
        (b.answered - a.sent for a, b in zip(samples, samples[1:], strict=False)), default=0.0
    )


def read_late(samples: Sequence[Sample], channel: int) -> bool:
    """True when the first read of channel `channel` (1-4) is not where the stick came to
    rest: it had left before the reads began (a person quick to the prompt, a loaded
    machine slow to read), so where it went first and an end may be unseen."""
    i = channel - 1
    return bool(samples) and abs(samples[0].values[i] - samples[-1].values[i]) > REST_BAND


def first_read_late(samples: Sequence[Sample], since: float | None) -> bool:
    """True when the first read's values came over UNSEEN after `since` (the prompt): what
    the stick did before them went unseen."""
    return since is not None and bool(samples) and samples[0].answered - since > UNSEEN


def moved_channel(samples: Sequence[Sample]) -> int | None:
    """The channel (1-4) whose values spread furthest, if that is a movement at all."""
    if not samples:
        return None
    spreads = [spread([s.values[i] for s in samples]) for i in range(len(samples[0].values))]
    best = max(range(len(spreads)), key=lambda i: spreads[i])
    return best + 1 if spreads[best] >= MOVED else None


def at_rest_after_travel(samples: Sequence[Sample]) -> bool:
    """True once a stick went well away from where it now rests, and every channel rests.

    (A stick may rest at an end, as a throttle does at 0; a pause of a second
    at the far end reads as its rest too, and then its travel is short.)
    """
    window = rest_window(samples)
    channel = moved_channel(samples)
    if not window or channel is None:
        return False
    if any(spread([s.values[i] for s in window]) > REST_BAND for i in range(len(window[0].values))):
        return False
    i = channel - 1
    rest = median(s.values[i] for s in window)
    return max(abs(s.values[i] - rest) for s in samples) >= MOVED


def settled(samples: Sequence[Sample]) -> list[Sample]:
    """The reads of the rest window's second half: clear of the stick's last movement into
    it (only these: the read before it may be from that movement)."""
    if not rest_window(samples):
        return []
    start = samples[-1].sent - REST_SECONDS / 2
    return [s for s in samples if s.sent >= start]


def sweep_span(values: Sequence[int]) -> slice:
    """The samples between the stick's first and last visit to an end of its travel: the
    part of the movement that crosses it whole (within 5 % of an end counts as there)."""
    low, high = min(values), max(values)
    near = max(2.0, 0.05 * (high - low))
    ends = [i for i, v in enumerate(values) if v - low <= near or high - v <= near]
    return slice(ends[0], ends[-1] + 1) if ends else slice(0, 0)


def pearson(xs: Sequence[float], ys: Sequence[float]) -> float:
    """The correlation of two series (0.0 when either stands still)."""
    if len(xs) < 2:
        return 0.0
    mx, my = fmean(xs), fmean(ys)
    sxy = sum((x - mx) * (y - my) for x, y in zip(xs, ys, strict=True))
    sxx = sum((x - mx) ** 2 for x in xs)
    syy = sum((y - my) ** 2 for y in ys)
    return sxy / math.sqrt(sxx * syy) if sxx and syy else 0.0


@dataclass
class Channel:
    """One stick's measurement: what the report's table and JSON hold."""

    servo: int
    name: str
    min: int
    centre: int
    """Where it rests (the median of its settled read-back), whatever its kind."""
    max: int
    jitter: int
    travel: float
    moved: int | None
    """The channel that moved most (1-4), None if none did."""
    kind: Kind = "centring"
    coupled: list[int] = field(default_factory=list)
    """Other channels that moved with it, in step: mixed or cross-wired."""
    noisy: list[int] = field(default_factory=list)
    """Other channels that moved, but on their own (not with it): named, not failed."""
    first: str | None = None
    """Which way it went first: "high" or "low"."""
    reversed: bool | None = None
    """None when the person did not say which way they moved it."""
    problems: list[str] = field(default_factory=list)
    unseen: float = 0.0
    """The longest time between two reads' values (see `unseen`)."""
    missed: bool = False
    """Its travel fell short while a stall in the reads hid it: seen too little to judge."""

    @property
    def passed(self) -> bool:
        return not self.problems

    @property
    def failsafe(self) -> int:
        """The failsafe its rest suggests: a motor's is its low end (0, motor off) whatever
        its stick reads, so the console keeps guarding it as a motor."""
        return 0 if self.kind == "motor" else self.centre

    def as_json(self) -> dict[str, object]:
        return {
            "servo": self.servo,
            "name": self.name,
            "kind": self.kind,
            "min": self.min,
            "centre": self.centre,
            "max": self.max,
            "jitter": self.jitter,
            "travel": round(self.travel, 3),
            "moved_channel": self.moved,
            "coupled": self.coupled,
            "noisy": self.noisy,
            "first": self.first,
            "reversed": self.reversed,
            "unseen_s": round(self.unseen, 3),
            "suggested_failsafe": self.failsafe,
            "result": "PASS" if self.passed else "FAIL",
            "problems": self.problems,
        }


def first_direction(
    samples: Sequence[Sample], channel: int, since: float | None = None
) -> str | None:
    """ "high" or "low": which end channel `channel` (1-4) reached first once it left where
    it started (what the person is asked: "did it go to its high end first?"); None when
    it never did, when the reads stalled before it got there (it may have gone the other
    way and come back unseen), when the first read is not where the stick came to rest
    (the reads began after it had left: a person quick to the prompt, a loaded machine
    slow to read), or when the first read's values came over UNSEEN after `since` (the
    prompt: a centring stick may have gone one way and come back through its centre
    before it, and so seem to go the other way first).

    Half of MOVED from the start counts as leaving it, or less for a stick that rests
    near an end (a throttle at 0 can only go up, and not far from 250 up). An end is
    within a quarter of the travel seen of its extreme: a stick that wandered a little
    one way before the person swept it the other (the quick-start emulator's drifting
    sticks, a hand resting on one) went first to the end the sweep reached.
    """
    if not samples:
        return None
    i = channel - 1
    start = samples[0].values[i]
    if read_late(samples, channel) or first_read_late(samples, since):
        return None
    values = [s.values[i] for s in samples]
    threshold = max(2.0, min(MOVED / 2, min(start, 255 - start) / 2))
    low, high = min(values), max(values)
    band = (high - low) / 4
    # Only an end it went away from its start to counts (a stick swept one way only, or a
    # throttle from its low end: the end it started at is no end it went to).
    high_end = max(high - band, start + threshold) if high - start >= threshold else math.inf
    low_end = min(low + band, start - threshold) if start - low >= threshold else -math.inf
    left = False
    for before, s in zip([None, *samples], samples, strict=False):
        v = s.values[i]
        left = left or abs(v - start) >= threshold
        if not left:
            continue
        if before is not None and s.answered - before.sent > UNSEEN:
            return None  # a stall on its way: the other end may have come and gone unseen
        if v >= high_end:
            return "high"
        if v <= low_end:
            return "low"
    return None


def rest_problem(ch: Channel) -> str | None:
    """Why where `ch` rests is wrong for its kind, or None."""
    span = ch.max - ch.min
    allowed = REST_SHARE * span
    if ch.kind == "motor":
        if ch.centre - ch.min > allowed:
            return (
                f"a motor's stick rests at {ch.centre}, not at its low end {ch.min} "
                f"(at most {math.floor(allowed)} above it): leave the throttle closed"
            )
        return None
    middle = (ch.min + ch.max) / 2
    off = abs(ch.centre - middle)
    if off > allowed:
        return (
            f"rests at {ch.centre}, {off:g} from the centre of its travel ({middle:g}; at most "
            f"{allowed:.1f}, {REST_SHARE:.0%} of {ch.min}-{ch.max}): it does not centre"
        )
    return None


def others_moving(servo: int, samples: Sequence[Sample], limit: int) -> tuple[list[int], list[int]]:
    """(coupled, noisy): the other channels that spread more than `limit`, split by whether
    they moved in step with channel `servo` while it crossed its travel."""
    xs = [s.values[servo - 1] for s in samples]
    span = sweep_span(xs)
    coupled: list[int] = []
    noisy: list[int] = []
    for n in range(1, len(samples[0].values) + 1):
        if n == servo:
            continue
        ys = [s.values[n - 1] for s in samples]
        if spread(ys) <= limit:
            continue
        if spread(ys[span]) > limit and abs(pearson(xs[span], ys[span])) >= IN_STEP:
            coupled.append(n)
        else:
            noisy.append(n)
    return coupled, noisy


def analyse(
    servo: int,
    name: str,
    samples: Sequence[Sample],
    limits: Limits = Limits(),  # noqa: B008 - frozen
    *,
    kind: Kind = "centring",
    said_high_first: bool | None = None,
    rested: bool = True,
    since: float | None = None,
) -> Channel:
    """Stick `servo` (1-4), of `kind`, was moved while `samples` were read (from `since`,
    the prompt, on the samples' clock, if known); judge it."""
    if not samples:
        return Channel(servo, name, 0, 0, 0, 0, 0.0, None, kind, problems=["no read-back at all"])
    i = servo - 1
    values = [s.values[i] for s in samples]
    window = settled(samples) or list(samples[-1:])
    resting = [s.values[i] for s in window]
    moved = moved_channel(samples)
    ch = Channel(
        servo,
        name,
        min(values),
        round(median(resting)),
        max(values),
        spread(resting),
        spread(values) / 255,
        moved,
        kind,
        first=first_direction(samples, servo, since),
        unseen=unseen(samples),
    )
    ch.coupled, ch.noisy = others_moving(servo, samples, limits.coupling)
    if moved is None:
        ch.problems.append(f"no channel moved (largest spread under {MOVED})")
        if ch.unseen > UNSEEN or first_read_late(samples, since):
            # A sweep takes 2-3 s: reads stalled that long (a loaded machine) saw none of it.
            ch.missed = True
            ch.problems[-1] += ", but the reads stalled: it may have moved unseen"
    elif moved != servo:
        ch.problems.append(f"stick {servo} moved channel {moved}: wiring swapped?")
    else:
        if ch.travel < limits.travel:
            ch.problems.append(
                f"travel {ch.min}-{ch.max} is {ch.travel:.0%} of 0-255 (needs {limits.travel:.0%})"
            )
            if ch.unseen > UNSEEN or read_late(samples, servo):
                ch.missed = True
                unseen_why = (
                    f"the reads stalled {ch.unseen:.1f} s while it was read"
                    if ch.unseen > UNSEEN
                    else "it was moving before the first read"
                )
                ch.problems[-1] += f", but {unseen_why}: its ends may have gone unseen"
        if first_read_late(samples, since) and not read_late(samples, servo):
            # Where it went first is the reversal check's evidence: seen too little to judge.
            ch.missed = True
            late = samples[0].answered - since if since is not None else 0.0
            ch.problems.append(
                f"which way it went first went unseen: the first read came {late:.1f} s "
                "after the prompt"
            )
        if ch.coupled:
            names = ", ".join(map(str, ch.coupled))
            ch.problems.append(f"channel {names} moved with it, in step: cross-coupled or mixed")
        if said_high_first is not None and ch.first is not None:
            ch.reversed = (ch.first == "high") != said_high_first
            if ch.reversed:
                ch.problems.append("reversed: the read-back went the other way")
        if rested and (why := rest_problem(ch)) is not None:
            ch.problems.append(why)
    if not rested:
        ch.problems.append(f"never came to rest (spread over the last second above {REST_BAND})")
    elif ch.jitter > limits.jitter:
        ch.problems.append(f"jitter {ch.jitter} at rest (at most {limits.jitter})")
    return ch


def noisy_note(ch: Channel) -> str | None:
    """The words that name channels that wandered on their own while `ch` was read."""
    if not ch.noisy:
        return None
    if len(ch.noisy) == 1:
        return f"channel {ch.noisy[0]} wandered on its own (noisy, not coupled)"
    names = ", ".join(map(str, ch.noisy))
    return f"channels {names} wandered on their own (noisy, not coupled)"
