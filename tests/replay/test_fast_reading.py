"""The fast ways through a capture (issue 18) say exactly what the plain ways say: a block
of records read at once is the records line by line, a record is what its JSON says, and
`decode` taking the common record in line prints what `feed` taking each prints, in text
and in JSON, for sessions with lost and wrong replies, noise, notes, gaps, time going
back, closing records, lines that are no record and a last line cut off."""

from __future__ import annotations

import io
import json
from pathlib import Path

import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from fap_console.capture import records as capture
from fap_console.capture.records import (
    MAX_LINE,
    MAX_T,
    BadRecord,
    CaptureLines,
    CaptureRecord,
    RecordBlock,
    encode_record,
    record_of,
)
from fap_console.commands.common import CommandFailed, Output
from fap_console.commands.decode import Decoding
from fap_console.config import ConsoleConfig

T0 = 1_700_000_000.0

REQUESTS = [
    bytes.fromhex(h)
    for h in ("0080aa", "0100aa", "03ffaa", "0401aa", "0403aa", "0409aa", "040055", "07aaaa",
              "05010203aa", "06000000aa", "065aa53caa", "120080aa", "0080aa0100aa", "0080")
]  # fmt: skip
"""Writes, reads, fast frames, a bad checksum, an unknown command, a read past servo 4,
and lines a console never writes (noise before a frame, two frames, half of one)."""

ODD_LINES = [
    b'{"t": 1700000000.5, "dir": "rx", "hex": "00", "t": 1700000009.5}',
    b'{"t": 01700000000.5, "dir": "rx", "hex": "00"}',
    b'{"t": 1700000000, "dir": "rx", "hex": "00"}',
    b'{"t": 1.7e9, "dir": "rx", "hex": "80"}',
    b'{"t": -0.0, "dir": "rx", "hex": "aa"}',
    b'{"t": 1700000000.5, "dir": "rx", "hex": "0A"}',
    b'{"t": 1700000000.5, "dir": "rx", "hex": "00 80"}',
    b'{"t": 1700000000.5, "dir": "rx", "x": ", \\"dir\\": ", "hex": "00"}',
    b'{"t": 1700000000.5, "dir": "rx", "hex": "00", "note": {"a": 1, "dir": 2}}',
    b'{"t": 1700000000.5, "dir": "rx", "hex": "00", "a": [1, "dir", {"dir": ", "}]}',
    b'{"t": 1700000000.5, "dir": "rx", "hex": "00"} x',
    b'{"t": 1700000000.5 , "dir": "rx", "hex": "00"}',
    b'{"t": 1700000000.5, "dir": "rx", "hex": "00"}\r',
    b'{"t": 1700000000.5,"dir":"rx","hex":"00"}',
    b'{"t": [1700000000.5], "dir": "rx", "hex": "00"}',
    b'{"t": 1700000000.5, "dir": "rx", "hex": "\\u0030\\u0030"}',
    b'{"t": 1700000000.5, "dir": "r\\u0078", "hex": "ff"}',
    b'{"t": 1700000000.5, "dir": "rx"}',
    b'{"t": 1700000000.5, "dir": "rx", "hex": "00"',
    b'{"t": 1700000000.5',
    b'{"t": 1700000000.5, "dir": "rx", "hex": "00", "x": "\xff"}',
    b'{"t": 1700000000.5, "dir": "rx", "hex": "00", "x": "caf\xc3\xa9"}',
    b'{"t": 1700000000.5, "dir": "tx", "hex": "0080aa", "origin": ["explicit"]}',
    b'{"t": 1e400, "dir": "rx", "hex": "00"}',
    b'{"t": 1e11, "dir": "rx", "hex": "00"}',
    b'{"t": NaN, "dir": "rx", "hex": "00"}',
    b'{"t": true, "dir": "rx", "hex": "00"}',
    b'{"t": "1700000000.5", "dir": "rx", "hex": "00"}',
    b'{"t": 1700000000.5, "dir": "up", "hex": "00"}',
    b'{"t": 1700000000.5, "dir": ["rx"], "hex": "00"}',
    b'{"t": 1700000000.5, "dir": "rx", "hex": 12}',
    b'{"t": 1700000000.5, "dir": "rx", "hex": "000"}',
    b'{"t": 1700000000.5, "dir": "rx", "hex": "00", "end": "closed"}',
    b"[1, 2]", b"{}", b"not json", b"\x00\x00\x00", b"", b"   ",
    b'{"t": 1700000000.5, "dir": "rx",\n "hex": "00"}',  # one record's JSON on two lines
    b'{"t": 1700000000.5,\n "dir": "rx", "hex": "00"}',
    b'{"t": 1700000000.5, "dir": "rx", "hex": "", "note": "' + b"x" * 300 + b'"}',
    b'{"t": 1700000000.5, "dir": "rx", "hex": "", "note": "' + b"x" * MAX_LINE + b'"}',
]  # fmt: skip
"""Lines a reader must take as the parser of one line does: records written otherwise,
records that are no record, and lines that are none (one too long to be read)."""


def line(t: float, direction: str, data: bytes, **extra: object) -> bytes:
    return encode_record(t, direction, data, **extra).encode()


@st.composite
def sessions(draw: st.DrawFn) -> bytes:
    """A capture file's bytes: requests and what came back, with the odd things a real
    one holds, its last line sometimes cut off."""
    t = T0 + draw(st.floats(0, 10))
    lines: list[bytes] = []
    if draw(st.booleans()):
        lines.append(
            line(t, "rx", b"", note="link", state="CONNECTED", port="fapemu://", detail="")
        )
    # A few distinct requests, as a real session sends: each comes back again and again.
    vocabulary = draw(st.lists(st.sampled_from(REQUESTS), min_size=1, max_size=4))
    for _ in range(draw(st.integers(0, 30))):
        t += draw(st.sampled_from([0.0, 0.001, 0.004, 0.0069, 0.2, 0.26, 0.9, 1.01, 1.7]))
        step = draw(st.sampled_from(["exchange"] * 6 + ["noise", "note", "close", "odd", "back"]))
        if step == "exchange":
            request = draw(st.sampled_from(vocabulary))
            origin = draw(st.sampled_from([{}, {"origin": ["explicit"]}, {"origin": ["poll"]}]))
            lines.append(line(t, "tx", request, **origin))
            reply = draw(
                st.sampled_from(
                    [request, request, request[:1] + b"\x77" + request[2:], b"\xff\xfe\xaa",
                     b"\xff\xfd\xaa", b"\x04\x33\xaa", b"\x06\x10\x20\x30\xaa", b"",
                     b"\x12" + request]
                )
            )  # fmt: skip
            at = 0
            while at < len(reply):
                size = draw(st.integers(1, len(reply) - at))
                t += draw(st.sampled_from([0.0, 0.001, 0.004, 0.3, 1.2]))
                lines.append(line(t, "rx", reply[at : at + size]))
                at += size
        elif step == "noise":
            lines.append(line(t, draw(st.sampled_from(["tx", "rx"])), draw(st.binary(max_size=7))))
        elif step == "note":
            lines.append(
                line(t, "rx", b"", note="arm", state=draw(st.sampled_from(["ARMED", "SAFE"])))
            )
        elif step == "close":
            summary = draw(st.sampled_from([{}, {"summary": {"frames": {"tx": 1}, "port": "x"}}]))
            lines.append(line(t, "rx", b"", end="closed", records=len(lines), **summary))
        elif step == "odd":
            lines.append(draw(st.sampled_from(ODD_LINES)))
        else:
            t -= draw(st.sampled_from([0.0005, 0.002, 2.0]))
    text = b"".join(x + b"\n" for x in lines)
    if text and draw(st.booleans()):
        text = text[: len(text) - draw(st.integers(1, min(len(text), 30)))]  # killed mid-line
    return text


blocks = st.sampled_from([24, 100, 400, 4096, capture.BLOCK])
"""Bytes read at once: small, so a file is many blocks, some whole and some not."""

relaxed = settings(
    max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)


def write(tmp_path: Path, data: bytes) -> Path:
    path = tmp_path / "c.jsonl"
    path.write_bytes(data)
    return path


def flat(items: list[object]) -> list[object]:
    out: list[object] = []
    for item in items:
        out += list(item.records()) if isinstance(item, RecordBlock) else [item]
    return out


@relaxed
@given(sessions(), blocks, st.booleans(), st.booleans(), st.integers(0, 40))
def test_blocks_are_the_lines_they_hold(
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    data: bytes,
    block: int,
    final: bool,
    ordered: bool,
    skip: int,
) -> None:
    monkeypatch.setattr(capture, "BLOCK", block)
    path = write(tmp_path, data)
    # From a line boundary part way in too, as the replay index reads on from a checkpoint.
    starts = [0] + [i + 1 for i, b in enumerate(data) if b == 10]
    k = min(skip, len(starts) - 1)
    begin = {"offset": starts[k], "line": k, "last_t": T0 + 5 if k else -float("inf")}
    by_line = CaptureLines(path, **begin, final=final, ordered=ordered)
    by_block = CaptureLines(path, **begin, final=final, ordered=ordered)
    with by_line.open() as f:
        lines = list(by_line.read(f))
        line_end = f.tell()
    with by_block.open() as f:
        got = list(by_block.read_blocks(f))
        block_end = f.tell()
    assert flat(got) == lines
    assert (by_block.offset, by_block.line, by_block.last_t) == (
        by_line.offset,
        by_line.line,
        by_line.last_t,
    )
    assert block_end == line_end  # a line still being written is left for the next read


def test_a_plain_capture_is_read_in_blocks(tmp_path: Path) -> None:
    """The fast way is taken at all: a writer's capture comes in blocks, not line by line."""
    text = b"".join(line(T0 + i / 100, "rx", bytes([i % 256])) + b"\n" for i in range(3000))
    path = write(tmp_path, text)
    lines = CaptureLines(path)
    with lines.open() as f:
        got = list(lines.read_blocks(f))
    assert got and all(isinstance(item, RecordBlock) for item in got)
    assert sum(len(b.t) for b in got if isinstance(b, RecordBlock)) == 3000


def as_json_says(raw: bytes) -> CaptureRecord | None:
    """A capture record by its definition, with the standard library's parser."""
    try:
        obj = json.loads(raw)
    except (ValueError, RecursionError):
        return None
    if type(obj) is not dict:
        return None
    t, direction, hexdata = obj.pop("t", None), obj.pop("dir", None), obj.pop("hex", None)
    if type(t) not in (int, float) or not 0 <= t <= MAX_T:
        return None
    if direction not in ("tx", "rx") or type(hexdata) is not str:
        return None
    try:
        data = bytes.fromhex(hexdata)
    except ValueError:
        return None
    if len(hexdata) != 2 * len(data):
        return None
    return CaptureRecord(float(t), direction, data, 7, obj)


@given(st.lists(st.sampled_from(ODD_LINES) | sessions().map(lambda b: b.split(b"\n")[0])))
def test_a_record_is_what_its_json_says(raws: list[bytes]) -> None:
    for raw in raws * 2:  # the second time, what was remembered the first
        expected = as_json_says(raw)
        try:
            got: CaptureRecord | None = record_of(raw, 7)
        except BadRecord:
            got = None
        assert got == expected, raw


def decoded(path: Path, json_mode: bool, gap: float, fast: bool) -> str:
    out = io.StringIO()
    decoding = Decoding(ConsoleConfig(), Output(json_mode, out, io.StringIO()), gap, "c", fast=fast)
    lines = CaptureLines(path)
    with lines.open() as f:
        try:
            decoding.feed_all(lines.read_blocks(f) if fast else lines.read(f))
            decoding.finish()
        except CommandFailed as e:
            out.write(f"failed: {e}\n")
        finally:
            decoding.flush_lines()
    return out.getvalue()


AGAIN = b"".join(
    line(T0 + i / 100 + dt, direction, bytes.fromhex(h)) + b"\n"
    for i in range(3)
    for dt, direction, h in [(0, "tx", "120080aa"), (0.004, "rx", "0080aa"),
                             (0.005, "tx", "0080aa0100aa"), (0.009, "rx", "0080aa0100aa")]
)  # fmt: skip
"""Lines a console never writes, again and again: noise and a frame, two frames in one."""


@relaxed
@given(sessions(), blocks, st.sampled_from([1.0, 0.5, 0.25]))
@example(AGAIN, capture.BLOCK, 1.0)
def test_decode_prints_what_its_plain_path_prints(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, data: bytes, block: int, gap: float
) -> None:
    monkeypatch.setattr(capture, "BLOCK", block)
    path = write(tmp_path, data)
    for json_mode in (False, True):
        plain = decoded(path, json_mode, gap, fast=False)
        assert decoded(path, json_mode, gap, fast=True) == plain
