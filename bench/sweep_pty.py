"""Sweeps through the console against bare pyserial loops, on the same boards, in one run.

Run: python bench/sweep_pty.py [--rounds N]   (about 3 minutes)

Two `fap-emulator --pty` boards at 9600 baud (their own processes: independent boards,
paced as the wire is, 0.3 ms turnaround): a plain one, and one whose every reply waits
16 ms more (a USB adapter's default latency timer, issue 19). Alternating, each round:

plain board
- bare: pyserial alone, write 3 bytes, read 3, 1,277 times (stop-and-wait);
- bare, 4 in flight: pyserial keeping 4 frames on the wire (what pipelining can get);
- console: `fap-console sweep --servo 1 --repeat 2` in-process (the same 1,277 frames;
  only the sweep's frames are timed) with --window 1, --window 2 and the default
  auto window;
- console, short: `sweep --servo 1 --step 4` (193 frames, the issue's own run) with
  the auto window;
16 ms board
- bare: stop-and-wait, 300 frames (each waits 23 ms: the latency is the point);
- bare, 9 in flight: pyserial keeping 9 frames on the wire;
- console: the same sweep with the default auto window, long and short.

A short sweep shows what the window costs at its ends: its first frame goes alone (one
round trip) and its last window drains (one more): about 50 ms over the 16 ms timer,
8 % of a 193-frame sweep, about 1 % of the 1,277-frame one.

Each figure is the best of its rounds (the machine is shared: the best run is the one
least disturbed). The sending wire's limit at 9600 baud is 320 three-byte frames a
second; a window that keeps it busy is measured against that, stop-and-wait against
the bare loop's round trip. The load average is printed with every round.

Targets: console window 1 >= 0.97 of the bare loop; window 2 >= 0.95 of two frames per
bare round trip; auto >= 0.95 of the sending wire on the plain board and >= 0.90 over
the 16 ms latency (issue 19), with no flag, long and short.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import os
import sys
import time

from pty_board import pty_board
from report import emit, table

from fap_console.cli import main

BAUD = 9600
SENDING_WIRE = BAUD / 10 / 3
"""Three-byte frames a second the console -> board wire carries at 9600 8N1."""
REPEAT = 2  # 1,277 frames a run: 128 -> 0, (0 -> 255 -> 0) twice, 0 -> 128
FRAMES = 1277
SHORT_STEP = 4  # 193 frames: 128 -> 0 -> 255 -> 0 -> 128 in steps of 4
SLOW_BARE_FRAMES = 300
TARGET_W1 = 0.97
TARGET_W2 = 0.95
TARGET_AUTO = 0.95
TARGET_AUTO_SLOW = 0.90


def sweep(port: str, window: str, short: bool = False) -> dict:
    out, err = io.StringIO(), io.StringIO()
    argv = ["sweep", "--port", port, "--servo", "1", "--json"]
    argv += ["--step", str(SHORT_STEP)] if short else ["--repeat", str(REPEAT)]
    argv += ["--no-record"] + (["--window", window] if window != "auto" else [])
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(argv)
    record = json.loads(out.getvalue().splitlines()[-1])
    if code != 0:
        raise SystemExit(f"sweep failed: {err.getvalue().strip()}")
    return record


def bare_loop(port: str, frames: int = FRAMES, window: int = 1) -> float:
    """pyserial alone, `window` frames kept on the wire (1: write 3, read 3); frames/s."""
    import serial

    link = serial.serial_for_url(port, baudrate=BAUD, timeout=1.0)
    try:
        start = time.perf_counter()
        sent = echoed = 0
        while echoed < frames:
            while sent < frames and sent - echoed < window:
                link.write(bytes([0x00, sent % 256, 0xAA]))
                sent += 1
            got = b""
            while len(got) < 3:
                chunk = link.read(3 - len(got))
                if not chunk:
                    raise SystemExit("bare loop: the emulator did not answer within 1 s")
                got += chunk
            if got != bytes([0x00, echoed % 256, 0xAA]):
                raise SystemExit(f"bare loop: echo {got.hex()} for frame {echoed}")
            echoed += 1
        elapsed = time.perf_counter() - start
    finally:
        link.close()
    return frames / elapsed


def load() -> str:
    return f"{os.getloadavg()[0]:.1f}"


def main_() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=3)
    args = parser.parse_args()
    runs: dict[str, list[float]] = {}
    windows: list[int] = []
    rows = []

    def keep(name: str, value: float) -> str:
        runs.setdefault(name, []).append(value)
        return f"{value:.1f}"

    with (
        pty_board("--baud", str(BAUD)) as plain,
        pty_board("--baud", str(BAUD), "--latency", "16ms") as slow,
    ):
        for n in range(1, args.rounds + 1):
            row = [str(n), load()]
            row.append(keep("bare", bare_loop(plain)))
            row.append(keep("bare4", bare_loop(plain, window=4)))
            row.append(keep("w1", sweep(plain, "1")["frames_per_s"]))
            row.append(keep("w2", sweep(plain, "2")["frames_per_s"]))
            auto = sweep(plain, "auto")
            row.append(keep("auto", auto["frames_per_s"]))
            row.append(keep("short", sweep(plain, "auto", short=True)["frames_per_s"]))
            row.append(keep("slow_bare", bare_loop(slow, SLOW_BARE_FRAMES)))
            row.append(keep("slow_bare9", bare_loop(slow, window=9)))
            slow_auto = sweep(slow, "auto")
            row.append(keep("slow_auto", slow_auto["frames_per_s"]))
            row.append(keep("slow_short", sweep(slow, "auto", short=True)["frames_per_s"]))
            windows += [auto["window_max"], slow_auto["window_max"]]
            row.append(f"{auto['window_max']} / {slow_auto['window_max']}")
            row.append(load())
            rows.append(row)
    best = {name: max(values) for name, values in runs.items()}
    ratios = {
        "window1/bare": best["w1"] / best["bare"],
        "window2/2bare": best["w2"] / (2 * best["bare"]),
        "auto/sending_wire": best["auto"] / SENDING_WIRE,
        "auto/bare4": best["auto"] / best["bare4"],
        "latency16ms_auto/sending_wire": best["slow_auto"] / SENDING_WIRE,
        "latency16ms_auto/bare9": best["slow_auto"] / best["slow_bare9"],
        "short_auto/sending_wire": best["short"] / SENDING_WIRE,
        "latency16ms_short_auto/sending_wire": best["slow_short"] / SENDING_WIRE,
        "latency16ms_window1_bare/sending_wire": best["slow_bare"] / SENDING_WIRE,
    }
    table(
        f"sweeps through a pty at {BAUD} baud, frames/s: console vs bare pyserial, alternated",
        [
            "round", "load", "bare", "bare 4", "w1", "w2", "auto", "short",
            "16ms bare", "16ms bare 9", "16ms auto", "16ms short", "auto window",
            "load after",
        ],
        rows,
    )  # fmt: skip
    added_ms = (1 / best["w1"] - 1 / best["bare"]) * 1000
    print(
        f"best of {args.rounds}, plain board: window 1 {best['w1']:.1f}/s = "
        f"{ratios['window1/bare']:.3f} of bare {best['bare']:.1f}/s (target {TARGET_W1}; the "
        f"console adds {added_ms:.2f} ms a round trip); window 2 {ratios['window2/2bare']:.3f}"
        f" of 2 x bare (target {TARGET_W2}); auto {best['auto']:.1f}/s = "
        f"{ratios['auto/sending_wire']:.3f} of the sending wire's {SENDING_WIRE:.0f}/s "
        f"(target {TARGET_AUTO}), {ratios['auto/bare4']:.3f} of bare with 4 in flight"
    )
    print(
        f"best of {args.rounds}, 16 ms latency: auto {best['slow_auto']:.1f}/s = "
        f"{ratios['latency16ms_auto/sending_wire']:.3f} of the sending wire (target "
        f"{TARGET_AUTO_SLOW}), {ratios['latency16ms_auto/bare9']:.3f} of bare with 9 in "
        f"flight ({best['slow_bare9']:.1f}/s); stop-and-wait, bare: {best['slow_bare']:.1f}/s"
        f" = {ratios['latency16ms_window1_bare/sending_wire']:.3f}"
    )
    print(
        f"best of {args.rounds}, short sweeps (--step {SHORT_STEP}, 193 frames), auto: plain "
        f"{best['short']:.1f}/s = {ratios['short_auto/sending_wire']:.3f} of the sending wire "
        f"(target {TARGET_AUTO}); 16 ms latency {best['slow_short']:.1f}/s = "
        f"{ratios['latency16ms_short_auto/sending_wire']:.3f} (target {TARGET_AUTO_SLOW})"
    )
    ok = (
        ratios["window1/bare"] >= TARGET_W1
        and ratios["window2/2bare"] >= TARGET_W2
        and ratios["auto/sending_wire"] >= TARGET_AUTO
        and ratios["latency16ms_auto/sending_wire"] >= TARGET_AUTO_SLOW
        and ratios["short_auto/sending_wire"] >= TARGET_AUTO
        and ratios["latency16ms_short_auto/sending_wire"] >= TARGET_AUTO_SLOW
    )
    emit(
        "sweep_pty",
        {**ratios, "added_ms": added_ms},
        best={k: round(v, 1) for k, v in best.items()},
        auto_window_max=windows,
        **{"pass": ok},
    )
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main_())
