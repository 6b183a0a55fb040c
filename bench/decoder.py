"""Decoder throughput: bytes/s through ReplyDecoder and RequestDecoder over the 9600-baud wire rate.

Run: python bench/decoder.py   (about 10 s; target: >= 1000x the wire rate)

The input is a realistic reply stream (echoes, read replies, fast reads, board
errors, a little garbage) fed in chunk sizes a serial read really returns: one
byte (worst case), a frame, and what piles up in a 20 ms read at 9600 baud.
"""

from __future__ import annotations

import random
import sys
import time
from collections.abc import Callable, Sequence

from report import emit, table

from fap_console.protocol import (
    ErrorReply,
    FastReadReply,
    FastWrite,
    FastWriteEcho,
    ReadIn,
    ReadInReply,
    ReplyDecoder,
    RequestDecoder,
    ServoEcho,
    SetServo,
)

WIRE = 960.0
"""Bytes per second on a 9600-baud 8N1 wire (10 bits a byte)."""
TARGET = 1000.0
CHUNKS = (1, 3, 20, 4096)
"""1: worst case; 3: one frame per read; 20: a 20 ms read timeout at 9600 baud; 4096: bulk."""
SIZE = 600_000


def _triple(rng: random.Random) -> tuple[int, int, int]:
    return (rng.randrange(256), rng.randrange(256), rng.randrange(256))


Mix = Sequence[tuple[float, Callable[[random.Random], bytes]]]
"""(upper bound of one `rng.random()` draw, what that draw adds), the bounds increasing."""

REPLY_MIX: Mix = [
    (0.5, lambda rng: ServoEcho(rng.randint(1, 4), rng.randrange(256)).encode()),
    (0.7, lambda rng: ReadInReply(rng.randrange(256)).encode()),
    (0.85, lambda rng: FastReadReply(_triple(rng)).encode()),
    (0.9, lambda rng: FastWriteEcho(_triple(rng)).encode()),
    (0.97, lambda rng: ErrorReply(rng.choice([0xFF, 0xFE, 0xFD])).encode()),
    (1.0, lambda rng: bytes(rng.randrange(256) for _ in range(rng.randint(1, 4)))),  # noise
]
REQUEST_MIX: Mix = [
    (0.6, lambda rng: SetServo(rng.randint(1, 4), rng.randrange(256)).encode()),
    (0.8, lambda rng: ReadIn(rng.randrange(4)).encode()),
    (1.0, lambda rng: FastWrite(_triple(rng)).encode()),
]


def stream(rng: random.Random, size: int, mix: Mix) -> bytes:
    """At least `size` bytes of frames drawn from `mix`."""
    out = bytearray()
    while len(out) < size:
        r = rng.random()
        out += next(add for bound, add in mix if r < bound)(rng)
    return bytes(out)


def reply_stream(rng: random.Random, size: int) -> bytes:
    return stream(rng, size, REPLY_MIX)


def request_stream(rng: random.Random, size: int) -> bytes:
    return stream(rng, size, REQUEST_MIX)


def throughput(decoder_type: type, data: bytes, chunk: int) -> tuple[float, int]:
    """Best of three runs: bytes/s and the number of events decoded."""
    pieces = [data[i : i + chunk] for i in range(0, len(data), chunk)]
    best = 0.0
    events = 0
    for _ in range(3):
        decoder = decoder_type()
        feed = decoder.feed
        start = time.perf_counter()
        events = 0
        for piece in pieces:
            events += len(feed(piece))
        elapsed = time.perf_counter() - start
        best = max(best, len(data) / elapsed)
    return best, events


def main() -> int:
    rng = random.Random(9600)
    streams = {"ReplyDecoder": (ReplyDecoder, reply_stream(rng, SIZE))}
    streams["RequestDecoder"] = (RequestDecoder, request_stream(rng, SIZE))
    rows = []
    ratios: dict[str, float] = {}
    for name, (kind, data) in streams.items():
        for chunk in CHUNKS:
            # One-byte feeding is slow per byte; a smaller sample keeps the run short.
            sample = data[: SIZE // 6] if chunk == 1 else data
            rate, events = throughput(kind, sample, chunk)
            ratio = rate / WIRE
            ratios[f"{name}/chunk{chunk}"] = ratio
            rows.append(
                (name, chunk, len(sample), events, rate, ratio, "yes" if ratio >= TARGET else "NO")
            )
    table(
        f"decoder throughput over the 9600-baud wire ({WIRE:g} B/s); target >= {TARGET:g}x",
        ["decoder", "chunk B", "bytes", "events", "bytes/s", "x wire", "meets"],
        rows,
    )
    worst = min(ratios.values())
    emit("decoder", ratios, target=TARGET, worst=round(worst, 1), **{"pass": worst >= TARGET})
    return 0 if worst >= TARGET else 1


if __name__ == "__main__":
    sys.exit(main())
