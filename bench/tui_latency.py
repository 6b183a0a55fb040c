"""The console's weight: key press -> first byte on the wire, CPU share, terminal bytes/s.

Run: python bench/tui_latency.py [--presses N] [--seconds S]   (about a minute)

The real console (`python -m fap_console.cli`) runs in a subprocess on a
pseudo-terminal of its own, 80x24, TERM=xterm-256color, exactly as over SSH.
Its port is a second pseudo-terminal whose other end is this script: the
emulator's sans-I/O board model paced at 9600 baud answers every request, and
each byte the console writes is stamped as it comes out of the pty.

- key -> wire: a right/left arrow written to the console's terminal, to the
  first byte of the servo frame it causes (armed, autopilot, polling at the
  console's default rate, so a press may wait behind a poll on the wire).
  The console's share is the part up to the capture file's "tx" stamp, which the
  client takes just after write() returned; the rest is the pty and the wire.
  Since the board's own stamp is taken as the first byte arrives (during that
  write), a share at or a little over 100 % means the pty and the wire add
  nothing measurable: the time is the console's.
- CPU: user + system time of the console process over each phase, as a share
  of one core (/proc/PID/stat, Linux).
- terminal bytes/s: everything the console writes to its terminal, per phase;
  the target (<= 2 KB/s, issue 4) is for the safety pilot's sticks moving.

Targets (issue 19: at the wire's own speed): key -> wire p50 <= 3 ms and p99 <=
10 ms; CPU <= 3 % of a core disarmed and polling, <= 6 % while the sticks move;
terminal <= 1500 B/s while the sticks move. (Before issue 19: 30 / 100 ms, 25 %,
2048 B/s.) Ratios are target / measured, so >= 1 meets the target.

Each press is also put by what was on the wire when it came (a 0x06 poll, a 0x04 read,
a write, or nothing), from the capture's tx/rx stamps: at window 1 a key's frame cannot
go before the last reply byte of the exchange before it. The polls' rate while the keys
come is printed too (the read-backs an operator sees while driving).

--trace: where each key's time goes inside the console (key_trace.py), for all presses
and apart for those that found a poll on the wire. "woken" is stamped when `set_servo`
returns, after its hand-over to the link thread (`Link.wake`), so with the wire free the
service may come before it.
--switch-interval MS: the console with `sys.setswitchinterval` (the GIL's hand-over time).
--tree DIR: the console from another checkout (its `fap_console` first on the path), to
alternate trees run by run with the same bench.

The idle CPU's floor: during the idle phase bare_poll.py (the console's poll with pyserial
and nothing else) runs on a board of its own; its CPU share is printed beside the console's,
so an hour whose every call costs more shows in both.

The machine's floor: beside the console, on a terminal and a board of its own of the same
kinds, runs bare_key.py (a key read from its terminal, the servo frame written with
pyserial, nothing else). The presses alternate between the two, press by press (which goes
first swaps each time), so both see the same machine; the bench prints the bare loop's
p50 / p99 and the console's over it (ratio and difference).
"""

from __future__ import annotations

import argparse
import json
import os
import random
import select
import statistics
import subprocess
import sys
import tempfile
import threading
import time
import tty
from pathlib import Path

from report import emit, table
from term_bytes import ROWS_HEADERS, rows_table

# The console's terminal harness is the TUI tests' own (one pty harness, not two).
_TESTS = Path(__file__).resolve().parents[1] / "tests"
sys.path.insert(0, str(_TESTS / "tui"))
# The waiting module pty_console imports; the root first, or tests/emulator (a folder of
# tests) would be taken for the emulator package.
sys.path += [str(_TESTS.parent), str(_TESTS)]
from pty_console import Terminal, start_console, wait  # noqa: E402

from emulator import BoardConfig, BoardModel, Mode  # noqa: E402
from fap_console.protocol import RequestDecoder, SetServo  # noqa: E402

RIGHT = b"\x1b[C"
LEFT = b"\x1b[D"
TARGET_P50 = 0.003
TARGET_P99 = 0.010
TARGET_CPU_IDLE = 0.03
TARGET_CPU = 0.06
TARGET_BYTES = 1500.0
CLK_TCK = os.sysconf("SC_CLK_TCK")


class Board(threading.Thread):
    """The board end of the console's serial port: a paced model behind a pty master."""

    def __init__(self) -> None:
        super().__init__(name="board", daemon=True)
        self.master, self._slave = os.openpty()
        tty.setraw(self._slave)
        self.path = os.ttyname(self._slave)
        self.model = BoardModel(BoardConfig(baud=9600))
        self._decoder = RequestDecoder()
        self._stamps: list[float] = []  # wall time each byte from the console arrived
        self._consumed = 0
        self.frames: list[tuple[float, object]] = []
        """(wall time of its first byte, decoded request), in order."""
        self._lock = threading.Lock()
        self._mode: Mode | None = None
        self._halt = threading.Event()

    def set_mode(self, mode: Mode) -> None:
        with self._lock:
            self._mode = mode

    def frames_since(self, t: float) -> list[tuple[float, object]]:
        with self._lock:
            return [f for f in self.frames if f[0] >= t]

    def run(self) -> None:
        model = self.model
        while not self._halt.is_set():
            now = time.monotonic()
            due = model.next_deadline()
            wait = 0.05 if due is None else min(0.05, max(0.0, due - now))
            ready, _, _ = select.select([self.master], [], [], wait)
            wall, now = time.time(), time.monotonic()
            with self._lock:
                if self._mode is not None:
                    model.firmware.set_mode(self._mode)
                    self._mode = None
            if ready:
                try:
                    data = os.read(self.master, 4096)
                except OSError:
                    return
                model.write(data, now)
                self._decode(data, wall)
            out = model.read(now)
            if out:
                os.write(self.master, out)

    def _decode(self, data: bytes, wall: float) -> None:
        self._stamps.extend([wall] * len(data))
        for event in self._decoder.feed(data):
            size = len(event.data) if hasattr(event, "data") else len(event.encode())
            with self._lock:
                self.frames.append((self._stamps[self._consumed], event))
            self._consumed += size

    def stop(self) -> None:
        self._halt.set()
        self.join(2)
        os.close(self.master)
        os.close(self._slave)


def cpu_seconds(pid: int, thread: int | None = None) -> float:
    """User + system seconds of process `pid`, or of one of its threads."""
    stat = Path(f"/proc/{pid}/stat" if thread is None else f"/proc/{pid}/task/{thread}/stat")
    fields = stat.read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / CLK_TCK


UI_SHARES: list[float] = []
"""Per phase, the part of the console's CPU share spent on its main thread (textual's
event loop: refreshes, repaints); the rest is the link thread and textual's input and
output threads."""


PHASE_OUTPUT: list[tuple[bytes, float]] = []
"""Per phase, what the console wrote to its terminal and over how many seconds (--by-row)."""


def ended(proc: subprocess.Popen[bytes], grace: float = 5.0) -> None:
    """Wait for `proc`, asked to end already, for `grace` seconds; then kill it."""
    try:
        proc.wait(grace)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()


def phase(term: Terminal, pid: int, seconds: float) -> tuple[float, float]:
    """(terminal bytes per second, CPU share of one core) over the next `seconds`."""
    start, cpu0, ui0 = time.monotonic(), cpu_seconds(pid), cpu_seconds(pid, pid)
    mark = term.mark()
    time.sleep(seconds)  # measuring a steady state: the interval is the point
    end, cpu1, ui1 = time.monotonic(), cpu_seconds(pid), cpu_seconds(pid, pid)
    PHASE_OUTPUT.append((term.output(mark), end - start))
    UI_SHARES.append((ui1 - ui0) / (end - start))
    return term.bytes_between(start, end) / (end - start), (cpu1 - cpu0) / (end - start)


def pct(values: list[float], q: float) -> float:
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, round(q * (len(ordered) - 1)))]


BENCH = Path(__file__).resolve().parent
STAGES = ("read", "queued", "app", "action", "intent", "woken", "service", "written")
BREAKDOWN = ["from", "to", "p50 ms", "p90 ms", "p99 ms", "repaint ms (mean)", "mirror ms (mean)"]


def trace_stamps(text: str) -> tuple[list[tuple[float, str]], list[tuple[str, float, float]]]:
    """key_trace.py's lines: the stages' (time, stage), sorted, and the busy spans."""
    stamps: list[tuple[float, str]] = []
    busy: list[tuple[str, float, float]] = []
    for line in text.splitlines():
        parts = line.split()
        if parts[1] == "busy":
            busy.append((parts[2], float(parts[3]), float(parts[4])))
        elif parts[1] == "service":
            stamps.append((float(parts[4]), "service"))
        else:
            stamps.append((float(parts[0]), parts[1]))
    stamps.sort()
    return stamps, busy


def press_stages(
    stamps: list[tuple[float, str]], pressed_at: list[float]
) -> list[dict[str, float]]:
    """Per press, the first time each stage was stamped before the next press."""
    out: list[dict[str, float]] = []
    ends = [*pressed_at[1:], float("inf")]
    for t0, t1 in zip(pressed_at, ends, strict=True):
        seen: dict[str, float] = {}
        for t, stage in stamps:
            if t0 <= t < t1 and stage not in seen:
                seen[stage] = t
        out.append(seen)
    return out


EXCHANGES = {0x06: "0x06 poll", 0x04: "0x04 read", 0x05: "0x05 write"}


def in_flight_before(
    records: list[tuple[float, str, bytes]], since: list[float], key_tx: list[float | None]
) -> list[str | None]:
    """Per press, the exchange the key's frame waited for: the one on the wire before it,
    if its last reply byte came after `since` (the press, or the intent reaching the core
    when traced); at window 1 the key's frame cannot go before that byte. None: the wire
    was free. Named by its request (a 0x00-0x03 frame before the key's: a mode probe or
    a failsafe frame)."""
    out: list[str | None] = []
    for t0, ts in zip(since, key_tx, strict=True):
        if ts is None:
            out.append(None)
            continue
        before = [r for r in records if r[1] == "tx" and r[0] < ts]
        if not before:
            out.append(None)
            continue
        tx_t, _, data = before[-1]
        rx = [t for t, d, _ in records if d == "rx" and tx_t <= t <= ts]
        if not rx or max(rx) <= t0:
            out.append(None)
        else:
            out.append(EXCHANGES.get(data[0], f"0x{data[0]:02x} write"))
    return out


def key_breakdown(
    stamps: list[tuple[float, str]],
    busy: list[tuple[str, float, float]],
    pressed_at: list[float],
    only: list[bool] | None = None,
) -> list[list[str]]:
    """Per stage of key_trace.py, the time from the stage before it (p50, p90, p99 over
    the presses, or those `only` marks), and the part of it the event loop spent
    repainting (textual's screen update) or mirroring the client
    (`refresh_from_client`) meanwhile."""
    gaps: dict[tuple[str, str], list[float]] = {}
    inside: dict[tuple[str, str], dict[str, list[float]]] = {}
    per_press = press_stages(stamps, pressed_at)
    for n, (t0, seen) in enumerate(zip(pressed_at, per_press, strict=True)):
        if only is not None and not only[n]:
            continue
        prev_name, prev_t = "key written", t0
        for stage in STAGES:
            if stage not in seen:
                continue
            key, t = (prev_name, stage), seen[stage]
            gaps.setdefault(key, []).append(t - prev_t)
            parts = inside.setdefault(key, {"display": [], "refresh": []})
            for label in parts:
                overlap = sum(
                    max(0.0, min(end, t) - max(start, prev_t))
                    for name, start, end in busy
                    if name == label
                )
                parts[label].append(overlap)
            prev_name, prev_t = stage, t
    ms = 1000.0
    return [
        [
            a,
            b,
            *(f"{pct(v, q) * ms:.2f}" for q in (0.5, 0.9, 0.99)),
            f"{statistics.mean(inside[a, b]['display']) * ms:.2f}",
            f"{statistics.mean(inside[a, b]['refresh']) * ms:.2f}",
        ]
        for (a, b), v in gaps.items()
    ]


def on_terminal(command: list[str], term: Terminal, env: dict[str, str]) -> subprocess.Popen[bytes]:
    """`command` (a Python program: `sys.executable` first) with `term` as its three
    streams and exactly `env` (NO_COLOR left out), as the TUI tests start the console."""
    assert command[0] == sys.executable
    return start_console(term, command[1:], Path(env["XDG_STATE_HOME"]), unset=["NO_COLOR"], **env)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--presses", type=int, default=100)
    parser.add_argument("--seconds", type=float, default=8.0, help="length of each steady phase")
    parser.add_argument(
        "--trace",
        action="store_true",
        help="stamp each key's path inside the console (key_trace.py) and print where it went",
    )
    parser.add_argument(
        "--by-row",
        action="store_true",
        help="per phase, where the terminal bytes went: per screen row and kind (term_bytes.py)",
    )
    parser.add_argument(
        "--dump",
        type=Path,
        help="write each phase's terminal bytes to DUMP-<phase>.bin (to replay or diff them)",
    )
    parser.add_argument(
        "--switch-interval",
        type=float,
        metavar="MS",
        help="run the console with sys.setswitchinterval(MS / 1000) (the GIL's hand-over)",
    )
    parser.add_argument(
        "--presses-out",
        type=Path,
        help="write each press's key -> wire, console's and bare's, in ms (JSON), to pool runs",
    )
    parser.add_argument(
        "--tree",
        type=Path,
        help="run the console from this checkout (its fap_console first on the path)",
    )
    args = parser.parse_args()

    board, term = Board(), Terminal()
    board.start()
    term.start()
    bare_board, bare_term = Board(), Terminal()
    bare_board.start()
    bare_term.start()
    tmp = tempfile.TemporaryDirectory(prefix="fap-tui-bench-")
    capture = Path(tmp.name) / "capture.jsonl"
    env = {**os.environ, "TERM": "xterm-256color", "COLORTERM": "", "XDG_STATE_HOME": tmp.name}
    env.pop("NO_COLOR", None)
    if args.tree is not None:
        env["PYTHONPATH"] = os.pathsep.join([str(args.tree.resolve()), env.get("PYTHONPATH", "")])
    console = ["--port", board.path, "--record", str(capture)]
    command = [sys.executable, "-m", "fap_console.cli", *console]
    trace = Path(tmp.name) / "trace.txt"
    if args.trace or args.switch_interval:
        run = "import sys; "
        if args.switch_interval:
            run += f"sys.setswitchinterval({args.switch_interval / 1000!r}); "
        if args.trace:
            env["FAP_KEY_TRACE"] = str(trace)
            env["PYTHONPATH"] = os.pathsep.join([str(BENCH), env.get("PYTHONPATH", "")])
            run += "import key_trace; key_trace.install(); "
        run += "from fap_console.cli import main; "
        command = [sys.executable, "-c", run + f"sys.exit(main({console!r}))"]
    proc = on_terminal(command, term, env)
    bare_command = [sys.executable, str(BENCH / "bare_key.py"), bare_board.path]
    bare = on_terminal(bare_command, bare_term, env)
    rng = random.Random(4)
    try:
        wait(lambda: bare_term.seen(b"bare ready"), "the bare loop's start")
        wait(lambda: board.frames_since(0), "the console's first poll")
        wait(lambda: term.seen(b"CONNECTED"), "CONNECTED on the screen")
        time.sleep(1.0)  # let start-up drawing finish before measuring the idle screen
        poll_board = Board()
        poll_board.start()
        poller = subprocess.Popen(
            [sys.executable, str(BENCH / "bare_poll.py"), poll_board.path],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            env=env,
        )
        try:
            assert poller.stdout is not None
            if poller.stdout.readline() != b"bare poll ready\n":
                raise RuntimeError("bare_poll.py did not start")
            wait(lambda: poll_board.frames_since(0), "the bare loop's first poll")
            bare_cpu0 = cpu_seconds(poller.pid)
            idle_bytes, idle_cpu = phase(term, proc.pid, args.seconds)
            bare_idle_cpu = (cpu_seconds(poller.pid) - bare_cpu0) / args.seconds
        finally:
            if poller.stdin is not None:
                poller.stdin.close()  # EOF ends it
            ended(poller)
            poll_board.stop()

        mark = term.mark()
        term.press(b"a")
        wait(lambda: term.seen(b"Press y to arm", mark), "the arm question")
        armed_at = term.press(b"y")
        wait(
            lambda: sum(isinstance(f, SetServo) for _, f in board.frames_since(armed_at)) >= 4,
            "the failsafe frames",
        )
        wait(lambda: term.seen(b" ARMED ", mark), "ARMED on the screen")
        time.sleep(0.5)  # the dialog is gone before the first arrow

        totals: list[float] = []
        pressed_at: list[float] = []
        bare_totals: list[float] = []
        value = 128
        for i in range(args.presses):
            key, value = (RIGHT, value + 1) if i % 2 == 0 else (LEFT, value - 1)
            want = SetServo(1, value)
            # Which goes first swaps each press: neither always follows the other's wake.
            order = ("console", "bare") if i % 4 < 2 else ("bare", "console")
            for who in order:
                on_term, on_board = (term, board) if who == "console" else (bare_term, bare_board)
                t0 = on_term.press(key)
                found: list[float] = []

                def arrived(
                    want: SetServo = want,
                    t0: float = t0,
                    found: list[float] = found,
                    on_board: Board = on_board,
                ) -> bool:
                    hits = [t for t, f in on_board.frames_since(t0) if f == want]
                    found[:] = hits[:1]
                    return bool(hits)

                wait(arrived, f"servo 1 = {value} on the wire ({who})")
                if who == "console":
                    totals.append(found[0] - t0)
                    pressed_at.append(t0)
                else:
                    bare_totals.append(found[0] - t0)
                time.sleep(rng.uniform(0.03, 0.07))  # with the other's press: a human's pace

        board.set_mode(Mode.MANUAL)
        mark = term.mark()
        wait(lambda: term.seen(b"SAFETY PILOT", mark), "SAFETY PILOT on the screen")
        time.sleep(1.0)
        manual_armed_bytes, manual_armed_cpu = phase(term, proc.pid, args.seconds)
        mark = term.mark()
        term.press(b" ")
        wait(lambda: term.seen(b"DISARMED", mark), "DISARMED after STOP")
        time.sleep(1.0)
        manual_bytes, manual_cpu = phase(term, proc.pid, args.seconds)

        term.press(b"q")
        proc.wait(20)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        bare_term.press(b"q")
        ended(bare)
        board.stop()
        term.join(2)
        bare_board.stop()
        bare_term.join(2)

    # The console's share: key press -> its own "tx" stamp for that frame.
    lines = [json.loads(line) for line in capture.read_text().splitlines()]
    records = [
        (rec["t"], rec["dir"], bytes.fromhex(rec["hex"]))
        for rec in lines
        if rec.get("dir") in ("tx", "rx") and rec.get("hex")
    ]
    tx = [(t, data.hex()) for t, d, data in records if d == "tx"]
    console: list[float] = []
    key_tx: list[float | None] = []
    value = 128
    for i, t0 in enumerate(pressed_at):
        value = value + 1 if i % 2 == 0 else value - 1
        wanted = SetServo(1, value).encode().hex()
        stamp = next((t for t, h in tx if t >= t0 and wanted in h), None)
        key_tx.append(stamp)
        if stamp is not None:
            console.append(stamp - t0)
    stamps, busy = trace_stamps(trace.read_text()) if args.trace else ([], [])
    # Traced, the wait starts when the intent is in the core; else at the press.
    since = [
        seen.get("woken", t0)
        for t0, seen in zip(pressed_at, press_stages(stamps, pressed_at), strict=True)
    ]
    waited = in_flight_before(records, since, key_tx)
    # The read-backs while the keys came: the polls' rate and their longest gap.
    polls = [t for t, d, data in records if d == "tx" and data[0] == 0x06]
    polls = [t for t in polls if pressed_at[0] <= t <= pressed_at[-1]]
    poll_rate = (len(polls) - 1) / (polls[-1] - polls[0]) if len(polls) > 1 else 0.0
    poll_gap = max((b - a for a, b in zip(polls, polls[1:], strict=False)), default=0.0)
    tmp.cleanup()

    p50, p99 = pct(totals, 0.5), pct(totals, 0.99)
    b50, b99 = pct(bare_totals, 0.5), pct(bare_totals, 0.99)
    c50, c99 = pct(console, 0.5), pct(console, 0.99)
    share = statistics.mean(c / t for c, t in zip(console, totals, strict=False) if t > 0)
    ms = 1000.0
    bytes_target = f"<= {TARGET_BYTES:.0f} B/s"
    rows = [
        [
            "key -> first byte on the wire, p50",
            f"{p50 * ms:.1f} ms",
            f"<= {TARGET_P50 * ms:.0f} ms",
        ],
        [
            "key -> first byte on the wire, p99",
            f"{p99 * ms:.1f} ms",
            f"<= {TARGET_P99 * ms:.0f} ms",
        ],
        ["  console's part, p50 / p99", f"{c50 * ms:.1f} / {c99 * ms:.1f} ms", ""],
        [
            "  bare pyserial loop beside it (the floor), p50 / p99",
            f"{b50 * ms:.2f} / {b99 * ms:.2f} ms",
            "",
        ],
        [
            "  console over bare, p50 / p99",
            f"{p50 / b50:.1f}x / {p99 / b99:.1f}x (+{(p50 - b50) * ms:.2f} / "
            f"+{(p99 - b99) * ms:.2f} ms)",
            "",
        ],
        ["  console's share of the total (mean)", f"{share * 100:.0f} %", ""],
        [
            "  polls while the keys came: rate / longest gap",
            f"{poll_rate:.1f}/s / {poll_gap * ms:.0f} ms",
            "",
        ],
        ["CPU, idle (disarmed, polling)", f"{idle_cpu * 100:.1f} %", f"<= {TARGET_CPU_IDLE:.0%}"],
        ["  of it the UI thread (event loop)", f"{UI_SHARES[0] * 100:.1f} %", ""],
        ["  bare pyserial poll loop beside it (the floor)", f"{bare_idle_cpu * 100:.2f} %", ""],
        ["  console over bare", f"{idle_cpu / bare_idle_cpu:.1f}x" if bare_idle_cpu else "-", ""],
        ["CPU, sticks moving (armed, SAFETY PILOT)", f"{manual_armed_cpu * 100:.1f} %", ""],
        ["  of it the UI thread (event loop)", f"{UI_SHARES[1] * 100:.1f} %", ""],
        ["CPU, sticks moving (disarmed)", f"{manual_cpu * 100:.1f} %", f"<= {TARGET_CPU:.0%}"],
        ["terminal, idle", f"{idle_bytes:.0f} B/s", ""],
        ["terminal, sticks moving (armed)", f"{manual_armed_bytes:.0f} B/s", bytes_target],
        ["terminal, sticks moving (disarmed)", f"{manual_bytes:.0f} B/s", bytes_target],
    ]
    table(
        f"tui_latency: {len(totals)} presses, 80x24, board at 9600 baud on a pty",
        ["measure", "value", "target"],
        rows,
    )
    split_rows = []
    for name in sorted({w for w in waited if w is not None}) + [None]:
        group = [t for t, w in zip(totals, waited, strict=True) if w == name]
        if group:
            split_rows.append(
                [
                    name or "wire free",
                    len(group),
                    f"{pct(group, 0.5) * ms:.2f}",
                    f"{pct(group, 0.9) * ms:.2f}",
                    f"{pct(group, 0.99) * ms:.2f}",
                ]
            )
    when = "the intent reached the core" if args.trace else "the key was pressed"
    table(
        f"key -> wire by what was on the wire when {when}",
        ["exchange in flight", "presses", "p50 ms", "p90 ms", "p99 ms"],
        split_rows,
    )
    if args.trace:
        table(
            "where a key's time went (--trace)", BREAKDOWN, key_breakdown(stamps, busy, pressed_at)
        )
        for label, want in (("a poll or probe in flight", True), ("the wire free", False)):
            only = [(w is not None) == want for w in waited]
            if any(only):
                table(
                    f"where a key's time went (--trace), {sum(only)} presses with {label}",
                    BREAKDOWN,
                    key_breakdown(stamps, busy, pressed_at, only),
                )
    names = ("idle", "sticks-armed", "sticks-disarmed")
    for name, (data, seconds) in zip(names, PHASE_OUTPUT, strict=True):
        if args.by_row:
            table(
                f"terminal bytes, {name}, per row (--by-row)",
                ROWS_HEADERS,
                rows_table(data, seconds),
            )
        if args.dump:
            Path(f"{args.dump}-{name}.bin").write_bytes(data)
    if args.presses_out:
        args.presses_out.write_text(
            json.dumps(
                {
                    "console": [round(t * ms, 3) for t in totals],
                    "bare": [round(t * ms, 3) for t in bare_totals],
                }
            )
        )
    worst_bytes = max(manual_armed_bytes, manual_bytes)
    worst_cpu = max(manual_armed_cpu, manual_cpu)
    ratios = {
        "key_to_wire_p50": TARGET_P50 / p50,
        "key_to_wire_p99": TARGET_P99 / p99,
        "cpu_idle": TARGET_CPU_IDLE / idle_cpu,
        "cpu_sticks_moving": TARGET_CPU / worst_cpu,
        "terminal_bytes_sticks_moving": TARGET_BYTES / worst_bytes,
    }
    ok = all(r >= 1 for r in ratios.values())
    emit(
        "tui_latency",
        ratios,
        presses=len(totals),
        key_to_wire_ms={"p50": round(p50 * ms, 2), "p99": round(p99 * ms, 2)},
        console_ms={"p50": round(c50 * ms, 2), "p99": round(c99 * ms, 2)},
        bare_ms={"p50": round(b50 * ms, 2), "p99": round(b99 * ms, 2)},
        over_bare={"p50": round(p50 / b50, 2), "p99": round(p99 / b99, 2)},
        console_share=round(share, 3),
        waited={str(w): waited.count(w) for w in set(waited)},
        polls_while_pressing={"per_s": round(poll_rate, 2), "longest_gap_ms": round(poll_gap * ms)},
        cpu_ui_thread=[round(share, 4) for share in UI_SHARES],
        cpu={
            "idle": round(idle_cpu, 4),
            "idle_bare_poll": round(bare_idle_cpu, 4),
            "sticks_armed": round(manual_armed_cpu, 4),
            "sticks_disarmed": round(manual_cpu, 4),
        },
        terminal_bytes_per_s={
            "idle": round(idle_bytes),
            "sticks_armed": round(manual_armed_bytes),
            "sticks_disarmed": round(manual_bytes),
        },
        **{"pass": ok},
    )
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
