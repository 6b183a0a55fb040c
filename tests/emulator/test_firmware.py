"""The firmware model on its own: every command and error code, in both modes, on virtual time."""

from __future__ import annotations

import pytest
from board_answers import FD, FE, FF
from hypothesis import given
from hypothesis import strategies as st

from emulator.firmware import Firmware, Mode, idle_gap_for
from emulator.sticks import drift
from fap_console.protocol import ReplyDecoder, Skipped


def answers(fw: Firmware, data: bytes, now: float = 0.0) -> list[bytes]:
    return fw.receive(data, now)


@pytest.mark.parametrize("cmd", [0, 1, 2, 3])
def test_auto_servo_command_is_echoed_and_read_back(cmd: int) -> None:
    fw = Firmware()
    assert answers(fw, bytes([cmd, 0x3A, 0xAA])) == [bytes([cmd, 0x3A, 0xAA])]
    assert fw.commanded[cmd] == 0x3A
    assert answers(fw, bytes([0x04, cmd, 0xAA])) == [bytes([0x04, 0x3A, 0xAA])]


def test_auto_reads_are_zero_at_power_up() -> None:
    fw = Firmware()
    assert answers(fw, bytes([0x04, 0x02, 0xAA])) == [bytes([0x04, 0x00, 0xAA])]
    assert answers(fw, bytes([0x06, 0x11, 0x22, 0x33, 0xAA])) == [bytes([0x06, 0, 0, 0, 0xAA])]


def test_auto_fast_write_is_echoed_and_fast_read_returns_it() -> None:
    fw = Firmware()
    req = bytes([0x05, 0x10, 0x80, 0xF0, 0xAA])
    assert answers(fw, req) == [req]
    assert fw.commanded == (0x10, 0x80, 0xF0, 0)
    assert answers(fw, bytes([0x06, 0, 0, 0, 0xAA])) == [bytes([0x06, 0x10, 0x80, 0xF0, 0xAA])]


@pytest.mark.parametrize("mode", [Mode.AUTO, Mode.MANUAL])
def test_errors_in_both_modes(mode: Mode) -> None:
    fw = Firmware(mode=mode, rc=(1, 2, 3, 4))
    assert answers(fw, bytes([0x04, 0x04, 0xAA])) == [FF]  # read index above 3
    assert answers(fw, bytes([0x3C, 0x00, 0xAA])) == [FF]  # unknown command
    assert answers(fw, bytes([0xFF, 0xFF, 0xAA])) == [FF]
    assert fw.counters["general_errors"] == 3


def test_manual_refuses_servo_commands_and_changes_nothing() -> None:
    fw = Firmware(mode="manual", rc=(9, 8, 7, 6))
    for cmd in range(4):
        assert answers(fw, bytes([cmd, 0x3A, 0xAA])) == [FE]
    assert answers(fw, bytes([0x05, 1, 2, 3, 0xAA])) == [FE]
    assert fw.commanded == (0, 0, 0, 0)
    fw.set_mode(Mode.AUTO)
    assert answers(fw, bytes([0x06, 0, 0, 0, 0xAA])) == [bytes([0x06, 0, 0, 0, 0xAA])]


def test_manual_reads_return_the_sticks() -> None:
    fw = Firmware(mode="manual", rc=(9, 8, 7, 6))
    fw.receive(bytes([0x00, 0x3A, 0xAA]), 0.0)
    for i, v in enumerate((9, 8, 7, 6)):
        assert answers(fw, bytes([0x04, i, 0xAA])) == [bytes([0x04, v, 0xAA])]
    assert answers(fw, bytes([0x06, 0, 0, 0, 0xAA])) == [bytes([0x06, 9, 8, 7, 0xAA])]


def test_auto_commands_survive_a_manual_spell() -> None:
    fw = Firmware(rc=(9, 8, 7, 6))
    fw.receive(bytes([0x01, 0x77, 0xAA]), 0.0)
    fw.set_mode("manual")
    assert answers(fw, bytes([0x04, 0x01, 0xAA])) == [bytes([0x04, 8, 0xAA])]
    fw.set_mode("auto")
    assert answers(fw, bytes([0x04, 0x01, 0xAA])) == [bytes([0x04, 0x77, 0xAA])]


def test_drifting_sticks_move_smoothly_and_rc_stops_them() -> None:
    fw = Firmware(mode="manual")
    samples = [fw.receive(bytes([0x04, 0, 0xAA]), t)[0][1] for t in (0.0, 1.0, 2.0, 3.0)]
    assert len(set(samples)) > 1, "sticks should drift in MANUAL"
    # Smooth: 100 ms apart the value moves only a few counts.
    for t in (0.5, 2.5, 4.5):
        assert all(abs(a - b) <= 10 for a, b in zip(drift(t), drift(t + 0.1), strict=True))
    assert drift(12.3) == drift(12.3)  # deterministic
    fw.sticks.set((5, 5, 5, 5))
    assert {fw.receive(bytes([0x04, 0, 0xAA]), t)[0][1] for t in (0.0, 1.0, 7.0)} == {5}


def test_bad_checksum_gets_one_checksum_error_after_the_idle_gap() -> None:
    fw = Firmware(idle_gap=0.003)
    assert fw.receive(bytes([0x00, 0x3A, 0x00]), 1.0) == []
    assert fw.next_deadline() == pytest.approx(1.003)
    assert fw.poll(1.002) == []
    assert fw.poll(1.003) == [FD]
    assert fw.next_deadline() is None
    assert fw.poll(2.0) == []
    assert fw.receive(bytes([0x00, 0x3A, 0xAA]), 2.0) == [bytes([0x00, 0x3A, 0xAA])]


def test_bad_checksum_followed_by_a_good_request_in_time() -> None:
    fw = Firmware()
    out = fw.receive(bytes([0x00, 0x3A, 0x00]), 0.0) + fw.receive(bytes([0x01, 0x10, 0xAA]), 0.001)
    assert out == [FD, bytes([0x01, 0x10, 0xAA])]
    assert fw.commanded == (0, 0x10, 0, 0)
    assert fw.counters["checksum_errors"] == 1


def test_partial_request_is_a_checksum_error_after_the_gap() -> None:
    fw = Firmware(idle_gap=0.005)
    assert fw.receive(bytes([0x05, 0x01]), 0.0) == []
    assert fw.receive(bytes([0x02]), 0.004) == []  # a byte in time restarts the gap
    assert fw.poll(0.0085) == []
    assert fw.poll(0.0091) == [FD]


def test_idle_gap_is_three_byte_times() -> None:
    assert idle_gap_for(9600) == pytest.approx(3 * 10 / 9600)
    assert idle_gap_for(0) == pytest.approx(0.005)


@given(st.lists(st.binary(max_size=12), max_size=20), st.sampled_from(["auto", "manual"]))
def test_any_bytes_get_only_well_formed_replies(chunks: list[bytes], mode: str) -> None:
    """Whatever arrives, the board never raises and only sends frames a console can decode."""
    fw = Firmware(mode=mode)
    out = bytearray()
    t = 0.0
    for chunk in chunks:
        t += 0.001
        out += b"".join(fw.receive(chunk, t))
    out += b"".join(fw.poll(t + 1.0))
    assert fw.next_deadline() is None
    events = ReplyDecoder().feed(bytes(out))
    assert not any(isinstance(e, Skipped) for e in events)
    fed = sum(len(c) for c in chunks)
    # Each reply answers at least one request byte: never more replies than bytes in.
    assert len(events) <= fed


def test_the_request_log_keeps_the_newest_requests_with_marks_from_power_up() -> None:
    from emulator.firmware import RequestLog

    log = RequestLog(size=3)
    for v in range(5):
        log.add(bytes([0, v, 0xAA]))
    assert log.total == 5
    assert log.since(0) == [bytes([0, v, 0xAA]) for v in (2, 3, 4)]  # the oldest went first
    assert log.since(4) == [bytes([0, 4, 0xAA])]
    assert log.since(5) == []
