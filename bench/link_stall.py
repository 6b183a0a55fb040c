"""False board errors on a loaded machine: a healthy board, so every error is the console's.

Run: python bench/link_stall.py [--rounds N] [--requests N]
     (8 rounds of 20,000 reads: about 2-3 min on a busy 2-core machine; target: 0 errors)

An unpaced in-process board (`fapemu://NAME?baud=0`) answers back-to-back explicit reads
(window 1, no polls, no probes) through a real BoardClient and its link thread. The board
never errs, so a corrupted reply, skipped garbage, a timeout or an unmatched reply is the
link thread's own scheduling stall read as the board's fault. It only shows under load
(run it beside the suite, or at the load CI sees): the figures say the load they had.
"""

from __future__ import annotations

import argparse
import itertools
import os

from report import emit, table

import emulator
from fap_console.client import BoardClient
from fap_console.config import ConsoleConfig
from fap_console.protocol import ReadIn

CONFIG = ConsoleConfig(poll_hz=0.0, probe_hz=0.0)
_names = itertools.count(1)


def one_round(requests: int) -> tuple[int, dict[str, int]]:
    """Replies matched, and the errors counted, for `requests` reads on a fresh board."""
    client = BoardClient(f"fapemu://stall-{next(_names)}?baud=0", CONFIG, record=False)
    client.start()
    try:
        client.wait_for(lambda s: s.link == "CONNECTED", 30.0)
        futures = [client.submit(ReadIn(i % 4)) for i in range(requests)]
        for future in futures:
            future.exception(60.0)  # an error is counted by the client too
        snap = client.snapshot()
    finally:
        client.close()
    return snap.counters.rx_frames, {k.value: v for k, v in snap.counters.errors.items()}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=8)
    parser.add_argument("--requests", type=int, default=20_000)
    args = parser.parse_args()
    emulator.register()
    rows, total, errors = [], 0, 0
    loads = []
    for n in range(args.rounds):
        load = os.getloadavg()[0]
        loads.append(load)
        frames, counted = one_round(args.requests)
        total += frames
        errors += sum(counted.values())
        rows.append(
            (n + 1, f"{load:.1f}", frames, ", ".join(f"{k} {v}" for k, v in counted.items()) or "-")
        )
    table("false errors of a healthy unpaced board", ("round", "load", "replies", "errors"), rows)
    per = errors / total * 100_000 if total else 0.0
    span = f"load {min(loads):.1f}-{max(loads):.1f}"
    print(f"{errors} errors in {total} replies: {per:.2f} per 100k ({span})")
    emit(
        "link_stall",
        {"errors_per_100k": per},
        replies=total,
        load=[min(loads), max(loads)],
        **{"pass": errors == 0},
    )
    return 0 if errors == 0 else 1


if __name__ == "__main__":
    raise SystemExit(main())
