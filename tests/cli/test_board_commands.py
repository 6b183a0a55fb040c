"""Every board subcommand's happy path and JSON shape, against the emulator through fapemu://."""

from __future__ import annotations

import json
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

FAST = "fapemu://?baud=0"


def test_ports_lists_serial_ports_and_the_emulator(cli) -> None:
    run = cli("ports", "--json")
    assert run.code == 0
    *rows, final = [json.loads(line) for line in run.out.splitlines()]
    keys = {"device", "description", "vid_pid", "serial_number", "by_id", "latency_ms", "hwid"}
    assert all(set(r) == keys | {"emulator"} for r in rows)
    assert rows[-1]["device"] == "fapemu://" and rows[-1]["emulator"] is True
    # Like every --json command, it ends with its "ok" object (a user trial: it did not).
    assert final == {"command": "ports", "ports": len(rows), "ok": True}
    text = cli("ports")
    assert text.code == 0 and "fapemu://" in text.out


def test_ports_shows_usb_ids_by_id_names_and_a_slow_latency_timer() -> None:
    from fap_console.commands.ports import EMULATOR, by_id_lines, latency_note, table_rows
    from fap_console.link.ports import PortInfo

    by_id = "/dev/serial/by-id/usb-FTDI_FT232R_USB_UART_A9XYZ-if00-port0"
    ftdi = PortInfo(
        "/dev/ttyUSB0",
        "FT232R USB UART",
        "0403:6001",
        "A9XYZ",
        (by_id,),
        16,
        "USB VID:PID=0403:6001 SER=A9XYZ LOCATION=1-1:1.0 LINK=" + by_id,
    )
    header, body = table_rows([ftdi, EMULATOR])
    assert header == ("device", "description", "usb id", "serial", "latency")
    assert body[0] == ("/dev/ttyUSB0", "FT232R USB UART", "0403:6001", "A9XYZ", "16 ms")
    assert by_id_lines([ftdi]) == [f"/dev/ttyUSB0 is also {by_id}"]
    assert latency_note([ftdi]) == (
        "latency: /dev/ttyUSB0 holds replies up to 16 ms (its USB adapter's latency timer); "
        "for round trips near the wire's 6 ms: "
        "echo 1 | sudo tee /sys/bus/usb-serial/devices/ttyUSB0/latency_timer"
    )
    # Columns nobody fills are left out; a 1 ms timer needs no note.
    assert table_rows([EMULATOR])[0] == ("device", "description")
    assert latency_note([PortInfo("/dev/ttyUSB1", latency_ms=1)]) is None


def test_send_reports_the_echo(cli) -> None:
    run = cli("send", "--port", FAST, "--no-record", "2", "77")
    assert (run.code, run.err) == (0, "")
    assert run.out.startswith("set servo 2 (elevator) to 77 (38.1°): echoed in ")


def test_send_json(cli) -> None:
    run = cli("send", "--port", FAST, "--no-record", "--json", "1", "0x80")
    assert run.code == 0
    (record,) = [json.loads(line) for line in run.out.splitlines()]
    assert record["ok"] is True
    assert (record["servos"], record["values"], record["names"]) == ([1], [128], ["rudder"])
    assert (record["sent"], record["reply"]) == ("0080aa", "0080aa")
    assert record["angles"] == [50.12]
    assert record["rtt_ms"] > 0


def test_send_to_a_board_in_manual_fails_with_the_board_error(cli) -> None:
    run = cli("send", "--port", "fapemu://?mode=manual&baud=0", "--no-record", "--yes", "3", "10")
    assert run.code == 1
    assert "safety pilot (0xFE)" in run.error_line()


def test_fast_write_json(cli) -> None:
    run = cli("fast-write", "--port", FAST, "--no-record", "--json", "--yes", "1", "2", "255")
    assert run.code == 0
    record = json.loads(run.out)
    assert record["ok"] is True
    assert (record["servos"], record["values"]) == ([1, 2, 3], [1, 2, 255])
    assert record["sent"] == record["reply"] == "050102ffaa"


def test_read_json_returns_four_values_or_three_with_fast(cli) -> None:
    # On the emulator in MANUAL with sticks held, a read returns the sticks.
    url = "fapemu://?mode=manual&rc=10,20,30,40&baud=0"
    run = cli("read", "--port", url, "--no-record", "--json")
    assert run.code == 0
    record = json.loads(run.out)
    assert record["values"] == [10, 20, 30, 40]
    assert record["names"] == ["rudder", "elevator", "throttle", "aux"]
    fast = cli("read", "--port", url, "--no-record", "--json", "--fast")
    assert fast.code == 0
    assert json.loads(fast.out)["values"] == [10, 20, 30]


def test_read_text_is_a_table(cli) -> None:
    run = cli("read", "--port", "fapemu://?mode=manual&rc=10,20,30,40&baud=0", "--no-record")
    assert run.code == 0
    assert "throttle" in run.out and "30" in run.out and "27.1°" in run.out


def test_config_names_and_default_port_reach_the_commands(cli, tmp_path: Path) -> None:
    config = tmp_path / "c.toml"
    config.write_text(f'port = "{FAST}"\n[servo.1]\nname = "yaw"\nlow = 0\nhigh = 255\n')
    run = cli("send", "--config", str(config), "--no-record", "1", "100")
    assert run.code == 0
    assert run.out.startswith("set servo 1 (yaw) to 100 (100.0°)")


def test_sweep_verifies_every_frame(cli) -> None:
    run = cli(
        "sweep", "--port", FAST, "--no-record", "--json", "--servo", "3", "--step", "16", "--yes"
    )
    assert run.code == 0
    record = json.loads(run.out)
    # 0, 16, ..., 240, 255 and back down: 17 up, 16 down.
    assert (record["frames"], record["verified"], record["failed"]) == (33, 33, {})
    assert record["ok"] is True and record["window"] == "auto"
    # baud=0 is an unpaced emulator: no wire limit to hold the rate against.
    assert record["frames_per_s"] > 0
    assert (record["wire_baud"], record["theoretical_per_s"], record["ratio"]) == (None,) * 3
    assert set(record["rtt_ms"]) == {"last", "mean", "p99"}


def test_sweep_text_repeat_and_window(cli) -> None:
    run = cli(
        "sweep", "--port", FAST, "--no-record", "--servo", "1", "--step", "32",
        "--repeat", "3", "--window", "2",
    )  # fmt: skip
    assert run.code == 0, run.err
    # 128 -> 0 in 4 steps, 0 -> 255 -> 0 three times (48), 0 -> 128 in 4 steps.
    assert "window 2: 57 frames" in run.out
    assert "verified 57/57 frames" in run.out
    assert "(no wire limit to compare with: the emulator at baud=0 is unpaced)" in run.out
    assert "errors: none" in run.out


@pytest.mark.parametrize("fault", ["corrupt=7", "drop=5", "garbage=3"])
def test_sweep_on_a_faulty_board_exits_1(cli, fault: str) -> None:
    url = f"fapemu://?baud=0&{fault}"
    run = cli("sweep", "--port", url, "--no-record", "--json", "--servo", "1", "--step", "32")
    record = json.loads(run.out.splitlines()[-1])
    if fault.startswith("garbage"):
        # Garbage between frames is skipped and counted; every echo still arrives.
        assert run.code == 0 and record["ok"] is True
        assert record["errors"]["skipped garbage"] > 0
        return
    assert run.code == 1
    assert record["ok"] is False and record["verified"] < record["frames"]
    assert "sweep failed" in run.error_line()
    failures = [json.loads(line) for line in run.out.splitlines()[:-1]]
    assert failures and all(f["event"] == "failure" for f in failures)


def test_sweep_on_a_silent_board_stops_soon(cli) -> None:
    run = cli(
        "sweep", "--boot-wait", "0", "--port", "fapemu://?drop=all", "--no-record", "--servo", "1"
    )
    assert run.code == 1
    assert "no answer to 5 frames in a row" in run.error_line()  # 5 timeouts, not 511


def test_check_passes_in_auto_and_writes_junit(cli, tmp_path: Path) -> None:
    junit = tmp_path / "report.xml"
    run = cli("check", "--port", FAST, "--no-record", "--junit", str(junit))
    assert run.code == 0, run.err
    assert "control: AUTO" in run.out and "13 checks: 13 passed, 0 failed" in run.out
    suite = ET.parse(junit).getroot().find("testsuite")
    assert suite is not None
    cases = suite.findall("testcase")
    assert len(cases) == 13 and suite.get("failures") == "0"
    names = [c.get("name") for c in cases]
    assert "bad checksum" in names and "unknown command" in names and "bad read index" in names
    assert all(c.find("failure") is None for c in cases)


def test_check_in_manual_expects_refusals(cli) -> None:
    run = cli("check", "--port", "fapemu://?mode=manual&baud=0", "--no-record", "--json")
    assert run.code == 0
    records = [json.loads(line) for line in run.out.splitlines()]
    summary = records[-1]
    assert (summary["mode"], summary["passed"], summary["failed"]) == ("MANUAL", 13, 0)
    sets = [r for r in records[:-1] if r["check"].startswith("set ")]
    assert [r["got"] for r in sets] == ["safety pilot (0xFE)"] * 4


def test_check_on_a_faulty_board_fails_and_says_which(cli, tmp_path: Path) -> None:
    junit = tmp_path / "report.xml"
    run = cli("check", "--port", "fapemu://?baud=0&drop=3", "--no-record", "--junit", str(junit))
    assert run.code == 1
    assert "check failed" in run.error_line()
    suite = ET.parse(junit).getroot().find("testsuite")
    assert suite is not None
    failed = [c for c in suite.findall("testcase") if c.find("failure") is not None]
    assert failed and int(suite.get("failures", "0")) == len(failed)
    failure = failed[0].find("failure")
    assert failure is not None and "expected" in failure.get("message", "")


def test_decode_a_capture_made_by_a_real_sweep(cli, tmp_path: Path) -> None:
    capture = tmp_path / "sweep.jsonl"
    run = cli("sweep", "--port", FAST, "--record", str(capture), "--servo", "2", "--step", "64")
    assert run.code == 0
    assert f"capture: {capture}" in run.err
    decoded = cli("decode", "--json", str(capture))
    assert decoded.code == 0
    records = [json.loads(line) for line in decoded.out.splitlines()]
    sets = [r for r in records if r.get("frame") == "SetServo"]
    echoes = [r for r in records if r.get("frame") == "ServoEcho"]
    # From its failsafe (128) down, up, down, back to failsafe, then failsafe once more.
    values = [128, 64, 0, 64, 128, 192, 255, 192, 128, 64, 0, 64, 128, 128]
    assert [int(r["hex"][2:4], 16) for r in sets] == values
    assert [r["hex"] for r in echoes] == [r["hex"] for r in sets]
    assert records[-1]["bad_lines"] == 0
    text = cli("decode", str(capture))
    assert "echo servo 2 (elevator) 255 (80.0°)" in text.out
