"""The board on its cable, on virtual time: pacing, turnaround, resync timing and every fault."""

from __future__ import annotations

import pytest
from board_answers import FD

from emulator.faults import GARBAGE
from emulator.model import BoardModel
from emulator.options import BoardConfig, parse_query
from fap_console.protocol import FastRead, ReplyDecoder, SetServo, Skipped

BYTE = 10 / 9600
TURNAROUND = 0.0003


def model(query: str = "") -> BoardModel:
    return BoardModel(parse_query(query))


def arrival_times(m: BoardModel, start: float, until: float) -> list[tuple[float, bytes]]:
    """Step the model from deadline to deadline, noting when each reply byte is readable."""
    seen = []
    now = start
    while True:
        deadline = m.next_deadline()
        if deadline is None or deadline > until:
            return seen
        now = deadline
        data = m.read(now)
        if data:
            seen.append((now, data))


def test_three_byte_exchange_at_9600_takes_6_25_ms_plus_turnaround() -> None:
    m = model()
    t0 = 100.0
    m.write(SetServo(1, 0x3A).encode(), t0)
    seen = arrival_times(m, t0, t0 + 1)
    assert b"".join(d for _, d in seen) == SetServo(1, 0x3A).encode()
    elapsed = seen[-1][0] - t0
    expected = 6 * BYTE + TURNAROUND
    assert expected == pytest.approx(0.00625 + 0.0003)
    assert elapsed == pytest.approx(expected, rel=0.10)
    # Each reply byte crosses on its own: first byte after 3 in + turnaround + 1 out.
    assert seen[0][0] - t0 == pytest.approx(4 * BYTE + TURNAROUND, rel=0.01)


def test_five_byte_exchange_and_custom_turnaround() -> None:
    m = model("turnaround=2ms&baud=19200")
    m.write(FastRead().encode(), 0.0)
    seen = arrival_times(m, 0.0, 1.0)
    assert seen[-1][0] == pytest.approx(10 * 10 / 19200 + 0.002, rel=0.01)


def test_nothing_arrives_early() -> None:
    m = model()
    m.write(SetServo(1, 1).encode(), 0.0)
    assert m.read(6 * BYTE + TURNAROUND - 1e-6) == bytes([0x00, 0x01])
    assert m.read(6 * BYTE + TURNAROUND) == bytes([0xAA])


def test_baud_zero_is_instant() -> None:
    m = model("baud=0&turnaround=0")
    m.write(SetServo(3, 9).encode(), 5.0)
    assert m.read(5.0) == SetServo(3, 9).encode()


def test_the_board_only_has_a_byte_once_it_has_crossed() -> None:
    m = model("turnaround=0")
    m.write(SetServo(1, 0x42).encode(), 0.0)
    assert m.out_waiting(0.0) == 3
    m.advance(2.5 * BYTE)
    assert m.firmware.commanded[0] == 0 and m.out_waiting(2.5 * BYTE) == 1
    m.advance(3 * BYTE)
    assert m.firmware.commanded[0] == 0x42 and m.out_waiting(3 * BYTE) == 0


def test_pipelined_requests_are_limited_by_the_sending_wire() -> None:
    m = model("turnaround=0")
    frames = b"".join(SetServo(1 + i % 4, i).encode() for i in range(32))
    m.write(frames, 0.0)
    seen = arrival_times(m, 0.0, 10.0)
    assert b"".join(d for _, d in seen) == frames
    # 96 bytes in at 960 B/s, the last echo one frame behind: 99 byte-times.
    assert seen[-1][0] == pytest.approx(99 * BYTE, rel=0.01)


def test_bad_checksum_answered_once_after_an_idle_gap_of_three_byte_times() -> None:
    m = model()
    m.write(bytes([0x00, 0x3A, 0x00]), 0.0)
    seen = arrival_times(m, 0.0, 1.0)
    assert b"".join(d for _, d in seen) == FD
    assert seen[-1][0] == pytest.approx(3 * BYTE + 3 * BYTE + TURNAROUND + 3 * BYTE, rel=0.01)


def test_bad_request_then_good_one_back_to_back() -> None:
    m = model()
    m.write(bytes([0x00, 0x3A, 0x00]) + SetServo(2, 7).encode(), 0.0)
    seen = arrival_times(m, 0.0, 1.0)
    assert b"".join(d for _, d in seen) == FD + SetServo(2, 7).encode()


def test_idle_gap_at_baud_zero_is_5_ms() -> None:
    m = model("baud=0&turnaround=0")
    m.write(bytes([0x05, 1, 2]), 0.0)
    assert m.read(0.0049) == b""
    assert m.read(0.005) == FD


def test_reset_link_forgets_wires_and_partial_requests() -> None:
    m = model()
    m.write(bytes([0x05, 1]), 0.0)
    m.reset_link(0.0001)
    m.write(SetServo(1, 2).encode(), 0.001)
    assert b"".join(d for _, d in arrival_times(m, 0.001, 1.0)) == SetServo(1, 2).encode()


def test_console_buffer_is_bounded() -> None:
    m = model("baud=0")
    m.write(FastRead().encode() * 1000, 0.0)
    assert m.in_waiting(1.0) == 4096
    assert m.counters["overrun"] == 5000 - 4096


# -- faults ---------------------------------------------------------------------------


def replies(m: BoardModel, requests: list[bytes], t: float = 0.0) -> list[bytes]:
    """Send each request, stop-and-wait style, and collect what comes back within 50 ms."""
    out = []
    for req in requests:
        m.write(req, t)
        t += 0.05
        out.append(m.read(t))
    return out


def test_faults_are_off_by_default() -> None:
    m = model("baud=0")
    reqs = [SetServo(1, v).encode() for v in range(10)]
    assert replies(m, reqs) == reqs


def test_drop_every_third_reply() -> None:
    m = model("baud=0&drop=3")
    reqs = [SetServo(1, v).encode() for v in range(7)]
    got = replies(m, reqs)
    assert got == [r if (i + 1) % 3 else b"" for i, r in enumerate(reqs)]
    assert m.injector.counters["dropped"] == 2


def test_drop_all_is_a_hung_board() -> None:
    m = model("baud=0&drop=all")
    assert replies(m, [SetServo(1, 1).encode()] * 5) == [b""] * 5
    # The firmware still acted on the commands: only the replies are lost.
    assert m.firmware.commanded[0] == 1


def test_corrupt_every_second_reply_checksum() -> None:
    m = model("baud=0&corrupt=2")
    got = replies(m, [SetServo(1, 5).encode()] * 4)
    assert got[0] == got[2] == SetServo(1, 5).encode()
    assert got[1] == got[3] == bytes([0x00, 0x05, 0xAA ^ 0xFF])
    dec = ReplyDecoder()
    assert dec.feed(got[1]) + dec.flush() == [Skipped(got[1])]


def test_garbage_before_every_reply_cannot_start_a_frame_and_is_resynced() -> None:
    m = model("baud=0&garbage=7")
    got = replies(m, [SetServo(4, 9).encode()])[0]
    assert got[:7] == (GARBAGE * 2)[:7] and got[7:] == SetServo(4, 9).encode()
    assert not set(got[:7]) & (set(range(7)) | {0xFF})
    dec = ReplyDecoder()
    events = dec.feed(got) + dec.flush()
    assert isinstance(events[0], Skipped) and len(events[0].data) == 7
    assert len(events) == 2


def test_split_puts_a_gap_between_reply_bytes() -> None:
    m = model("baud=0&turnaround=0&split=2ms")
    m.write(SetServo(1, 1).encode(), 0.0)
    assert m.read(0.0) == b"\x00"
    assert m.read(0.0019) == b""
    assert m.read(0.002) == b"\x01"
    assert m.read(0.004) == b"\xaa"


def test_latency_delays_the_reply() -> None:
    m = model("latency=50ms")
    m.write(SetServo(1, 1).encode(), 0.0)
    seen = arrival_times(m, 0.0, 1.0)
    assert seen[-1][0] == pytest.approx(6 * BYTE + TURNAROUND + 0.05, rel=0.01)


def test_faults_change_at_run_time_and_clear() -> None:
    m = model("baud=0")
    m.injector.set("drop", 1)
    assert replies(m, [SetServo(1, 1).encode()]) == [b""]
    m.injector.clear()
    assert replies(m, [SetServo(1, 1).encode()]) == [SetServo(1, 1).encode()]


def test_configure_applies_only_what_is_given() -> None:
    m = model("mode=manual&rc=1,2,3,4")
    m.configure(BoardConfig())
    assert m.firmware.mode == "manual" and m.firmware.sticks.fixed == (1, 2, 3, 4)
    m.configure(parse_query("rc=drift&baud=0"))
    assert m.firmware.sticks.fixed is None and m.baud == 0


def test_unread_bytes_are_due_at_once() -> None:
    """A server that advanced the model for another reason must not sleep on bytes it holds."""
    m = model()
    m.write(SetServo(1, 1).encode(), 0.0)
    m.advance(1.0)  # e.g. a status() call moved the reply into the console's buffer
    assert m.next_deadline() == 1.0
    assert m.read(1.0) == SetServo(1, 1).encode()
    assert m.next_deadline() is None
