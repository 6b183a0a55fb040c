"""The fapemu:// pyserial handler: every command through serial_for_url, timeouts, named boards."""

from __future__ import annotations

import threading
import time

import pytest
import serial
from board_answers import FD, FE, FF, check_manual_answers, exchange
from waiting import DEADLINE

import emulator
from fap_console.protocol import FastRead, FastWrite, ReadIn, SetServo


@pytest.fixture
def fast_port():
    port = serial.serial_for_url("fapemu://?baud=0&rc=11,22,33,44", timeout=1)
    yield port
    port.close()


def test_every_command_in_auto(fast_port: serial.SerialBase) -> None:
    p = fast_port
    for servo in range(1, 5):
        req = SetServo(servo, 0x10 * servo).encode()
        assert exchange(p, req, 3) == req
    for index in range(4):
        assert exchange(p, ReadIn(index).encode(), 3) == bytes([0x04, 0x10 * (index + 1), 0xAA])
    req = FastWrite((7, 8, 9)).encode()
    assert exchange(p, req, 5) == req
    assert exchange(p, FastRead().encode(), 5) == bytes([0x06, 7, 8, 9, 0xAA])
    assert exchange(p, bytes([0x04, 0x04, 0xAA]), 3) == FF
    assert exchange(p, bytes([0x07, 0x00, 0xAA]), 3) == FF
    assert exchange(p, bytes([0x00, 0x3A, 0x00]), 3) == FD
    assert exchange(p, SetServo(1, 1).encode(), 3) == SetServo(1, 1).encode()


def test_every_command_in_manual() -> None:
    with serial.serial_for_url("fapemu://?mode=manual&baud=0&rc=11,22,33,44", timeout=1) as p:
        check_manual_answers(p)
        assert exchange(p, bytes([0x04, 0x09, 0xAA]), 3) == FF
        assert exchange(p, bytes([0xEE, 0x00, 0xAA]), 3) == FF
        assert exchange(p, bytes([0x05, 1, 2, 3, 0x00]), 3) == FD


def test_lone_bad_checksum_gets_exactly_one_error_and_the_next_request_is_served(
    fast_port: serial.SerialBase,
) -> None:
    p = fast_port
    p.write(bytes([0x00, 0x3A, 0x00]))
    assert p.read(3) == FD
    p.timeout = 0.05
    assert p.read(1) == b""
    p.timeout = 1
    assert exchange(p, SetServo(2, 5).encode(), 3) == SetServo(2, 5).encode()


# -- timing ---------------------------------------------------------------------------


def test_three_byte_exchange_end_to_end_at_9600() -> None:
    """Never early: an exchange through the handler takes at least 6.25 ms + 0.3 ms. How
    close to it is the model's (tests/emulator/test_model.py, on virtual time): on the wall
    clock a loaded machine only adds, by however much it is loaded."""
    expected = 6 * 10 / 9600 + 0.0003
    with serial.serial_for_url("fapemu://", timeout=1) as p:
        times = []
        for i in range(15):
            req = SetServo(1, i).encode()
            t0 = time.perf_counter()
            p.write(req)
            assert p.read(3) == req
            times.append(time.perf_counter() - t0)
    assert min(times) >= expected * 0.9, times


def test_write_is_accepted_at_once_and_crosses_at_the_baud() -> None:
    with serial.serial_for_url("fapemu://?baud=300", timeout=1) as p:
        data = FastRead().encode() * 4  # 20 bytes = 667 ms at 300 baud
        t0 = time.perf_counter()
        assert p.write(data) == 20
        assert p.out_waiting > 0  # accepted, not yet sent: write did not wait for the wire
        p.flush()
        assert time.perf_counter() - t0 >= 20 * 10 / 300 * 0.9
        assert p.out_waiting == 0


# -- pyserial semantics -----------------------------------------------------------------


def test_read_timeouts(fast_port: serial.SerialBase) -> None:
    p = fast_port
    p.timeout = 0
    assert p.read(3) == b""
    p.timeout = 0.05
    t0 = time.perf_counter()
    assert p.read(3) == b""
    assert 0.045 <= time.perf_counter() - t0 < DEADLINE  # it waited, and it returned
    p.write(SetServo(1, 1).encode() * 2)
    p.timeout = None
    assert p.read(6) == SetServo(1, 1).encode() * 2


def test_in_waiting_counts_what_has_arrived() -> None:
    with serial.serial_for_url("fapemu://?baud=9600", timeout=1) as p:
        assert p.in_waiting == 0
        p.write(SetServo(1, 1).encode())
        assert p.in_waiting == 0  # nothing can be back before 6.5 ms
        deadline = time.monotonic() + 2
        while p.in_waiting < 3 and time.monotonic() < deadline:
            p.read(0)
        assert p.in_waiting == 3
        p.reset_input_buffer()
        assert p.in_waiting == 0


def test_cancel_read_wakes_a_blocked_reader() -> None:
    with serial.serial_for_url("fapemu://?baud=0&drop=all", timeout=None) as p:
        got: list[bytes] = []
        reader = threading.Thread(target=lambda: got.append(p.read(3)))
        reader.start()
        deadline = time.monotonic() + 5
        while reader.is_alive() and time.monotonic() < deadline:
            p.cancel_read()
            reader.join(0.01)
        assert not reader.is_alive()
        assert got == [b""]


def test_closed_port_refuses_io() -> None:
    p = serial.serial_for_url("fapemu://?baud=0")
    p.close()
    assert not p.is_open
    with pytest.raises(serial.PortNotOpenError):
        p.write(b"\x00")
    with pytest.raises(serial.PortNotOpenError):
        p.read(1)
    p.open()
    p.timeout = 1
    assert exchange(p, SetServo(1, 1).encode(), 3) == SetServo(1, 1).encode()
    p.close()


def test_do_not_open_then_open() -> None:
    p = serial.serial_for_url("fapemu://?baud=0", do_not_open=True, timeout=1)
    assert not p.is_open
    p.open()
    assert exchange(p, FastRead().encode(), 5) == bytes([6, 0, 0, 0, 0xAA])
    p.close()


# -- named boards --------------------------------------------------------------------------


def test_named_board_is_shared_with_get_board_and_kept_across_reconnects(board_name: str) -> None:
    board = emulator.get_board(board_name)
    url = f"fapemu://{board_name}?baud=0&rc=5,6,7,8"
    with serial.serial_for_url(url, timeout=1) as p:
        assert exchange(p, SetServo(2, 99).encode(), 3) == SetServo(2, 99).encode()
    assert board.commanded == (0, 99, 0, 0)
    board.set_mode("manual")
    assert board.mode == "manual"
    with serial.serial_for_url(url, timeout=1) as p:
        # Same board: the mode set from "the UI" holds, the options are not re-applied.
        assert exchange(p, SetServo(2, 1).encode(), 3) == FE
        assert exchange(p, ReadIn(1).encode(), 3) == bytes([0x04, 6, 0xAA])
        board.set_rc((50, 60, 70, 80))
        assert exchange(p, FastRead().encode(), 5) == bytes([0x06, 50, 60, 70, 0xAA])
        board.set_mode("auto")
        assert exchange(p, ReadIn(1).encode(), 3) == bytes([0x04, 99, 0xAA])
    status = board.status()
    assert status["mode"] == "auto" and status["commanded"] == [0, 99, 0, 0]
    assert status["rc"] == [50, 60, 70, 80] and status["baud"] == 0
    assert board.outputs == (0, 99, 0, 0)
    assert board.angles[1] == pytest.approx(20 + 99 * 60 / 255)


def test_options_given_before_first_open_configure_the_board(board_name: str) -> None:
    board = emulator.get_board(board_name)
    board.set_mode("manual")
    with serial.serial_for_url(f"fapemu://{board_name}?baud=0", timeout=1) as p:
        assert exchange(p, SetServo(1, 1).encode(), 3) == FE  # no mode option: kept
    assert board.status()["baud"] == 0


def test_ranges_set_each_servos_permitted_angles(board_name: str) -> None:
    board = emulator.get_board(board_name)
    url = f"fapemu://{board_name}?baud=0&ranges=20:80,20:80,0:90,-45:45"
    with serial.serial_for_url(url, timeout=1) as p:
        assert (
            exchange(p, FastWrite((0x3A, 255, 0)).encode(), 5) == FastWrite((0x3A, 255, 0)).encode()
        )
        assert exchange(p, SetServo(4, 51).encode(), 3) == SetServo(4, 51).encode()
    assert board.angles == pytest.approx((33.65, 80.0, 0.0, -45 + 51 * 90 / 255), abs=0.01)
    assert board.status()["ranges"] == [[20, 80], [20, 80], [0, 90], [-45, 45]]


def test_unnamed_boards_are_private() -> None:
    with (
        serial.serial_for_url("fapemu://?baud=0", timeout=1) as a,
        serial.serial_for_url("fapemu://?baud=0", timeout=1) as b,
    ):
        exchange(a, SetServo(1, 42).encode(), 3)
        assert exchange(b, ReadIn(0).encode(), 3) == bytes([0x04, 0, 0xAA])


def test_a_named_board_takes_one_port_at_a_time(board_name: str) -> None:
    with (
        serial.serial_for_url(f"fapemu://{board_name}?baud=0"),
        pytest.raises(serial.SerialException, match="already open"),
    ):
        serial.serial_for_url(f"fapemu://{board_name}")


def test_unplug_and_replug(board_name: str) -> None:
    board = emulator.get_board(board_name)
    url = f"fapemu://{board_name}?baud=0"
    p = serial.serial_for_url(url, timeout=None)
    exchange(p, SetServo(3, 33).encode(), 3)
    errors: list[Exception] = []

    def blocked_read() -> None:
        try:
            p.read(3)
        except serial.SerialException as e:
            errors.append(e)

    reader = threading.Thread(target=blocked_read)
    reader.start()
    board.unplug()
    reader.join(5)
    assert not reader.is_alive()
    assert errors and "disconnected" in str(errors[0])
    with pytest.raises(serial.SerialException, match="disconnected"):
        p.write(ReadIn(2).encode())
    with pytest.raises(serial.SerialException, match="disconnected"):
        p.read(1)
    with pytest.raises(serial.SerialException, match="unplugged"):
        serial.serial_for_url(url)
    assert board.status()["plugged"] is False
    p.close()
    board.replug()
    with serial.serial_for_url(url, timeout=1) as q:
        # A reconnect finds the same board: it kept its servo values.
        assert exchange(q, ReadIn(2).encode(), 3) == bytes([0x04, 33, 0xAA])


# -- faults through the handler ------------------------------------------------------------


def test_faults_from_the_url() -> None:
    with serial.serial_for_url("fapemu://?baud=0&garbage=2&corrupt=1", timeout=1) as p:
        assert exchange(p, SetServo(1, 1).encode(), 5) == bytes([0x3C, 0x99, 0x00, 0x01, 0x55])


def test_faults_at_run_time(board_name: str) -> None:
    board = emulator.get_board(board_name)
    with serial.serial_for_url(f"fapemu://{board_name}?baud=0", timeout=0.1) as p:
        board.set_fault("drop", "all")
        assert exchange(p, SetServo(1, 1).encode(), 3) == b""
        board.set_fault("drop", 0)
        board.set_fault("latency", 0.03)
        t0 = time.perf_counter()
        assert exchange(p, SetServo(1, 2).encode(), 3) == SetServo(1, 2).encode()
        assert time.perf_counter() - t0 >= 0.03 * 0.9
        board.set_fault("split", 0.01)
        t0 = time.perf_counter()
        assert exchange(p, SetServo(1, 3).encode(), 3) == SetServo(1, 3).encode()
        assert time.perf_counter() - t0 >= 0.03 + 2 * 0.01 * 0.9
        board.clear_faults()
        assert board.faults == {
            "drop": 0,
            "corrupt": 0,
            "garbage": 0,
            "split": 0,
            "latency": 0,
            "noise": 0,
        }
        with pytest.raises(ValueError, match="drop"):
            board.set_fault("drop", "lots")
        with pytest.raises(ValueError, match="unknown fault"):
            board.set_fault("explode", 1)


# -- bad URLs --------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("url", "names"),
    [
        ("fapemu://?mode=sideways", "mode"),
        ("fapemu://?baud=fast", "baud"),
        ("fapemu://?baud=-1", "baud"),
        ("fapemu://?rc=1,2,3", "rc"),
        ("fapemu://?rc=1,2,3,300", "rc"),
        ("fapemu://?turnaround=soon", "turnaround"),
        ("fapemu://?drop=some", "drop"),
        ("fapemu://?corrupt=-2", "corrupt"),
        ("fapemu://?garbage=1.5", "garbage"),
        ("fapemu://?split=nan", "split"),
        ("fapemu://?latency=-1", "latency"),
        ("fapemu://?ranges=20:80", "ranges"),
        ("fapemu://?ranges=20:20,20:80,20:80,20:80", "ranges"),
        ("fapemu://?boot=soon", "boot"),
        ("fapemu://?colour=blue", "colour"),
        ("fapemu://?baud=0&baud=1", "baud"),
        ("fapemu://bad name", "NAME"),
        ("fapemu://x/y", "NAME"),
    ],
)
def test_bad_url_options_name_the_option(url: str, names: str) -> None:
    with pytest.raises(serial.SerialException) as info:
        serial.serial_for_url(url)
    message = str(info.value)
    assert names in message and "\n" not in message


def test_a_named_board_on_virtual_time(board_name: str) -> None:
    """The handler paces by the board's clock: with a virtual one, time moves only when told."""
    now = [1000.0]
    emulator.get_board(board_name, clock=lambda: now[0])
    with serial.serial_for_url(f"fapemu://{board_name}", timeout=0) as p:
        p.write(SetServo(1, 9).encode())
        now[0] += 6 * 10 / 9600 + 0.0003 - 1e-6
        assert p.read(3) == bytes([0x00, 0x09])
        now[0] += 1e-6
        assert p.read(3) == bytes([0xAA])
    with pytest.raises(ValueError, match="another clock"):
        emulator.get_board(board_name, clock=lambda: 0.0)
