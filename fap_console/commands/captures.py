"""`fap-console captures [DIR]`: the recorded sessions, newest first."""

from __future__ import annotations

import argparse
from pathlib import Path

from ..capture.records import captures_dir, shown
from ..config import ConsoleConfig
from ..replay.summary import Summary, summarize
from .common import CommandFailed, Output
from .decode import clock_text


def _duration(seconds: float) -> str:
    if seconds < 60:
        return f"{int(seconds * 10) / 10:.1f} s"  # 59.97 s is 59.9 s, not 60.0 s
    minutes, s = divmod(int(seconds), 60)
    hours, minutes = divmod(minutes, 60)
    return f"{hours}:{minutes:02d}:{s:02d}" if hours else f"{minutes}:{s:02d}"


def _when(summary: Summary) -> str:
    if summary.start is None:
        return "-"
    import time

    return time.strftime("%Y-%m-%d ", time.localtime(summary.start)) + clock_text(summary.start)[:8]


def list_captures(where: Path, config: ConsoleConfig) -> list[Summary]:
    """Every `*.jsonl` in `where`, newest first (a file with no session by its mtime)."""
    if not where.exists():
        raise CommandFailed(f"no such directory: {shown(str(where))}")
    if not where.is_dir():
        raise CommandFailed(f"{shown(str(where))} is not a directory")
    files = sorted(where.glob("*.jsonl"))
    found = [summarize(p, config) for p in files if p.is_file()]

    def newest(s: Summary) -> float:
        if s.start is not None:
            return s.start
        try:
            return s.path.stat().st_mtime
        except OSError:
            return 0.0

    return sorted(found, key=newest, reverse=True)


def run(args: argparse.Namespace, config: ConsoleConfig, out: Output) -> int:
    where = Path(args.dir) if args.dir else captures_dir()
    if not args.dir and not where.exists():
        found: list[Summary] = []  # nothing recorded yet: the default folder comes with it
    else:
        found = list_captures(where, config)
    if out.json:
        for s in found:
            out.emit(s.as_json())
        out.result({"command": "captures", "dir": str(where), "captures": len(found), "ok": True})
        return 0
    if not found:
        out.line(f"no captures in {where}")
        return 0
    out.line(_row("start", "port", "duration", "frames", "errors", "armed", "path"))
    for s in found:
        path = shown(str(s.path), 400)
        if s.problem is not None:
            out.line(_row(_when(s), s.port, "-", "-", "-", "-", f"{path} ({s.problem})"))
            continue
        length = _duration(s.seconds) + ("" if s.closed else "*")
        flaws = s.flaws()
        if flaws:
            path += f" (BROKEN: {'; '.join(flaws)})"
        out.line(_row(_when(s), s.port, length, s.frames, s.errors, s.armed, path))
    if any(s.problem is None and not s.closed for s in found):
        out.line("* no closing record: still being written, or the run ended early")
    if any(s.flaws() for s in found):
        out.line("BROKEN: `fap-console decode FILE` lists what is wrong, line by line")
    return 0


def _row(*cells: object) -> str:
    """Fixed columns, the path last and whole (it is what the next command needs)."""
    start, port, length, frames, errors, armed, path = (str(c) for c in cells)
    port = shown(port, 22)
    return f"{start:19}  {port:22}  {length:>8}  {frames:>6}  {errors:>6}  {armed:>5}  {path}"
