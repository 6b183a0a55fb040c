"""One round trip everywhere: the link step reports the client's own figure (the status line's
RTT), and the latency hint names the real USB device's timer file, or none."""

from __future__ import annotations

import os
from pathlib import Path

from fap_console.client import BoardClient
from fap_console.client.latency import SAMPLES, LatencyAdvisor, usb_device, wire_time
from fap_console.config import ConsoleConfig
from fap_console.preflight.model import StepReport
from fap_console.preflight.runner import Preflight


class Quiet:
    """A person for the link step alone: it asks nothing, and nothing is asked of hands."""

    def tell(self, text: str, cue: str = "") -> None:
        pass

    last: StepReport | None = None

    def ask(self, text: str, keys: str) -> str:
        found = (self.last.summary, self.last.evidence) if self.last else None
        raise AssertionError(f"the link step asked {text!r} after {found}")

    def show(self, text: str) -> None:
        pass

    def begin(self, name: str) -> None:
        pass

    def done(self, step: StepReport) -> None:
        self.last = step

    def check(self) -> None:
        pass


class StillClock:
    """The client's monotonic clock, standing still: every round trip it times is 0 ms."""

    def __call__(self) -> float:
        return 1000.0


def test_the_link_step_reports_the_clients_round_trip_not_its_own_timing(
    board_name: str,
) -> None:
    """The step used to time each request on its own thread (22 ms) while the status line
    showed the client's 7 ms. With the client's clock standing still the client times 0 ms
    however long the calls take: the step must say exactly that."""
    with BoardClient(
        f"fapemu://{board_name}?baud=0", ConsoleConfig(), clock=StillClock(), polling=False
    ) as client:
        client.start()
        report = Preflight(client, client.config, Quiet(), steps=["link"]).run()
        status = client.snapshot().rtt
    link = report.step("link")
    assert link is not None and link.result == "PASS", link
    assert link.evidence["rtt_ms"]["mean"] == link.evidence["rtt_ms"]["max"] == 0.0
    assert link.evidence["rtt_ms"]["count"] == 10
    assert "the status line's RTT" in link.evidence["rtt_ms"]["definition"]
    assert link.summary.startswith("board answers, round trip 0.0 ms")
    assert status.last == 0.0 and status.count >= 10


def test_the_latency_hint_names_the_real_usb_devices_file(tmp_path: Path) -> None:
    by_id = tmp_path / "usb-FTDI_FT232R_USB_UART_A9XYZ-if00-port0"
    by_id.symlink_to("/dev/ttyUSB7")  # as /dev/serial/by-id links to the device
    assert usb_device(str(by_id)) == "ttyUSB7"
    advisor = LatencyAdvisor(9600, usb_device(str(by_id)))
    said = [advisor.add(wire_time(3, 3, 9600) + 0.016, 3, 3) for _ in range(SAMPLES)]
    assert said[-1] is not None
    assert "cat /sys/bus/usb-serial/devices/ttyUSB7/latency_timer" in said[-1]


def test_a_pty_is_no_usb_device_and_its_hint_names_no_timer_file(tmp_path: Path) -> None:
    master, slave = os.openpty()
    try:
        link = tmp_path / "fapboard"
        link.symlink_to(os.ttyname(slave))  # as fap-emulator --pty links its device
        assert usb_device(str(link)) is None
        advisor = LatencyAdvisor(9600, usb_device(str(link)))
        said = [advisor.add(wire_time(3, 3, 9600) + 0.016, 3, 3) for _ in range(SAMPLES)]
        assert said[-1] is not None
        assert "latency_timer" not in said[-1] and "ttyUSB" not in said[-1]
        assert "no USB serial device" in said[-1]
    finally:
        os.close(master)
        os.close(slave)
