"""A 1,000-change-per-second drag on one servo: no stale commands, the last value echoed fast.

Run: python bench/drag.py   (about 10 s; targets: 0 stale commands, last value -> echo
<= 2 round trips)

The client, armed, on `fap-emulator --pty` at 9600 baud with read-back polling at
its default rate (as in the TUI), gets `set_servo(2, v)` every millisecond for
three seconds. A healthy 9600-baud link carries at most ~150 servo frames a
second, so the client must coalesce: latest value wins, one frame in flight.

- stale: a frame sent for a value that a newer `set_servo` had replaced before
  the client could have chosen the frame. With one frame in flight, a frame is
  chosen at the earliest when the reply before it (any reply: an echo or a
  poll's) has been read, so "a newer value existed before that reply came in"
  proves a stale frame, whatever the thread hand-off costs.
- late hand-off: a frame whose value was replaced while it was being handed
  to the wire (chosen, then written: the write's timestamp is after the newer
  call by more than 1 ms). Not stale (the client had not seen the newer value
  when it chose), but shown with the longest lag: on a loaded machine the link
  thread can be off the CPU for a few ms.
- in flight: most servo-2 frames sent and not yet echoed at any moment.
- last value -> echo: from the last `set_servo` call to its echo, in mean
  round trips (the worst case is 2: the frame on the wire, then the last one).
"""

from __future__ import annotations

import math
import sys
import time
from bisect import bisect_right

from pty_board import pty_board
from report import emit, table

from fap_console.client import BoardClient
from fap_console.config import ConsoleConfig
from fap_console.events import Traffic
from fap_console.protocol import ServoEcho, SetServo
from fap_console.state import ArmState, LinkState

SERVO = 2
RATE = 1000.0
DURATION = 3.0
SLACK = 0.001
"""Seconds a newer value may precede a frame's write before it counts as a late hand-off."""
MAX_ROUND_TRIPS = 2.0


def value_at(i: int) -> int:
    # Steps of 7 mod 256: a value recurs only every 256 changes (256 ms), far
    # longer than a round trip, so each frame's value names the call it carries.
    return (128 + 7 * i) % 256


def main() -> int:
    config = ConsoleConfig()
    with pty_board("--baud", "9600") as port, BoardClient(port, config, record=False) as client:
        client.wait_for(lambda s: s.link is LinkState.CONNECTED, 10)
        client.arm()
        failsafe = config.failsafe
        client.wait_for(
            lambda s: (
                s.arm is ArmState.ARMED
                and all(v.acknowledged == f for v, f in zip(s.servos, failsafe, strict=True))
            ),
            5,
        )
        cursor, _ = client.events_since(0)
        events: list[object] = []
        calls_t: list[float] = []
        calls_v: list[int] = []
        start = time.monotonic()
        i = 0
        next_drain = start + 0.1
        while True:
            now = time.monotonic()
            if now - start >= DURATION:
                break
            due = start + i / RATE
            if now < due:
                time.sleep(due - now)  # pacing the drag itself: 1 ms between changes
                continue
            v = value_at(i)
            calls_t.append(time.time())
            calls_v.append(v)
            client.set_servo(SERVO, v)
            i += 1
            if now >= next_drain:
                cursor, batch = client.events_since(cursor)
                events += batch
                next_drain = now + 0.1
        last_t, last_v = calls_t[-1], calls_v[-1]
        snap = client.wait_for(lambda s: s.servos[SERVO - 1].acknowledged == last_v, 5)
        cursor, batch = client.events_since(cursor)
        events += batch
        rtt_mean = snap.rtt.mean or 0.0
        client.disarm()
    drag_seconds = calls_t[-1] - calls_t[0]

    traffic = [e for e in events if isinstance(e, Traffic)]
    sent = [
        (e.t, e.frame.value)
        for e in traffic
        if e.dir == "tx" and isinstance(e.frame, SetServo) and e.frame.servo == SERVO
    ]
    rx_times = [e.t for e in traffic if e.dir == "rx"]
    stale = late = 0
    worst_lag = 0.0
    for t_send, value in sent:
        if t_send < calls_t[0]:
            continue
        k = bisect_right(calls_t, t_send) - 1  # the last call before the hand-off
        while k >= 0 and calls_v[k] != value:
            k -= 1
        if k < 0:
            continue  # a value from before the drag (failsafe)
        newer = k + 1
        if newer >= len(calls_t) or calls_t[newer] >= t_send:
            continue
        r = bisect_right(rx_times, t_send) - 1
        chosen_after = rx_times[r] if r >= 0 else -math.inf  # earliest it could be chosen
        if calls_t[newer] < chosen_after:
            stale += 1
        elif calls_t[newer] < t_send - SLACK:
            late += 1
            worst_lag = max(worst_lag, t_send - calls_t[newer])
    outstanding = peak = 0
    for e in traffic:
        if e.dir == "tx" and isinstance(e.frame, SetServo) and e.frame.servo == SERVO:
            outstanding += 1
            peak = max(peak, outstanding)
        elif e.dir == "rx" and isinstance(e.frame, ServoEcho) and e.frame.servo == SERVO:
            outstanding = max(0, outstanding - 1)
    echo_t = next(
        e.t
        for e in traffic
        if e.dir == "rx"
        and isinstance(e.frame, ServoEcho)
        and e.frame.servo == SERVO
        and e.frame.value == last_v
        and e.t >= last_t
    )
    last_to_echo = echo_t - last_t
    round_trips = last_to_echo / rtt_mean if rtt_mean else float("inf")
    rows = [
        ("set_servo calls", len(calls_t), f"{len(calls_t) / drag_seconds:,.0f}/s", ""),
        ("servo frames sent", len(sent), f"{len(sent) / drag_seconds:,.0f}/s", ""),
        ("stale frames sent", stale, "target 0", "yes" if stale == 0 else "NO"),
        ("late hand-offs (> 1 ms)", late, f"longest {worst_lag * 1000:.1f} ms", ""),
        ("most frames in flight", peak, "window 1", "yes" if peak <= 1 else "NO"),
        ("round trip mean (ms)", rtt_mean * 1000, "", ""),
        ("last value -> echo (ms)", last_to_echo * 1000, "", ""),
        (
            "last value -> echo (round trips)",
            round_trips,
            f"target <= {MAX_ROUND_TRIPS:g}",
            "yes" if round_trips <= MAX_ROUND_TRIPS else "NO",
        ),
    ]
    table(
        f"drag: {RATE:g} changes/s on servo {SERVO} for {DURATION:g} s, "
        "armed, through a 9600-baud pty",
        ["measure", "value", "note", "meets"],
        rows,
    )
    ok = stale == 0 and peak <= 1 and round_trips <= MAX_ROUND_TRIPS
    emit(
        "drag",
        {"last_value_round_trips": round_trips, "coalescing": len(calls_t) / max(1, len(sent))},
        stale=stale,
        late_handoffs=late,
        worst_handoff_ms=round(worst_lag * 1000, 2),
        in_flight_peak=peak,
        calls=len(calls_t),
        frames=len(sent),
        **{"pass": ok},
    )
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
