"""Sweep frames/s through a real pseudo-terminal at 9600 baud, over the theoretical rate.

Run: python bench/sweep_pty.py   (about 40 s; targets: >= 0.95 of the wire limit)

`fap-console sweep` (the real command, in-process) against `fap-emulator --pty`
at 9600 baud. Two limits per row:
- the wire alone: stop-and-wait, 3 bytes out + 3 back = 6.25 ms a frame
  (160/s); window 2 and up, the sending wire, 3 bytes = 3.125 ms (320/s);
- the board's own physical limit, the wire plus its turnaround (0.3 ms on the
  emulator by default, as a real board has one): a frame's round trip is
  6.55 ms, so W frames in flight allow W / 6.55 ms, at most the sending wire:
  152.7/s stop-and-wait, 305.3/s window 2, 320/s window 3.
Rows with `--turnaround 0` show the console's own share. Only the sweep's
frames are timed (not its loopback probe before, nor its failsafe frame after).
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
REPEAT = 2  # 1,277 frames a run: 128 -> 0, (0 -> 255 -> 0) twice, 0 -> 128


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


def wire_limit(window: int) -> float:
    """Frames/s the 9600-baud wire allows, nothing else counted."""
    byte = 10 / BAUD
    return 1 / (6 * byte) if window == 1 else 1 / (3 * byte)


def board_limit(window: int, turnaround: float) -> float:
    """Frames/s the emulated board allows: W round trips of wire + turnaround in flight,
    at most the sending wire (the next request leaves as the oldest reply lands)."""
    byte = 10 / BAUD
    return min(window / (6 * byte + turnaround), 1 / (3 * byte))


def main_() -> int:
    rows = []
    ratios: dict[str, float] = {}
    for turnaround in ("0.0003", "0"):
        t = float(turnaround)
        suffix = "" if t else "/turnaround0"
        with pty_board("--baud", str(BAUD), "--turnaround", turnaround) as port:
            rate, per_frame_ms = raw_baseline(port)
            wire, board = wire_limit(1), board_limit(1, t)
            rows.append(
                ("1 (bare pyserial)", f"{t * 1000:g} ms", 511, rate, wire, rate / wire,
                 board, rate / board, per_frame_ms, "", "")
            )  # fmt: skip
            ratios["baseline_pyserial" + suffix] = rate / wire
            ratios["baseline_pyserial/board" + suffix] = rate / board
            for window in (1, 2, 3):
                r = sweep(port, window)
                wire, board = wire_limit(window), board_limit(window, t)
                assert r["theoretical_per_s"] == round(wire, 3), r  # the command agrees
                of_wire = r["frames_per_s"] / wire
                ratios[f"window{window}" + suffix] = of_wire
                ratios[f"window{window}/board" + suffix] = r["frames_per_s"] / board
                rows.append(
                    (window, f"{t * 1000:g} ms", r["frames"], r["frames_per_s"], wire, of_wire,
                     board, r["frames_per_s"] / board, r["rtt_ms"]["mean"], r["rtt_ms"]["p99"],
                     "yes" if of_wire >= TARGET else "NO")
                )  # fmt: skip
    table(
        f"sweep through a pty at {BAUD} baud (fap-emulator --pty); target >= {TARGET:g} of wire",
        [
            "window",
            "turnaround",
            "frames",
            "frames/s",
            "wire/s",
            "of wire",
            "board/s",
            "of board",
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
