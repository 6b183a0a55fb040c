"""Latest value wins: a burst of intents never builds a backlog and ends at the last value."""

from __future__ import annotations

from benches import connected
from waiting import DEADLINE

from fap_console.events import Traffic
from fap_console.protocol import FastWrite, SetServo


def sent_frames(client) -> list:
    _, events = client.events_since(0)
    return [e.frame for e in events if isinstance(e, Traffic) and e.dir == "tx"]


def armed(client) -> None:
    client.wait_for(connected, 10)
    client.arm()
    client.wait_for(lambda s: s.servos[2].acknowledged == 0, DEADLINE)


def test_a_burst_of_1000_changes_sends_a_few_frames_and_ends_at_the_last(bench, make_client):
    c = make_client(bench.url)
    armed(c)
    for i in range(1000):
        assert c.set_servo(1, i % 251)
    last = 999 % 251
    c.wait_for(lambda s: s.servos[0].acknowledged == last, DEADLINE)
    writes = [f for f in sent_frames(c)[4:] if isinstance(f, SetServo) and f.servo == 1]
    assert writes[-1] == SetServo(1, last)
    assert len(writes) <= 10  # a burst of microseconds costs a few round trips at most
    assert bench.commanded()[0] == last


def test_fast_write_sends_servos_1_to_3_in_one_frame(fapemu, make_client) -> None:
    bench = fapemu()
    c = make_client(bench.url)
    armed(c)
    c.set_fast_write(True)
    for servo, value in ((1, 10), (2, 20), (3, 30)):
        c.set_servo(servo, value)
    s = c.wait_for(lambda s: [v.acknowledged for v in s.servos[:3]] == [10, 20, 30], DEADLINE)
    assert s.fast_write
    after = sent_frames(c)[4:]
    assert all(isinstance(f, FastWrite) for f in after)
    assert after[-1] == FastWrite((10, 20, 30)) and len(after) <= 3
    assert bench.commanded()[:3] == (10, 20, 30)
