"""Writing a run's report: report.md (a table per step), report.json, report.xml (JUnit)."""

from __future__ import annotations

import json
import os
import re
import xml.etree.ElementTree as ET
from collections import deque
from datetime import UTC, datetime
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ..errors import FapError
from .model import FAIL, SKIPPED, Report

if TYPE_CHECKING:
    from ..capture.records import CaptureRecord
    from ..config import ConsoleConfig


class ReportUnwritable(FapError):
    """The report folder or a file in it cannot be written; the message says why."""


def check_base(base: Path) -> None:
    """Fail now, in one line, if reports cannot be written under `base` (before the board)."""
    try:
        base.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise ReportUnwritable(
            f"cannot write pre-flight reports in {base}: {e.strerror or e}"
        ) from None
    if not os.access(base, os.W_OK | os.X_OK):
        raise ReportUnwritable(f"cannot write pre-flight reports in {base}: permission denied")


def run_folder(base: Path, port: str, started: float) -> Path:
    """`BASE/2026-12-16T06-40-12Z_dev-ttyUSB0`: one folder per run, named by date and port."""
    when = datetime.fromtimestamp(started, UTC).strftime("%Y-%m-%dT%H-%M-%SZ")
    name = re.sub(r"[^A-Za-z0-9._-]+", "-", port.split("?", 1)[0]).strip("-") or "port"
    folder = base / f"{when}_{name}"
    n = 1
    while folder.exists():
        n += 1
        folder = base / f"{when}_{name}-{n}"
    return folder


def _iso(t: float | None) -> str | None:
    return datetime.fromtimestamp(t, UTC).isoformat(timespec="seconds") if t is not None else None


def as_json(report: Report) -> dict[str, Any]:
    return {
        "port": report.port,
        "started": _iso(report.started),
        "finished": _iso(report.finished),
        "result": report.result,
        "complete": report.interrupted is None,
        "interrupted": report.interrupted,
        "failsafe": report.failsafe,
        "capture": report.capture,
        "suggested_config": report.suggested_config,
        "steps": [s.as_json() for s in report.steps],
    }


def as_markdown(report: Report) -> str:
    out = [
        f"# Pre-flight check: {report.result}",
        "",
        f"- port: `{report.port}`",
        f"- started: {_iso(report.started)}, finished: {_iso(report.finished)}",
    ]
    if report.interrupted:
        out.append(f"- **interrupted** ({report.interrupted}): a partial report")
    out.append(f"- ended with: {report.failsafe}")
    if report.capture:
        out.append(f"- capture: `{report.capture}`")
    else:  # a reader looking for the run's traffic or its plot learns why there is none
        out.append("- capture: none, so no plot (the run was not recorded)")
    for step in report.steps:
        out += ["", f"## {step.name}: {step.result}", "", step.summary, ""]
        if step.table:
            out += ["| check | found |", "| :- | :- |"]
            out += [f"| {_cell(a)} | {_cell(b)} |" for a, b in step.table]
    if report.suggested_config:
        out += [
            "",
            "## Suggested config",
            "",
            "For your `--config` file, from the measured sticks:",
            "",
            "```toml",
            report.suggested_config.rstrip("\n"),
            "```",
        ]
    return "\n".join(out) + "\n"


def _cell(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ")


def as_junit(report: Report) -> bytes:
    failures = sum(s.result == FAIL for s in report.steps)
    skipped = sum(s.result == SKIPPED for s in report.steps)
    suite = ET.Element(
        "testsuite",
        name="fap-console preflight",
        tests=str(len(report.steps)),
        failures=str(failures),
        skipped=str(skipped),
        timestamp=_iso(report.started) or "",
        time=f"{sum(s.seconds for s in report.steps):.3f}",
        hostname=report.port,
    )
    for step in report.steps:
        case = ET.SubElement(
            suite, "testcase", classname="preflight", name=step.name, time=f"{step.seconds:.3f}"
        )
        if step.result == FAIL:
            ET.SubElement(case, "failure", message=step.summary).text = json.dumps(step.evidence)
        elif step.result == SKIPPED:
            ET.SubElement(case, "skipped", message=step.summary)
    root = ET.Element("testsuites")
    root.append(suite)
    return ET.tostring(root, encoding="utf-8", xml_declaration=True)


PLOT = "plot.png"
"""The run's capture plotted, beside report.md (needs the `plot` extra, matplotlib)."""


def plot(report: Report, folder: Path) -> str:
    """Draw the run's capture into `folder`/PLOT; the lines report.md shows for it.

    A plot never costs the report: without matplotlib, or on any failure, report.md
    says why there is none instead.
    """
    if not report.capture or not Path(report.capture).is_file():
        return ""
    # Lazy: the report needs no plotting library unless a capture is there to plot.
    from ..commands.plot import draw
    from ..config import ConsoleConfig
    from ..replay.series import plot_data
    from ..replay.source import CaptureSource

    try:
        data = plot_data(CaptureSource.open(Path(report.capture)), ConsoleConfig())
        draw(data, [1, 2, 3, 4], folder / PLOT)
    except Exception as e:  # noqa: BLE001 - matplotlib missing (CommandFailed) or a bad capture
        return f"\n(no plot of the run: {e})\n"
    return (
        "\n## The run, plotted\n\n"
        f"![commanded, echoed and read-back values per servo, control bands shaded]({PLOT})\n"
    )


CAPTURE = "capture.jsonl"
"""The run's own capture, beside its report."""


LOOKBACK = 3.0
"""Seconds of the session before the check replayed to see what is under way when it
starts: longer than any reply's deadline and the quiet after a timeout (a late reply's
horizon, `client.matching.LATE_HORIZON`)."""


def slice_capture(
    source: Path, dest: Path, start: float, end: float, config: ConsoleConfig | None = None
) -> int:
    """Copy the records of `source` (a capture still being written, perhaps) from `start`
    to `end` (unix seconds) into `dest`, closed; how many. The console's capture covers
    its whole session, and the check's report is about the check. The state notes from
    before `start` (the link's port and baud, arming) open the slice, stamped `start`.

    The bytes start with the first request sent with no exchange under way, and end
    before the last one sent if one is under way at `end` (as the replay of the session
    sees it, with `config`): cut between a poll and its reply, the slice opened with a
    reply to nothing (an error in a clean check's capture), or closed on a request that
    got no reply."""
    from ..capture.records import CaptureError, encode_record, is_closing, parse_record
    from ..config import ConsoleConfig
    from ..replay.engine import ReplayEngine

    config = config or ConsoleConfig()
    engine = ReplayEngine(config)
    recent: deque[CaptureRecord] = deque()
    """The session's records in the LOOKBACK before `start`, for the engine."""
    begun = False
    watching: ReplayEngine | None = None
    """The engine fed the slice's last LOOKBACK, to see what is under way at `end`."""
    held: list[tuple[str, CaptureRecord, bool]] = []
    """Those records' lines, held back, each with whether no exchange was under way
    just before it (a request sent then starts one)."""
    kept = 0
    notes: dict[str, str] = {}
    with source.open(encoding="utf-8", errors="replace") as f, dest.open("w") as out:
        for n, text in enumerate(f, start=1):
            if not text.endswith("\n"):
                break  # a line the console is writing now, or one cut short
            try:
                record = parse_record(text, n, str(source))
            except CaptureError:
                continue
            if is_closing(record) or record.t > end:
                continue
            if record.t < start:
                if not record.data and isinstance(record.extra.get("note"), str):
                    notes[record.extra["note"]] = encode_record(
                        start, record.dir, b"", **record.extra
                    )
                recent.append(record)
                while recent[0].t < record.t - LOOKBACK:
                    recent.popleft()
                continue
            if not begun:
                engine.feed(recent)
                recent.clear()
                if record.data:
                    # A board that never falls quiet: its bytes from LOOKBACK on.
                    begun = record.dir == "tx" and (
                        engine.quiet_before(record) or record.t - start > LOOKBACK
                    )
                    if not begun:
                        engine.feed_one(record)
                        continue
                    if record.t >= end - LOOKBACK:
                        watching = engine  # fed up to here already
                else:
                    engine.feed_one(record)  # a note (the link going down) counts too
            for note in notes.values():
                out.write(note + "\n")
                kept += 1
            notes.clear()
            if record.t >= end - LOOKBACK:
                watching = watching or ReplayEngine(config)
                # Nothing awaiting a reply (a late one may come: the timeout stays in).
                tx = bool(record.data) and record.dir == "tx"
                quiet = tx and watching.quiet_at(record.t, sending=True, late=False)
                watching.feed_one(record)
                held.append((text, record, quiet))
                continue
            out.write(text)
            kept += 1
        cut = len(held)
        if watching is not None and not watching.quiet_at(end, late=False):
            cut = max((i for i, (_, _, quiet) in enumerate(held) if quiet), default=cut)
        for i, (text, record, _) in enumerate(held):
            if i < cut or not record.data:  # the notes after the cut stay
                out.write(text)
                kept += 1
        out.write(encode_record(end, "rx", b"", end="closed", records=kept) + "\n")
    return kept


def write(report: Report, folder: Path, *, junit: bool, with_plot: bool = True) -> Path:
    """Write the report's files into `folder` (made if needed); returns report.md's path.

    Without `with_plot` report.md says its plot is on its way: `add_plot` draws it
    (seconds, with matplotlib) and writes report.md again.
    """
    try:
        folder.mkdir(parents=True, exist_ok=True)
        drawn = plot(report, folder) if with_plot else "\n(the plot of the run is being drawn)\n"
        files = {
            "report.json": (json.dumps(as_json(report), indent=2) + "\n").encode(),
            "report.md": (as_markdown(report) + drawn).encode(),
        }
        if junit:
            files["report.xml"] = as_junit(report)
        _replace(folder, files)
    except OSError as e:
        raise ReportUnwritable(
            f"cannot write the pre-flight report in {folder}: {e.strerror or e}"
        ) from None
    return folder / "report.md"


PLOT_TIMEOUT = 120.0
"""Seconds a plot drawn in a child process may take."""


def plot_in_child(report: Report, folder: Path) -> str:
    """As `plot`, drawn by `fap-console plot` in a process of its own: a console that is
    still driving a board must not lend matplotlib its interpreter (drawing held the link
    thread off the port for whole round trips: late replies read as board errors)."""
    if not report.capture or not Path(report.capture).is_file():
        return ""
    import subprocess
    import sys

    command = [sys.executable, "-m", "fap_console.cli", "plot", report.capture]
    command += ["-o", str(folder / PLOT)]
    try:
        done = subprocess.run(
            command, capture_output=True, text=True, timeout=PLOT_TIMEOUT, check=False
        )
    except (OSError, subprocess.TimeoutExpired) as e:
        return f"\n(no plot of the run: {e})\n"
    if done.returncode != 0:
        why = (done.stderr.strip().splitlines() or [f"exit {done.returncode}"])[-1]
        return f"\n(no plot of the run: {why.removeprefix('fap-console: ')})\n"
    return (
        "\n## The run, plotted\n\n"
        f"![commanded, echoed and read-back values per servo, control bands shaded]({PLOT})\n"
    )


def add_plot(report: Report, folder: Path) -> None:
    """Draw the run's plot beside report.md (in a child process) and write report.md again,
    with it."""
    try:
        _replace(
            folder, {"report.md": (as_markdown(report) + plot_in_child(report, folder)).encode()}
        )
    except OSError as e:
        raise ReportUnwritable(
            f"cannot write the pre-flight report in {folder}: {e.strerror or e}"
        ) from None


def _replace(folder: Path, files: dict[str, bytes]) -> None:
    """Each file whole or not at all: a reader never sees half a report."""
    for name, data in files.items():
        tmp = folder / f".{name}.tmp"
        tmp.write_bytes(data)
        os.replace(tmp, folder / name)
