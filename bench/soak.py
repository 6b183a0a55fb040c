"""Soak: 10^6 frames through `fapemu://?baud=0`, every reply verified; memory growth and losses.

Run: python bench/soak.py [--frames N]   (about 50 s for 10^6; targets: growth < 5 MB,
0 frames lost)

An unpaced emulated board (baud=0) lets the client run as fast as it can, so a
million requests exercise its bookkeeping (futures, round-trip stats, event
history, decoders) far beyond a day at the bench. Requests mix every command;
each reply is checked against what a healthy board must answer (echoes, and
reads of the values commanded just before). A window of 32 keeps the link
thread busy; capture is off (a million lines of disk I/O is another test).
Memory is the process's resident set (RSS), sampled after a warm-up and then
every tenth of the run: growth is the last sample minus the first.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from collections import deque
from collections.abc import Iterator
from concurrent.futures import Future
from dataclasses import replace

from report import emit, table

from emulator import forget_board, get_board
from fap_console.client import BoardClient
from fap_console.config import ConsoleConfig
from fap_console.errors import FapError
from fap_console.link.ports import register_emulator
from fap_console.protocol import (
    FastRead,
    FastReadReply,
    FastWrite,
    ReadIn,
    ReadInReply,
    Reply,
    Request,
    SetServo,
    echo_of,
)
from fap_console.state import LinkState

register_emulator()  # fapemu:// for this script, as the CLI does

FRAMES = 1_000_000
WINDOW = 32
LOOKAHEAD = 8
GROWTH_TARGET = 5 * 1024 * 1024
WARMUP = 0.05
"""Share of the run before the first memory sample (imports, caches, pools filled)."""


def rss() -> int:
    """Resident set size in bytes (Linux /proc; falls back to the peak from getrusage)."""
    try:
        with open("/proc/self/statm") as f:
            return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")
    except OSError:
        import resource

        return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024


def requests(count: int) -> Iterator[tuple[Request, Reply]]:
    """Every command in a fixed mix, with the reply a healthy board in AUTO sends."""
    commanded = [0, 0, 0, 0]
    for i in range(count):
        kind = i % 8
        if kind < 4:
            servo, value = kind + 1, (i * 31) % 256
            commanded[servo - 1] = value
            frame: Request = SetServo(servo, value)
            yield frame, echo_of(frame)
        elif kind == 4:
            values = ((i * 7) % 256, (i * 11) % 256, (i * 13) % 256)
            commanded[:3] = values
            frame = FastWrite(values)
            yield frame, echo_of(frame)
        elif kind == 5:
            index = (i // 8) % 4
            yield ReadIn(index), ReadInReply(commanded[index])
        else:
            yield FastRead(), FastReadReply(tuple(commanded[:3]))


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=FRAMES, help="requests to send (10^6)")
    args = parser.parse_args()
    total = args.frames
    name = f"soak{os.getpid()}"
    config = replace(ConsoleConfig(), window=WINDOW, poll_hz=0.0)
    samples: list[tuple[int, float, int]] = []
    lost = wrong = 0
    problems: dict[str, int] = {}
    with BoardClient(f"fapemu://{name}?baud=0", config, record=False, reconnect=False) as client:
        client.wait_for(lambda s: s.link is LinkState.CONNECTED, 10)
        queue: deque[tuple[Future[Reply], Reply]] = deque()
        start = time.perf_counter()
        done = 0
        warm = max(1, int(total * WARMUP))
        step = max(1, (total - warm) // 10)
        next_sample = warm

        def settle(future: Future[Reply], expected: Reply) -> None:
            nonlocal done, lost, wrong
            try:
                reply = future.result()
            except FapError as e:
                lost += 1
                problems[type(e).__name__] = problems.get(type(e).__name__, 0) + 1
            else:
                if reply != expected:
                    wrong += 1
            done += 1

        for frame, expected in requests(total):
            if len(queue) >= WINDOW + LOOKAHEAD:
                settle(*queue.popleft())
                if done >= next_sample:
                    samples.append((done, time.perf_counter() - start, rss()))
                    next_sample += step
            queue.append((client.submit(frame), expected))
        while queue:
            settle(*queue.popleft())
        elapsed = time.perf_counter() - start
        samples.append((done, elapsed, rss()))
        snap = client.snapshot()
    board_requests = get_board(name).status()["counters"]["requests"]
    forget_board(name)

    growth = samples[-1][2] - samples[0][2]
    counters = snap.counters
    errors = {str(k): n for k, n in counters.errors.items() if n}
    rows = [(f"{n:,}", t, r / 2**20, (r - samples[0][2]) / 2**20) for n, t, r in samples]
    table(
        f"soak: {total:,} requests through fapemu://?baud=0, window {WINDOW}",
        ["frames done", "seconds", "RSS MiB", "growth MiB"],
        rows,
    )
    summary = [
        ("requests sent / verified", f"{total:,} / {total - lost - wrong:,}"),
        ("lost (timeout, link)", lost),
        ("wrong replies", wrong),
        ("board saw requests", f"{board_requests:,}"),
        ("client frames tx / rx", f"{counters.tx_frames:,} / {counters.rx_frames:,}"),
        ("client errors", errors or "none"),
        ("rate", f"{total / elapsed:,.0f} requests/s"),
        ("memory growth", f"{growth / 2**20:.2f} MiB (target < {GROWTH_TARGET / 2**20:g})"),
    ]
    table("outcome", ["measure", "value"], summary)
    ok = lost == 0 and wrong == 0 and board_requests == total and growth < GROWTH_TARGET
    emit(
        "soak",
        {"memory_growth_of_target": growth / GROWTH_TARGET, "lost_share": (lost + wrong) / total},
        frames=total,
        lost=lost,
        wrong=wrong,
        board_requests=board_requests,
        growth_bytes=growth,
        seconds=round(elapsed, 1),
        problems=problems,
        **{"pass": ok},
    )
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
