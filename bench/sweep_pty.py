"""A stop-and-wait sweep through the console against a bare pyserial loop, same board, same run.

Run: python bench/sweep_pty.py   (about 70 s; targets: console >= 0.97 of the bare loop,
window 2 >= 0.95 of two frames per bare round trip)

One `fap-emulator --pty` at 9600 baud (its own process: an independent board, paced as
the wire is, 0.3 ms turnaround) serves both, alternating three times:
- bare: pyserial alone, write 3 bytes, read 3, 1,277 times;
- console: `fap-console sweep --servo 1 --repeat 2` in-process (the same 1,277 frames;
  only the sweep's frames are timed), window 1 and window 2.
Each figure is the best of its three runs (the machine is shared: the best run is the
one least disturbed). The bare loop's round trip is what the pty, the emulator's pacing
and the wire allow; the gap to the console's is the console's own share.
"""

from __future__ import annotations

import contextlib
import io
import json
import sys
import time

from pty_board import pty_board
from report import emit, table

from fap_console.cli import main

TARGET = 0.97
TARGET_W2 = 0.95
BAUD = 9600
REPEAT = 2  # 1,277 frames a run: 128 -> 0, (0 -> 255 -> 0) twice, 0 -> 128
FRAMES = 1277
ROUNDS = 3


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


def bare_loop(port: str, frames: int = FRAMES) -> tuple[float, float]:
    """Stop-and-wait with bare pyserial: write 3 bytes, read 3. (frames/s, mean round trip ms)."""
    import serial

    link = serial.serial_for_url(port, baudrate=BAUD, timeout=1.0)
    try:
        start = time.perf_counter()
        for i in range(frames):
            frame = bytes([0x00, i % 256, 0xAA])
            link.write(frame)
            got = b""
            while len(got) < 3:
                chunk = link.read(3 - len(got))
                if not chunk:
                    raise SystemExit("bare loop: the emulator did not answer within 1 s")
                got += chunk
            if got != frame:
                raise SystemExit(f"bare loop: echo {got.hex()} for {frame.hex()}")
        elapsed = time.perf_counter() - start
    finally:
        link.close()
    return frames / elapsed, elapsed / frames * 1000


def main_() -> int:
    bare: list[tuple[float, float]] = []
    w1: list[dict] = []
    w2: list[dict] = []
    rows = []
    with pty_board("--baud", str(BAUD)) as port:
        for n in range(1, ROUNDS + 1):
            bare.append(bare_loop(port))
            w1.append(sweep(port, 1))
            w2.append(sweep(port, 2))
            rows.append(
                (n, f"{bare[-1][0]:.1f}", f"{bare[-1][1]:.3f}", f"{w1[-1]['frames_per_s']:.1f}",
                 f"{w1[-1]['rtt_ms']['mean']:.3f}", f"{w2[-1]['frames_per_s']:.1f}")
            )  # fmt: skip
    best_bare = max(b[0] for b in bare)
    best_w1 = max(r["frames_per_s"] for r in w1)
    best_w2 = max(r["frames_per_s"] for r in w2)
    ratio1 = best_w1 / best_bare
    ratio2 = best_w2 / (2 * best_bare)
    added_ms = (1 / best_w1 - 1 / best_bare) * 1000
    table(
        f"stop-and-wait through a pty at {BAUD} baud: console vs bare pyserial, alternated",
        ["round", "bare/s", "bare rtt ms", "console w1/s", "console rtt ms", "console w2/s"],
        rows,
    )
    print(
        f"best of {ROUNDS}: bare {best_bare:.1f}/s, console {best_w1:.1f}/s = {ratio1:.3f} "
        f"(target {TARGET}; the console adds {added_ms:.2f} ms a round trip); window 2 "
        f"{best_w2:.1f}/s = {ratio2:.3f} of 2 x bare (target {TARGET_W2})"
    )
    ok = ratio1 >= TARGET and ratio2 >= TARGET_W2
    emit(
        "sweep_pty",
        {"window1/bare": ratio1, "window2/2bare": ratio2, "added_ms": added_ms},
        target=TARGET,
        **{"pass": ok},
    )
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main_())
