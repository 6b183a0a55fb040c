"""The latency advisor: round trips far over the wire's time are explained once."""

from __future__ import annotations

from hypothesis import given
from hypothesis import strategies as st

from fap_console.client.latency import SAMPLES, LatencyAdvisor, usb_device, wire_time

WIRE_3 = wire_time(3, 3, 9600)  # a 0x04 read or a 0x01-0x03 write and its reply


def test_the_wire_time_at_9600() -> None:
    assert abs(wire_time(3, 3, 9600) - 0.00625) < 0.001
    assert wire_time(5, 5, 9600) > wire_time(3, 3, 9600)  # 0x05/0x06 frames scaled


def test_a_16_ms_latency_timer_is_said_once_with_numbers_and_the_fix() -> None:
    a = LatencyAdvisor(9600)
    said = [a.add(WIRE_3 + 0.016, 3, 3) for _ in range(3 * SAMPLES)]
    notes = [n for n in said if n is not None]
    assert len(notes) == 1 and said.index(notes[0]) == SAMPLES - 1
    assert notes[0].startswith("round trips 23 ms, 16 ms over the wire: a USB adapter")
    assert "cat /sys/bus/usb-serial/devices/ttyUSB0/latency_timer" in notes[0]
    assert "echo 1 | sudo tee" in notes[0] and "sweep --window 4" in notes[0]


def test_one_fast_reply_among_slow_ones_starts_the_count_again() -> None:
    a = LatencyAdvisor(9600)
    for _ in range(SAMPLES - 1):
        assert a.add(WIRE_3 + 0.016, 3, 3) is None
    assert a.add(WIRE_3 + 0.001, 3, 3) is None
    assert all(a.add(WIRE_3 + 0.016, 3, 3) is None for _ in range(SAMPLES - 1))


@given(
    st.lists(
        st.tuples(st.floats(0.0, 0.004), st.sampled_from([(3, 3), (5, 5), (3, 5)])),
        min_size=1,
        max_size=200,
    ),
    st.lists(st.integers(0, 199), max_size=8),
    st.floats(0.005, 0.2),
)
def test_a_healthy_board_never_triggers_it(jitter, spikes, spike) -> None:
    """Normal jitter (OS scheduling up to 4 ms) and a few lone spikes (a busy laptop)."""
    a = LatencyAdvisor(9600)
    for i, (extra, (req, rep)) in enumerate(jitter):
        if i in spikes and i % 2 == 0:  # lone spikes: never SAMPLES in a row
            extra = spike
        assert a.add(wire_time(req, rep, 9600) + extra, req, rep) is None


def test_unpaced_links_have_no_wire_to_compare() -> None:
    a = LatencyAdvisor(0)
    assert all(a.add(1.0, 3, 3) is None for _ in range(3 * SAMPLES))


def test_the_advice_names_the_ports_own_usb_device() -> None:
    assert usb_device("/dev/ttyUSB3") == "ttyUSB3"
    assert usb_device("/dev/ttyACM0") is None  # CDC-ACM: no latency timer
    assert usb_device("fapemu://?latency=16ms") is None
