"""`fap-console preflight`: the guided bench check, prompting on the terminal (stderr / stdin).

Instructions and questions go to stderr and answers come from stdin, one line
each, so a script can be the person (tests are); step results go to stdout, and
the last line is `report: PATH`. Exit 0 only when every step passed; 1 a step
failed or was skipped (or the person's input ended); 130 Ctrl-C, 128+N a signal.
Whatever ends it, the run ends with STOP (the failsafe values) and a report.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any

from .. import signals
from ..capture.records import state_dir
from ..config import ConsoleConfig
from ..errors import FapError
from ..preflight import report as reports
from ..preflight.model import STEPS, Limits, Report, StepReport
from ..preflight.runner import Preflight, Stopped
from .common import Output, UsageError, open_client, resolve_port
from .outputs import prepare

EXIT_INTERRUPTED = 130


def parse_steps(text: str) -> list[str]:
    """ "link,sticks" as step names in the check's order; UsageError naming a bad one."""
    names = [n.strip().lower() for n in text.split(",") if n.strip()]
    bad = [n for n in names if n not in STEPS]
    if bad or not names:
        raise UsageError(
            f"--steps: unknown step {bad[0]!r}" if bad else "--steps: no step given"
        ) from None
    return [s for s in STEPS if s in names]


def report_base(args: argparse.Namespace) -> Path:
    return Path(args.report) if args.report else state_dir() / "preflight"


class Prompter:
    """The person at a terminal (or a script on a pipe): questions on stderr, answers on stdin.

    At a terminal, what is typed before a question is asked answers nothing (it is
    flushed first: an answer can start a servo), and waits show a countdown on a
    line of their own that the next line replaces.
    """

    def __init__(self, out: Output) -> None:
        self.out = out
        self._live = False
        """A countdown line is on the terminal, to be replaced by the next line."""

    def _say(self, text: str, end: str) -> None:
        if self._live:
            text = "\r\033[K" + text
            self._live = False
        sys.stderr.write(text + end)
        sys.stderr.flush()

    def tell(self, text: str, cue: str = "") -> None:
        self._say(text, "\n")

    def ask(self, text: str, keys: str) -> str:
        _flush_typeahead(sys.stdin)
        self._say(text, " ")
        try:
            line = sys.stdin.readline()
        except (OSError, ValueError):
            line = ""
        if not line.endswith("\n"):
            self._say("", "\n")
            raise Stopped("no answer: the input ended")
        answer = line.strip().lower()
        answer = {"yes": "y", "no": "n", "skip": "s"}.get(answer, answer)
        if answer[:1] in keys and answer:
            return answer[:1]
        return "" if "y" not in keys or not answer else "n"  # only y is a yes

    def show(self, text: str) -> None:
        # Live values and countdowns are for a person watching; a script reads the report.
        if _is_terminal(sys.stderr):
            sys.stderr.write("\r\033[K" + text)
            sys.stderr.flush()
            self._live = True

    def begin(self, name: str) -> None:
        pass  # the step's line comes when it ends

    def done(self, step: StepReport) -> None:
        if self._live:
            self._say("", "")
        self.out.line(f"{step.name}: {step.result}: {step.summary}")
        self.out.emit({"event": "step", **step.as_json()})

    def check(self) -> None:
        pass  # Ctrl-C arrives as KeyboardInterrupt in the main thread


def _is_terminal(stream: Any) -> bool:
    try:
        return bool(stream.isatty())
    except (AttributeError, OSError, ValueError):
        return False


def _flush_typeahead(stream: Any) -> None:
    """Drop what was typed at a terminal before now (not a pipe: a script answers ahead)."""
    if not _is_terminal(stream):
        return
    try:
        import termios

        termios.tcflush(stream.fileno(), termios.TCIFLUSH)
    except (ImportError, OSError, ValueError):  # Windows: no termios; the line is read as is
        pass


def limits_from(args: argparse.Namespace) -> Limits:
    return Limits(
        travel=args.travel / 100, jitter=args.jitter, timeout=args.timeout, hold=args.hold
    )


def run(args: argparse.Namespace, config: ConsoleConfig, out: Output) -> int:
    # --steps "" names no step: a usage error, not "all of them".
    steps = parse_steps(args.steps) if args.steps is not None else list(STEPS)
    if args.junit:
        prepare(args.junit, "the JUnit report")
    port = resolve_port(args, config)
    started = time.time()
    reports.check_base(report_base(args))
    folder = reports.run_folder(report_base(args), port, started)
    if not args.no_record and not args.record:
        args.record = str(folder / "capture.jsonl")  # the run's capture, beside its report
    ended: BaseException | None = None
    report: Report | None = None
    code = 1
    try:
        with open_client(args, config, out) as client:
            check = Preflight(
                client,
                config,
                Prompter(out),
                steps=steps,
                limits=limits_from(args),
                shield=signals.SHIELD.shielded,
            )
            try:
                report = check.run()
            except (KeyboardInterrupt, SystemExit, Exception) as e:  # the runner STOPped already
                ended = e
                report = check.report
            late = signals.SHIELD.take_held()
            ended = ended or late
    finally:
        if report is not None:
            code, message = _outcome(report, ended)
            _write(args, out, report, folder, message)
    return code


def _outcome(report: Report, ended: BaseException | None) -> tuple[int, str | None]:
    """The exit code, and the one line on stderr that says why it is not 0."""
    if isinstance(ended, KeyboardInterrupt):
        return EXIT_INTERRUPTED, "interrupted"
    if isinstance(ended, SystemExit):
        code = ended.code if isinstance(ended.code, int) else 1
        return code, f"stopped by {signals.name(code - 128)}"
    if isinstance(ended, Stopped | FapError):
        return 1, f"pre-flight stopped: {ended}"
    if ended is not None:
        return 1, f"pre-flight stopped: internal error: {type(ended).__name__}: {ended}"
    if report.result == "PASS":
        return 0, None
    failed = [s.name for s in report.steps if s.result == "FAIL"]
    if failed:
        return 1, f"pre-flight FAILED: {', '.join(failed)}"
    skipped = [s.name for s in report.steps if s.result != "PASS"]
    return 1, f"pre-flight INCOMPLETE: skipped {', '.join(skipped)}"


def _write(
    args: argparse.Namespace, out: Output, report: Report, folder: Path, message: str | None
) -> None:
    """The report's files, then its lines: the failure (stderr), and `report: PATH` last."""
    path = reports.write(report, folder, junit=bool(args.junit))
    if args.junit:
        Path(args.junit).write_bytes(reports.as_junit(report))
    out.line(f"pre-flight: {report.result}; {report.failsafe}")
    summary: dict[str, Any] = {"command": "preflight", "result": report.result, "report": str(path)}
    summary["steps"] = [{"name": s.name, "result": s.result} for s in report.steps]
    summary["failsafe"] = report.failsafe
    if message is None:
        out.result({**summary, "ok": True})
    else:
        out.result({**summary, "ok": False, "error": message})
        out.note(f"fap-console: {message}")
    if out.json:
        out.note(f"report: {path}")
    else:
        out.line(f"report: {path}")
