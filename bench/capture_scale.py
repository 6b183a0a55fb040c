"""How the capture readers scale: a 1-minute and a 1-hour capture, side by side.

Run: python bench/capture_scale.py [--runs N] [--only decode,captures,plot,replay]
     (about 3 minutes with the default 3 runs; --keep DIR keeps the made captures)

Both captures are made from one real recorded one (docs/sweep-capture.jsonl: a sweep on
the emulator at 9600 baud, about 590 records/s): its records between the link's notes are
repeated, shifted in time, to fill 1 minute and 1 hour (2.1 million records, 122 MB), and
end as a clean close does (the link note, then the closing record with the session's
summary, as the writer makes it).

Each command runs as a user runs it, in a process of its own (`python -m fap_console.cli`,
its bytecode compiled first, as an installed package has it),
timed from its start to its exit, with the CPU time it used and its peak resident memory
(`wait4`; on a machine shared with other work the CPU time is the steadier figure):
- decode FILE > /dev/null;
- captures DIR, DIR holding 20 names of that one file (its time less that of an empty
  DIR, over 20: the per-file cost, without Python's start-up), and a copy with no closing
  record (a killed run): the first listing scans it, the second reads the cached summary;
- plot FILE -o x.png (matplotlib);
- replay FILE on a pseudo-terminal of its own at 80x24 (TERM=xterm-256color), read with
  pyte: the first paint (the REPLAY badge and the timeline on screen), the index built
  (no `indexing` left on the screen), `end` and `shift+left` (back 10 s) each from the key
  to the arrival of the bytes that show the new position (as the terminal's reader stamped
  them), the resident memory after them, `q` to exit;
  then a second open of the same file (the cached index), `q` pressed at the first paint
  while a fresh index is being built, and the first paint of the 0.7 s source capture
  (what Python and textual's start-up alone cost here).

The machine is shared with other engineers' test runs: every figure is the best of
`--runs` runs. The ratios are 1 h over 1 min (how the cost grows: 60 is linear; 1 is flat).
Exit 0 only when every goal holds.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

from report import emit, table

ROOT = Path(__file__).resolve().parents[1]
# The tests' terminal harness, and the waiting helper it imports from tests/.
sys.path[:0] = [str(ROOT / "tests" / "tui"), str(ROOT / "tests")]
from pty_console import Terminal, start_console  # noqa: E402

SOURCE = ROOT / "docs" / "sweep-capture.jsonl"
SIZES = {"1 min": 60.0, "1 h": 3600.0}
CLI = ["-m", "fap_console.cli"]

END = b"\x1b[F"
BACK_10 = b"\x1b[1;2D"
QUIT = b"q"
QUIET = 0.02
"""Seconds of no output from the console before the bench reads what came (`Screen.arrived`)."""
CLK_TCK = os.sysconf("SC_CLK_TCK")
LINKS = 20
"""Names of one closed capture in the folder `captures` lists: its time less an empty
folder's, over this, is the cost of one file (Python's start-up left out, noise averaged)."""

GOALS = {
    "decode_s": 10.0,
    "captures_file_s": 0.1,
    "plot_s": 8.0,
    "plot_mb": 200.0,
    "first_paint_s": 1.0,
    "end_s": 0.1,
    "back_s": 0.1,
    "replay_rss_mb": 150.0,
}
"""Goals for the 1-hour capture (issue 18's table)."""


# -- making the captures ----------------------------------------------------------------
def make_capture(source: Path, seconds: float, out: Path) -> int:
    """`source`'s traffic repeated to last `seconds`; the number of records written."""
    from fap_console.capture.records import encode_record

    objs = [json.loads(x) for x in source.read_text().splitlines() if x.strip()]
    body = [o for o in objs if not ("end" in o and not o["hex"])]
    first = next(i for i, o in enumerate(body) if o["hex"])
    last = max(i for i, o in enumerate(body) if o["hex"])
    head, middle, tail = body[:first], body[first : last + 1], body[last + 1 :]
    span = middle[-1]["t"] - middle[0]["t"]
    period = span + span / (len(middle) - 1)
    written = 0
    with out.open("w", encoding="utf-8") as f:

        def put(o: dict[str, object], t: float) -> None:
            nonlocal written
            extra = {k: v for k, v in o.items() if k not in ("t", "dir", "hex")}
            f.write(encode_record(t, o["dir"], bytes.fromhex(str(o["hex"])), **extra) + "\n")  # type: ignore[arg-type]
            written += 1

        for o in head:
            put(o, float(o["t"]))
        k = 0
        while k * period + span <= seconds:
            for o in middle:
                put(o, float(o["t"]) + k * period)
            k += 1
        shift = (k - 1) * period
        for o in tail:
            put(o, float(o["t"]) + shift)
    return written


def close_capture(path: Path, records: int) -> None:
    """Append the closing record a clean close writes, with the summary if the writer
    makes one (scanned once here, as `captures` would for a file without one)."""
    from fap_console.capture import records as capture

    # Only the file's tail: the whole hour read here (122 MB) would stay this process's
    # peak, which a command started from it (fork, then exec) reports as its own.
    with path.open("rb") as f:
        f.seek(max(0, path.stat().st_size - 4096))
        last = json.loads(f.read().rsplit(b"\n", 2)[-2])
    extra: dict[str, object] = {capture.END_KEY: "closed", "records": records}
    scan = getattr(__import__("fap_console.replay.summary", fromlist=["x"]), "scan_file", None)
    if scan is not None:
        extra["summary"] = scan(path).closing_summary()
    with path.open("a", encoding="utf-8") as f:
        f.write(capture.encode_record(last["t"] + 0.0002, "rx", b"", **extra) + "\n")


# -- running a command ------------------------------------------------------------------
def run_cli(args: list[str], env: dict[str, str]) -> tuple[float, float, float]:
    """(seconds from start to exit, CPU seconds, peak RSS in MB) of
    `python -m fap_console.cli args`."""
    t0 = time.perf_counter()
    proc = subprocess.Popen(
        [sys.executable, *CLI, *args],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        env=env,
    )
    _, status, usage = os.wait4(proc.pid, 0)
    seconds = time.perf_counter() - t0
    proc.returncode = os.waitstatus_to_exitcode(status)
    err = proc.stderr.read().decode() if proc.stderr else ""
    if proc.returncode not in (0,):
        raise SystemExit(f"{' '.join(args)} exited {proc.returncode}: {err.strip()[-400:]}")
    return seconds, usage.ru_utime + usage.ru_stime, usage.ru_maxrss / 1024


def best(runs: int, f: Callable[[], tuple[float, ...]]) -> tuple[float, ...]:
    """Each figure the best (lowest) of `runs`."""
    results = [f() for _ in range(runs)]
    return tuple(min(r[i] for r in results) for i in range(len(results[0])))


# -- replay on a terminal -----------------------------------------------------------------
POSITION = re.compile(r"(\d+(?::\d\d){1,2}\.\d)/(\d+(?::\d\d){1,2}\.\d)")


def clock_seconds(text: str) -> float:
    seconds = 0.0
    for part in text.split(":"):
        seconds = seconds * 60 + float(part)
    return seconds


class Screen:
    """The replay's terminal as a person sees it (pyte), read as it changes."""

    def __init__(self, term: Terminal) -> None:
        import pyte

        self.term = term
        self.screen = pyte.Screen(80, 24)
        self.stream = pyte.ByteStream(self.screen)
        self.fed = 0
        self.shown: str | None = None

    def text(self) -> str:
        out = self.term.output(self.fed)
        if out or self.shown is None:
            self.fed += len(out)
            self.stream.feed(out)
            self.shown = "\n".join(self.screen.display)
        return self.shown  # (made again only when the console wrote: polled every ms)

    def until(self, what: str, ok: Callable[[str], bool], timeout: float = 600.0) -> float:
        """Seconds until the screen satisfies `ok` (polled every millisecond)."""
        t0 = time.perf_counter()
        while True:
            if ok(self.text()):
                return time.perf_counter() - t0
            if time.perf_counter() - t0 > timeout:
                raise SystemExit(f"replay: no {what} within {timeout:.0f} s:\n{self.text()}")
            time.sleep(0.001)

    def arrived(
        self, what: str, ok: Callable[[str], bool], since: float, timeout: float = 60.0
    ) -> float:
        """Seconds from `since` (`time.monotonic()`) to when the bytes that made the screen
        satisfy `ok` reached the terminal (its reader's stamp of them).

        Fed to pyte a read at a time, each checked, and only once the console has written
        nothing for QUIET s: pyte is pure Python (a seek's frame, ~2.7 kB, is 4-9 ms of this
        process on this machine), and fed while the frame still came it held up the
        terminal's reader, so the stamps, and took a core from the console."""
        while True:
            if self.term.quiet_for() >= QUIET:
                for t, data in self.term.chunks(self.fed):
                    self.fed += len(data)
                    self.stream.feed(data)
                    self.shown = "\n".join(self.screen.display)
                    if ok(self.shown):
                        return t - since
            if time.monotonic() - since > timeout:
                raise SystemExit(f"replay: no {what} within {timeout:.0f} s:\n{self.text()}")
            time.sleep(0.001)


def position(text: str) -> tuple[float, float] | None:
    if "seeking" in text:
        return None
    found = POSITION.search(text)
    return (clock_seconds(found[1]), clock_seconds(found[2])) if found else None


def painted(text: str) -> bool:
    return "REPLAY" in text and position(text) is not None


def indexed(text: str) -> bool:
    return painted(text) and "indexing" not in text


def cpu_s(pid: int) -> float:
    """CPU seconds (user + system) the process has used so far (/proc/PID/stat)."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / CLK_TCK


def rss_mb(pid: int) -> float:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    return 0.0


def replay_once(
    path: Path, env: dict[str, str], *, quit_at_paint: bool = False
) -> dict[str, float]:
    term = Terminal(24, 80)
    term.start()
    state = Path(env["XDG_STATE_HOME"])
    t0 = time.perf_counter()
    # The tree asked for (`--tree`, else this bench's), whichever install the interpreter
    # has (PYTHONPATH first).
    proc = start_console(
        term,
        [*CLI, "replay", str(path)],
        state,
        PYTHONPATH=env["PYTHONPATH"],
        PYTHONSAFEPATH=env["PYTHONSAFEPATH"],
    )
    screen = Screen(term)
    out: dict[str, float] = {}
    try:
        screen.until("first paint", painted)
        out["first_paint_s"] = time.perf_counter() - t0
        out["first_paint_cpu"] = cpu_s(proc.pid)
        if quit_at_paint:
            t1 = time.perf_counter()
            term.press(QUIT)
            proc.wait(120)
            out["quit_s"] = time.perf_counter() - t1
            return out
        screen.until("index", indexed)
        out["indexed_s"] = time.perf_counter() - t0
        time.sleep(0.5)  # let it settle after the index: the seeks are timed on their own
        # Each seek from its key to the moment the bytes that show the new position came
        # (the CPU: until this process saw them, a few ms later).
        c1, t1 = cpu_s(proc.pid), time.monotonic()
        term.press(END)
        out["end_s"] = screen.arrived(
            "end", lambda s: (p := position(s)) is not None and p[0] == p[1], t1
        )
        out["end_cpu"] = cpu_s(proc.pid) - c1
        end = position(screen.text())
        assert end is not None
        time.sleep(0.5)  # the next seek on its own too
        c1, t1 = cpu_s(proc.pid), time.monotonic()
        term.press(BACK_10)
        out["back_s"] = screen.arrived(
            "back 10 s",
            lambda s: (p := position(s)) is not None and abs(p[0] - (end[0] - 10)) < 0.15,
            t1,
        )
        out["back_cpu"] = cpu_s(proc.pid) - c1
        out["replay_rss_mb"] = rss_mb(proc.pid)
        t1 = time.perf_counter()
        term.press(QUIT)
        proc.wait(120)
        out["quit_s"] = time.perf_counter() - t1
        return out
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        term.hang_up()


# -- the bench ----------------------------------------------------------------------------
def captures(
    r: dict[str, float], work: Path, path: Path, unclosed: Path, env: dict[str, str], runs: int
) -> None:
    """`captures` of the closed file (LINKS names of it), and of the killed copy twice."""
    many, empty, killed = work / "many", work / "empty", work / "killed"
    for d in (many, empty, killed):
        shutil.rmtree(d, ignore_errors=True)
        d.mkdir()
    for i in range(LINKS):
        os.link(path, many / f"{i:02d}-{path.name}")
    os.link(unclosed, killed / unclosed.name)
    base, base_cpu, _ = best(runs, lambda: run_cli(["captures", str(empty)], env))
    t, cpu, r["captures_mb"] = best(runs, lambda: run_cli(["captures", str(many)], env))
    r["captures_file_s"] = max(t - base, 0.0) / LINKS
    r["captures_file_cpu"] = max(cpu - base_cpu, 0.0) / LINKS
    shutil.rmtree(work / "state", ignore_errors=True)  # no cached summary yet
    t, cpu, r["scan_mb"] = run_cli(["captures", str(killed)], env)
    r["scan_s"], r["scan_cpu"] = max(t - base, 0.0), max(cpu - base_cpu, 0.0)
    t, cpu, _ = best(runs, lambda: run_cli(["captures", str(killed)], env))
    r["cached_s"], r["cached_cpu"] = max(t - base, 0.0), max(cpu - base_cpu, 0.0)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", type=int, default=3, help="best of N (3)")
    parser.add_argument("--only", default="decode,captures,plot,replay")
    parser.add_argument("--source", type=Path, default=SOURCE)
    parser.add_argument("--keep", type=Path, help="make the captures here and keep them")
    parser.add_argument("--sizes", default=",".join(SIZES), help="1 min,1 h")
    parser.add_argument(
        "--seeks",
        action="store_true",
        help="replay: the runs after the first use its index (seeks in seconds a run, not a "
        "minute), and no second open, no q while indexing, no 0.7 s capture",
    )
    parser.add_argument(
        "--tree",
        type=Path,
        default=ROOT,
        help="the console's source tree to run (default: this bench's): one bench, two trees",
    )
    opts = parser.parse_args()
    only = set(opts.only.split(","))
    work = Path(tempfile.mkdtemp(prefix="capture-scale-"))
    where = opts.keep or work
    where.mkdir(parents=True, exist_ok=True)
    # PYTHONSAFEPATH: `python -m` puts the current directory first on sys.path, ahead of
    # PYTHONPATH; run from a tree, every `--tree` ran that directory's console.
    env = {
        **os.environ,
        "XDG_STATE_HOME": str(work / "state"),
        "PYTHONPATH": str(opts.tree),
        "PYTHONSAFEPATH": "1",
    }
    # The console's bytecode, as an installed package has it: with PYTHONDONTWRITEBYTECODE
    # set (as on this machine) each start would compile its hundred modules again (0.3 s).
    subprocess.run(
        [sys.executable, "-m", "compileall", "-q", str(opts.tree / "fap_console")],
        check=True,
        stdout=subprocess.DEVNULL,
    )
    results: dict[str, dict[str, float]] = {}
    load = [os.getloadavg()[0]]  # the machine is shared: say how busy it was
    try:
        for label in opts.sizes.split(","):
            seconds = SIZES[label]
            path = where / f"scale-{int(seconds)}s.jsonl"
            unclosed = where / f"scale-{int(seconds)}s-killed.jsonl"
            if not path.exists():
                records = make_capture(opts.source, seconds, unclosed)
                shutil.copyfile(unclosed, path)
                close_capture(path, records)
            r = results[label] = {"mb": path.stat().st_size / 1e6}
            print(f"{label}: {path} ({r['mb']:.1f} MB)", flush=True)
            if "decode" in only:
                r["decode_s"], r["decode_cpu"], r["decode_mb"] = best(
                    opts.runs, lambda p=path: run_cli(["decode", str(p)], env)
                )
            if "captures" in only:
                captures(r, work, path, unclosed, env, opts.runs)
            if "plot" in only:
                png = work / "x.png"
                r["plot_s"], r["plot_cpu"], r["plot_mb"] = best(
                    opts.runs, lambda p=path, o=png: run_cli(["plot", str(p), "-o", str(o)], env)
                )
            if "replay" in only:
                shutil.rmtree(work / "state", ignore_errors=True)
                runs = []
                for _ in range(opts.runs):
                    if not opts.seeks:
                        shutil.rmtree(work / "state", ignore_errors=True)  # a fresh index each run
                    runs.append(replay_once(path, env))
                for k in runs[0]:
                    r[k] = min(x[k] for x in runs)
                for k in ("end_s", "back_s", "indexed_s"):
                    each = " / ".join(f"{x[k]:.3f}" for x in runs)
                    print(f"  replay {k[:-2]}, each run: {each} s", flush=True)
                if opts.seeks:
                    continue  # the seeks alone (the first run built the index the others use)
                again = replay_once(path, env)  # the index of the last run is cached
                r["again_paint_s"], r["again_indexed_s"] = (
                    again["first_paint_s"],
                    again["indexed_s"],
                )
                shutil.rmtree(work / "state", ignore_errors=True)
                r["quit_indexing_s"] = replay_once(path, env, quit_at_paint=True)["quit_s"]
                floor = [
                    replay_once(opts.source, env, quit_at_paint=True) for _ in range(opts.runs)
                ]
                r["tiny_paint_s"] = min(x["first_paint_s"] for x in floor)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    load.append(os.getloadavg()[0])
    report(results, load)
    return 0 if passed(results) else 1


ROWS = (
    ("decode", "decode", "decode_mb", "<= 10 s, memory flat"),
    ("captures (one file)", "captures_file", "captures_mb", "<= 0.1 s a file"),
    ("captures, killed: 1st scan", "scan", "scan_mb", "once"),
    ("captures, killed: cached", "cached", None, "<= 0.1 s a file"),
    ("plot PNG", "plot", "plot_mb", "<= 8 s / <= 200 MB"),
    ("replay: first paint", "first_paint", None, "<= 1 s"),
    ("replay: first paint, 0.7 s capture", "tiny_paint", None, "(Python's start-up)"),
    ("replay: index built", "indexed", None, "in the background"),
    ("replay: end", "end", None, "<= 0.1 s once indexed"),
    ("replay: back 10 s", "back", None, "<= 0.1 s once indexed"),
    ("replay: RSS after seeks", None, "replay_rss_mb", "<= 150 MB"),
    ("replay: q", "quit", None, "at once"),
    ("replay again: first paint", "again_paint", None, "<= 1 s"),
    ("replay again: indexed", "again_indexed", None, "instant (cached)"),
    ("replay: q while indexing", "quit_indexing", None, "at once"),
)
"""(row, figure's key without _s / _cpu, memory key, goal)."""


def _secs(v: float) -> str:
    return f"{v:.3f} s" if v < 10 else f"{v:.1f} s"


def _fig(r: dict[str, float], s: str | None, m: str | None) -> str:
    parts = []
    if s is not None and f"{s}_s" in r:
        text = _secs(r[f"{s}_s"])
        if f"{s}_cpu" in r:
            text += f" (cpu {_secs(r[f'{s}_cpu'])})"
        parts.append(text)
    if m is not None and m in r:
        parts.append(f"{r[m]:.0f} MB")
    return " / ".join(parts) or "-"


def _ratio(results: dict[str, dict[str, float]], key: str | None) -> str:
    a, b = results.get("1 min", {}), results.get("1 h", {})
    if key is None or key not in a or key not in b or a[key] <= 0:
        return "-"
    return f"{b[key] / a[key]:.1f}x"


def report(results: dict[str, dict[str, float]], load: list[float]) -> None:
    rows = []
    for name, s, m, goal in ROWS:
        if not any((f"{s}_s" in r) or (m in r) for r in results.values()):
            continue
        time_key = f"{s}_s" if s is not None else None
        rows.append(
            [name]
            + [_fig(results.get(label, {}), s, m) for label in SIZES]
            + [_ratio(results, time_key), _ratio(results, m), goal]
        )
    table(
        f"capture readers, 1 min vs 1 h (best of N on a shared {os.cpu_count()}-core machine, "
        f"load average {load[0]:.1f} at the start, {load[-1]:.1f} at the end)",
        ["", "1 min", "1 h", "time 1h/1min", "memory 1h/1min", "goal for 1 h"],
        rows,
    )
    hour = results.get("1 h", {})
    ratios = {k: GOALS[k] / hour[k] for k in GOALS if hour.get(k)}
    emit("capture_scale", ratios, results=results, load=load, **{"pass": passed(results)})


def passed(results: dict[str, dict[str, float]]) -> bool:
    hour, minute = results.get("1 h", {}), results.get("1 min", {})
    ok = all(hour[k] <= goal for k, goal in GOALS.items() if k in hour)
    if "decode_mb" in hour and "decode_mb" in minute:
        ok = ok and hour["decode_mb"] <= minute["decode_mb"] * 1.25  # memory flat
    return ok


if __name__ == "__main__":
    sys.exit(main())
