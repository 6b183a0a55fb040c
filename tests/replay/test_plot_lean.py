"""The plot's lean pass (issue 18) gives the data the mirror core gives: the same series,
bands, errors and gaps, for generated sessions (windows of requests, echoes, read-backs
that leave what the board held, refusals, error frames, slow round trips, the link going
down and up, notes, replies too late, noise) and for recorded ones. Where it cannot say
what the core says it says so (NotPlain) and the plot is the core's."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from replay_sessions import Live
from test_fast_reading import sessions

from fap_console.capture import records as capture
from fap_console.capture.records import encode_record
from fap_console.config import ConsoleConfig
from fap_console.replay import series
from fap_console.replay.series import (
    NotPlain,
    PlotData,
    Series,
    core_plot_data,
    lean_plot_data,
    plot_data,
)
from fap_console.replay.source import CaptureSource

ROOT = Path(__file__).resolve().parents[2]
T0 = 1_750_000_000.0

WRITES = ["0080aa", "0010aa", "01ffaa", "0240aa", "0300aa", "05102030aa", "05000000aa"]
READS = ["0400aa", "0401aa", "0403aa", "06000000aa"]
ORIGINS = ["write", "poll", "failsafe", "probe", "explicit", "sync", "boot"]


def echo(request: bytes) -> bytes:
    return request  # a healthy board echoes a write as it came


def reply_to(request: bytes, value: int, values: tuple[int, int, int]) -> bytes:
    if request[0] == 0x04:
        return bytes([0x04, value, 0xAA])
    if request[0] == 0x06:
        return bytes([0x06, *values, 0xAA])
    return echo(request)


@st.composite
def plain_sessions(draw: st.DrawFn, trouble: bool = False) -> bytes:
    """A capture a console could write: requests, up to three on the wire, each answered
    in order by its own reply within its deadline (with `trouble`: now and then too late,
    wrong, missing, or noise), read-backs that move, 0xFE refusals and other error
    frames, slow round trips, the link lost and back, noted problems and arming, a clean
    close (or none)."""
    t = T0
    lines: list[str] = []

    def put(direction: str, data: bytes, **extra: Any) -> None:
        lines.append(encode_record(t, direction, data, **extra))  # type: ignore[arg-type]

    if draw(st.booleans()):
        put("rx", b"", note="link", state="CONNECTED", detail="", port="/dev/ttyUSB0?x=1")
    for _ in range(draw(st.integers(0, 40))):
        step = draw(
            st.sampled_from(["exchange"] * 10 + ["down", "up", "problem", "arm", "fault", "pause"])
        )
        if step == "exchange":
            window = draw(st.integers(1, 3))
            sent = [bytes.fromhex(draw(st.sampled_from(WRITES + READS))) for _ in range(window)]
            origins = [draw(st.sampled_from(ORIGINS[:5] + ORIGINS[5:] * trouble)) for _ in sent]
            if draw(st.booleans()) and window > 1:
                put("tx", b"".join(sent), origin=origins)  # one write, several frames
            else:
                for frame, origin in zip(sent, origins, strict=True):
                    put("tx", frame, origin=[origin])
                    t += draw(st.sampled_from([0.0, 0.0001, 0.001]))
            for frame in sent:
                answer = reply_to(
                    frame, draw(st.sampled_from([0, 16, 64, 255])), draw(st.sampled_from(
                        [(0, 0, 0), (16, 0, 255), (128, 128, 128)]
                    ))
                )  # fmt: skip
                kind = draw(st.sampled_from(["good"] * 8 + ["fe", "fd"] + ["bad"] * trouble))
                if kind == "fe" and (frame[0] in (0x04, 0x06) and not trouble):
                    kind = "fd"  # a board refuses servo commands only
                if kind == "fe":
                    answer = b"\xff\xfe\xaa"
                elif kind == "fd":
                    answer = b"\xff\xfd\xaa"
                elif kind == "bad":
                    answer = draw(
                        st.sampled_from([b"", b"\x00\x77\xaa", b"\x12" + answer, answer[:2]])
                    )
                at = 0
                while at < len(answer):
                    size = draw(st.integers(1, len(answer) - at))
                    late = [0.4, 1.5] if trouble else []
                    t += draw(st.sampled_from([0.001, 0.002, 0.0069, 0.02, *late]))
                    put("rx", answer[at : at + size])
                    at += size
        elif step == "down":
            detail = draw(st.sampled_from(["port vanished", "closed"]))
            put("rx", b"", note="link", state="DISCONNECTED", detail=detail)
        elif step == "up":
            put("rx", b"", note="link", state="CONNECTED", detail="")
        elif step == "problem":
            kind = draw(st.sampled_from(["CONSOLE", "REFUSED", "TIMEOUT", "nonsense"]))
            put("rx", b"", note="problem", kind=kind, message="a\x1bb")
        elif step == "arm":
            put("rx", b"", note="arm", state=draw(st.sampled_from(["ARMED", "DISARMED"])))
        elif step == "fault":
            put("rx", b"", note="link", state="FAULT", detail="internal")
        else:
            t += draw(st.sampled_from([0.05, 0.3, 2.5]))
        t += draw(st.sampled_from([0.0, 0.003, 0.01]))
    if lines and draw(st.booleans()):
        put("rx", b"", note="link", state="DISCONNECTED", detail="closed")
        put("rx", b"", end="closed", records=len(lines))
        if draw(st.booleans()):
            put("rx", b"0080aa")  # after the close: never played
    return "".join(x + "\n" for x in lines).encode()


def series_of(s: Series) -> tuple[object, ...]:
    return (s.count, s.width, s.points())


def dump(data: PlotData) -> tuple[object, ...]:
    return (
        data.path, data.port, data.start, data.seconds,
        [(s.number, s.name, series_of(s.commanded), series_of(s.echoed), series_of(s.readback))
         for s in data.servos],
        data.bands, data.errors, data.gaps, data.bad, data.backs, data.first_back,
    )  # fmt: skip


def both(path: Path, config: ConsoleConfig | None = None) -> tuple[object, object] | None:
    """(lean, core) data of the capture at `path`; None where the lean pass gives up."""
    config = config or ConsoleConfig()
    core = dump(core_plot_data(CaptureSource.open(path), config))
    try:
        lean = dump(lean_plot_data(CaptureSource.open(path), config))
    except NotPlain:
        assert dump(plot_data(CaptureSource.open(path), config)) == core
        return None
    assert dump(plot_data(CaptureSource.open(path), config)) == lean
    return lean, core


relaxed = settings(
    max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
blocks = st.sampled_from([24, 100, 400, capture.BLOCK])
"""Bytes read at once: small, so a capture is many blocks (and lines read on their own)."""
vectorised = st.booleans()
"""The lean pass with numpy's runs of plain exchanges, or record by record."""


def write(tmp_path: Path, data: bytes) -> Path:
    path = tmp_path / "c.jsonl"
    path.write_bytes(data)
    return path


@relaxed
@given(plain_sessions(), blocks, vectorised)
def test_a_plain_session_takes_the_lean_pass_to_the_core_s_data(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, data: bytes, block: int, numpy: bool
) -> None:
    monkeypatch.setattr(capture, "BLOCK", block)
    monkeypatch.setattr(series, "VECTORISED", numpy)
    path = write(tmp_path, data)
    if not data:
        return
    result = both(path)
    assert result is not None, "the lean pass gave up on a plain session"
    lean, core = result
    assert lean == core


@relaxed
@given(plain_sessions(trouble=True) | sessions(), blocks, vectorised)
def test_where_the_lean_pass_plots_it_plots_what_the_core_plots(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, data: bytes, block: int, numpy: bool
) -> None:
    monkeypatch.setattr(capture, "BLOCK", block)
    monkeypatch.setattr(series, "VECTORISED", numpy)
    path = write(tmp_path, data)
    try:
        source = CaptureSource.open(path)
    except Exception:  # noqa: BLE001 - no capture: nothing to plot (the command says so)
        return
    if source.first is None:
        return
    result = both(path)
    if result is not None:
        lean, core = result
        assert lean == core


def test_slow_round_trips_give_the_advisor_s_line_once(tmp_path: Path) -> None:
    # Twelve round trips of 30 ms, alone on the wire: the latency advisor's line is an error
    # mark at the tenth, as the core says it.
    lines, t = [], T0
    for _ in range(12):
        lines.append(encode_record(t, "tx", bytes.fromhex("0080aa"), origin=["write"]))
        t += 0.030
        lines.append(encode_record(t, "rx", bytes.fromhex("0080aa")))
        t += 0.05
    path = write(tmp_path, "".join(x + "\n" for x in lines).encode())
    result = both(path)
    assert result is not None
    lean, core = result
    assert lean == core
    errors = lean[6]
    assert isinstance(errors, list) and len(errors) == 1 and "round trips" in errors[0][1]


def test_a_recorded_sweep_and_the_bench_s_repeated_one(tmp_path: Path) -> None:
    sweep = ROOT / "docs" / "sweep-capture.jsonl"
    assert both(sweep) is not None
    # The bench's way of making long captures (its records repeated): a read-back after
    # each sweep says the safety pilot moved servo 1, the next echo hands control back.
    objs = [json.loads(x) for x in sweep.read_text().splitlines()]
    body = [o for o in objs if o["hex"]]
    span = body[-1]["t"] - body[0]["t"] + 0.01
    lines = [
        encode_record(o["t"] + k * span, o["dir"], bytes.fromhex(o["hex"]), origin=o["origin"])
        if "origin" in o
        else encode_record(o["t"] + k * span, o["dir"], bytes.fromhex(o["hex"]))
        for k in range(4)
        for o in body
    ]
    result = both(write(tmp_path, "".join(x + "\n" for x in lines).encode()))
    assert result is not None
    lean, core = result
    assert lean == core
    assert len(lean[5]) > 4  # type: ignore[arg-type]  # bands: it went to the safety pilot


def test_a_recorded_bench_session_plots_as_the_core_plots_it(bench_session: Live) -> None:
    both(bench_session.path)  # whichever pass draws it, the data are the core's
    assert dump(plot_data(CaptureSource.open(bench_session.path), ConsoleConfig())) == dump(
        core_plot_data(CaptureSource.open(bench_session.path), ConsoleConfig())
    )


@st.composite
def sweeps(draw: st.DrawFn) -> bytes:
    """A long run of servo commands each answered by its echo, as a sweep writes them (the
    lean pass takes such runs at once with numpy), broken now and then: echoes in one to
    three reads, round trips over the wire's time (the latency advisor) or near the
    deadline (0.26875 s at 9600 baud), reads that leave or move what the board held,
    refusals and the hand-back after them, two requests on the wire, probes, notes, the
    link lost and back, equal times."""
    t = T0
    lines: list[str] = []

    def put(direction: str, data: bytes, **extra: Any) -> None:
        lines.append(encode_record(t, direction, data, **extra))  # type: ignore[arg-type]

    def answer(data: bytes) -> None:
        nonlocal t
        at = 0
        while at < len(data):
            size = draw(st.integers(1, len(data) - at))
            t += draw(st.sampled_from([0.0, 0.0005, 0.001, 0.001, 0.003, 0.012, 0.03]))
            put("rx", data[at : at + size])
            at += size

    put("rx", b"", note="link", state="CONNECTED", detail="", port="/dev/ttyUSB0")
    held = [128] * 4
    for _ in range(draw(st.integers(1, 300))):
        step = draw(
            st.sampled_from(["write"] * 30 + ["read", "refuse", "two", "note", "down", "slow"])
        )
        servo = draw(st.integers(0, 3))
        value = draw(st.sampled_from([0, 8, 128, 250]))
        frame = bytes([servo, value, 0xAA])
        origin = draw(st.sampled_from(["write"] * 6 + ["failsafe", "explicit", "probe", "poll"]))
        if step == "write":
            put("tx", frame, origin=[origin])
            odd = draw(st.integers(0, 40))
            if odd == 0:  # by the deadline, or just after it
                t += draw(st.sampled_from([0.2685, 0.26875, 0.269]))
                put("rx", frame)
            elif odd == 1:  # not its echo: another value, or a checksum that is wrong
                answer(draw(st.sampled_from([frame[:1] + b"\x07\xaa", frame[:2] + b"\xab"])))
            else:
                answer(frame)
            held[servo] = value
        elif step == "slow":  # the advisor's line, after which it keeps no round trip
            for _ in range(11):
                put("tx", frame, origin=["write"])
                t += 0.03
                put("rx", frame)
                t += 0.001
        elif step == "read":
            put("tx", bytes([4, servo, 0xAA]), origin=["poll"])
            answer(bytes([4, draw(st.sampled_from([held[servo], 3])), 0xAA]))
        elif step == "refuse":
            put("tx", frame, origin=[origin])
            answer(b"\xff\xfe\xaa")
        elif step == "two":
            other = bytes([(servo + 1) % 4, value, 0xAA])
            put("tx", frame, origin=[origin])
            put("tx", other, origin=["write"])
            answer(frame + other)
        elif step == "note":
            put("rx", b"", note="problem", kind="CONSOLE", message="m")
        else:
            put("rx", b"", note="link", state="DISCONNECTED", detail="port vanished")
            t += 0.5
            put("rx", b"", note="link", state="CONNECTED", detail="")
        t += draw(st.sampled_from([0.0, 0.0001, 0.002]))
    return "".join(x + "\n" for x in lines).encode()


def lean_or_none(path: Path) -> object:
    try:
        return dump(lean_plot_data(CaptureSource.open(path), ConsoleConfig()))
    except NotPlain:
        return None


@settings(max_examples=150, deadline=None)
@given(sweeps(), st.sampled_from([400, 4096, capture.BLOCK]))
def test_a_sweep_s_runs_taken_at_once_are_what_the_core_plots(data: bytes, block: int) -> None:
    import tempfile

    with tempfile.TemporaryDirectory() as where:
        path = Path(where) / "sweep.jsonl"
        path.write_bytes(data)
        with pytest.MonkeyPatch.context() as patch:
            patch.setattr(capture, "BLOCK", block)
            at_once = lean_or_none(path)
            patch.setattr(series, "VECTORISED", False)
            one_by_one = lean_or_none(path)
            core = dump(core_plot_data(CaptureSource.open(path), ConsoleConfig()))
    assert at_once == one_by_one  # (NotPlain both ways, or the same data)
    if at_once is not None:
        assert at_once == core


@settings(max_examples=300, deadline=None)
@given(
    st.lists(
        st.tuples(
            st.one_of(st.integers(0, 60).map(lambda x: x / 10), st.floats(0, 50)),
            st.sampled_from([0, 1, 2, 255]) | st.integers(0, 255),
        ),
        max_size=300,
    ),
    st.sampled_from([1, 2, 3, 1000]),
    st.sampled_from([0.001, 0.01, 0.3]),
    st.lists(st.integers(1, 60), min_size=1, max_size=20),
)
def test_a_series_given_arrays_keeps_what_it_keeps_given_points_one_by_one(
    points: list[tuple[float, int]], columns: int, width: float, cuts: list[int]
) -> None:
    import numpy as np

    points.sort(key=lambda p: p[0])
    one, many = Series(columns, width), Series(columns, width)
    for t, v in points:
        one.add(t, v)
    at, k = 0, 0
    while at < len(points):
        part = points[at : at + cuts[k % len(cuts)]]
        many.extend_arrays(np.array([p[0] for p in part]), np.array([p[1] for p in part]))
        at, k = at + len(part), k + 1
    assert series_of(many) == series_of(one)
    assert all(type(t) is float and type(v) is int for t, v in many.points())
