"""Sweep frames/s through a real pseudo-terminal at 9600 baud, over the theoretical rate.

Run: python bench/sweep_pty.py   (about 30 s; targets: >= 0.95 of the limit)

`fap-console sweep` (the real command, in-process) against `fap-emulator --pty`
at 9600 baud. The limits: stop-and-wait, 3 bytes out + 3 back = 6.25 ms a
frame (160/s); window 2, the sending wire, 3 bytes = 3.125 ms (320/s). The
emulator also models a board's turnaround (0.3 ms by default), which no
console can hide; rows with `--turnaround 0` show the console's own share.
"""

from __future__ import annotations

import contextlib
import io
import json
import sys

from pty_board import pty_board
from report import emit, table

from fap_console.cli import main

TARGET = 0.95
BAUD = 9600
REPEAT = 2  # 1021 frames a run


def sweep(port: str, window: int) -> dict:
    out, err = io.StringIO(), io.StringIO()
    argv = ["sweep", "--port", port, "--servo", "1", "--repeat", str(REPEAT)]
    argv += ["--window", str(window), "--json", "--no-record"]
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(argv)
    record = json.loads(out.getvalue().splitlines()[-1])
    if code != 0:
        raise SystemExit(f"sweep failed: {err.getvalue().strip()}")
    return record


def raw_baseline(port: str, frames: int = 511) -> tuple[float, float]:
    """Stop-and-wait with bare pyserial and no console: what the pty and emulator allow.

    Returns (frames/s, mean round trip in ms); the gap to the console's row is
    the console's own share.
    """
    import time

    import serial

    link = serial.serial_for_url(port, baudrate=BAUD, timeout=1.0)
    try:
        start = time.perf_counter()
        for i in range(frames):
            frame = bytes([0x00, i % 256, 0xAA])
            link.write(frame)
            got = b""
            while len(got) < 3:
                chunk = link.read(link.in_waiting or 1)
                if not chunk:
                    raise SystemExit("raw baseline: the emulator did not answer within 1 s")
                got += chunk
            if got != frame:
                raise SystemExit(f"raw baseline: echo {got.hex()} for {frame.hex()}")
        elapsed = time.perf_counter() - start
    finally:
        link.close()
    return frames / elapsed, elapsed / frames * 1000


def ceiling(window: int, turnaround: float) -> float:
    """The best frames/s the emulated board allows, turnaround included."""
    byte = 10 / BAUD
    if window == 1:
        return 1 / (6 * byte + turnaround)
    if window == 2:
        # The next request goes out when a reply has fully arrived, so the
        # sending wire idles for one turnaround per frame.
        return 1 / (3 * byte + turnaround)
    return 1 / (3 * byte)


def main_() -> int:
    rows = []
    ratios: dict[str, float] = {}
    for turnaround in ("0.0003", "0"):
        with pty_board("--baud", str(BAUD), "--turnaround", turnaround) as port:
            rate, per_frame_ms = raw_baseline(port)
            best = ceiling(1, float(turnaround))
            rows.append(
                (
                    "1 (bare pyserial)",
                    f"{float(turnaround) * 1000:g} ms",
                    511,
                    rate,
                    160.0,
                    rate / 160,
                    rate / best,
                    per_frame_ms,
                    "",
                    "",
                )
            )
            ratios["baseline_pyserial" + ("" if turnaround != "0" else "/turnaround0")] = rate / 160
            for window in (1, 2, 3):
                r = sweep(port, window)
                limit = r["theoretical_per_s"]
                ratio = r["frames_per_s"] / limit
                best = ceiling(window, float(turnaround))
                key = f"window{window}" + ("" if turnaround != "0" else "/turnaround0")
                ratios[key] = ratio
                rows.append(
                    (
                        window,
                        f"{float(turnaround) * 1000:g} ms",
                        r["frames"],
                        r["frames_per_s"],
                        limit,
                        ratio,
                        r["frames_per_s"] / best,
                        r["rtt_ms"]["mean"],
                        r["rtt_ms"]["p99"],
                        "yes" if ratio >= TARGET else "NO",
                    )
                )
    table(
        f"sweep through a pty at {BAUD} baud (fap-emulator --pty); target >= {TARGET:g}",
        [
            "window",
            "turnaround",
            "frames",
            "frames/s",
            "limit/s",
            "of limit",
            "of ceiling",
            "rtt mean ms",
            "rtt p99 ms",
            "meets",
        ],
        rows,
    )
    headline = {k: ratios[k] for k in ("window1", "window2")}
    ok = all(v >= TARGET for v in headline.values())
    emit("sweep_pty", ratios, target=TARGET, **{"pass": ok})
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main_())
