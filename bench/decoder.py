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


def reply_stream(rng: random.Random, size: int) -> bytes:
    out = bytearray()
    while len(out) < size:
        r = rng.random()
        if r < 0.5:
            out += ServoEcho(rng.randint(1, 4), rng.randrange(256)).encode()
        elif r < 0.7:
            out += ReadInReply(rng.randrange(256)).encode()
        elif r < 0.85:
            out += FastReadReply(tuple(rng.randrange(256) for _ in range(3))).encode()
        elif r < 0.9:
            out += FastWriteEcho(tuple(rng.randrange(256) for _ in range(3))).encode()
        elif r < 0.97:
            out += ErrorReply(rng.choice([0xFF, 0xFE, 0xFD])).encode()
        else:
            out += bytes(rng.randrange(256) for _ in range(rng.randint(1, 4)))  # line noise
    return bytes(out)


def request_stream(rng: random.Random, size: int) -> bytes:
    out = bytearray()
    while len(out) < size:
        r = rng.random()
        if r < 0.6:
            out += SetServo(rng.randint(1, 4), rng.randrange(256)).encode()
        elif r < 0.8:
            out += ReadIn(rng.randrange(4)).encode()
        else:
            out += FastWrite(tuple(rng.randrange(256) for _ in range(3))).encode()
    return bytes(out)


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
