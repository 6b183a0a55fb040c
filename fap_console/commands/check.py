"""`fap-console check`: a board self-test of every command and error path, table and JUnit."""

from __future__ import annotations

import argparse
import functools
import operator
import socket
import textwrap
import time
import xml.etree.ElementTree as ET
from collections.abc import Callable
from dataclasses import dataclass
from datetime import UTC, datetime
from typing import Any

from ..config import ConsoleConfig
from ..errors import CorruptReply, EchoMismatch, LinkDown, RequestTimeout
from ..outputs import prepare
from ..protocol import (
    SERVO_COUNT,
    ErrorCode,
    ErrorReply,
    FastRead,
    FastReadReply,
    FastWrite,
    FastWriteEcho,
    ReadIn,
    ReadInReply,
    Reply,
    ServoEcho,
    SetServo,
    echo_of,
)
from ..protocol.words import reply_text, reply_words
from ..state import ErrorKind
from .common import CommandFailed, Output, latency_note, open_client, resolve_port
from .describe import hexs, mismatch_text, servo_name
from .honesty import loopback_message, returned_request

AUTO, MANUAL, UNKNOWN = "AUTO", "MANUAL", "UNKNOWN"

BAD_CHECKSUM = bytes([0x04, 0x00, 0x55])
"""A read of servo 1 with a wrong checksum byte: harmless even if a board accepted it."""
UNKNOWN_COMMAND = bytes([0x07, 0x00, 0xAA])
READS = (0x04, 0x06)
"""First bytes of read requests (and of their replies)."""
BAD_READ_INDEX = bytes([0x04, 0x04, 0xAA])
HUNG_AFTER = 2
"""Timeouts in a row after which the board is taken to be hung: the rest are not run
(13 timeouts would take 4 s to say what two already say)."""


@dataclass
class Result:
    name: str
    sent: bytes
    expected: str
    got: str
    passed: bool
    seconds: float
    ran: bool = True
    """False for a check not run (the board stopped answering, or the link went down)."""
    reply: bytes = b""
    """The reply frame's bytes, when a frame came back."""

    @property
    def answer(self) -> str:
        """The reply in the table's few columns: its hex, or why there is none."""
        if self.reply:
            return hexs(self.reply)
        if not self.ran:
            return "not run"
        return "timeout" if "timeout" in self.got else self.got


Expect = Callable[[Reply], bool]


class SelfTest:
    """Runs the checks in order against a started client, collecting one Result each."""

    def __init__(self, client: Any, config: ConsoleConfig) -> None:
        self.client = client
        self.config = config
        self.results: list[Result] = []
        self.mode = UNKNOWN
        self.link_down: str | None = None
        self.sent_back = 0
        """Reads whose "reply" was the request itself: a loopback, not a board."""
        self.timeouts_in_a_row = 0

    def ask(
        self, name: str, sent: bytes, send: Callable[[], Reply], expected: str, ok: Expect
    ) -> Reply | None:
        why_not = self.not_running()
        if why_not is not None:
            self.results.append(Result(name, sent, expected, why_not, False, 0.0, ran=False))
            return None
        start = time.perf_counter()
        reply: Reply | None = None
        timed_out = False
        try:
            reply = send()
            got = reply_text(reply)
        except EchoMismatch as e:
            reply = e.received if isinstance(e.received, _REPLY_TYPES) else None
            got = reply_text(reply) if reply is not None else mismatch_text(e)
        except CorruptReply:
            # An answer, damaged: the board is there (not a step towards "hung"), and the
            # words are the client's error kind for it, as in the error counts.
            got = str(ErrorKind.CORRUPT_REPLY)
        except RequestTimeout:
            got = "no reply (timeout)"
            timed_out = True
        except LinkDown as e:
            self.link_down = str(e)
            got = "link down"
        seconds = time.perf_counter() - start
        self.timeouts_in_a_row = self.timeouts_in_a_row + 1 if timed_out else 0
        passed = reply is not None and ok(reply)
        if reply is not None and not passed and sent[0] in READS and returned_request(sent, reply):
            # A write's echo is the request by design; a read's never needs to be.
            got += ": the request itself came back"
            self.sent_back += 1
        received = reply.encode() if reply is not None else b""
        self.results.append(Result(name, sent, expected, got, passed, seconds, reply=received))
        return reply

    def not_running(self) -> str | None:
        """Why the remaining checks are not run, or None to go on."""
        if self.link_down is not None:
            return "not run (link down)"
        if self.timeouts_in_a_row >= HUNG_AFTER:
            return "not run (board not answering)"
        return None

    @property
    def not_run(self) -> int:
        return sum(not r.ran for r in self.results)

    def refusal_expected(self) -> frozenset[ErrorCode]:
        """Outside AUTO a servo command's 0xFE is an answer the check expects (counted apart
        from the board's errors); in AUTO it would be a takeover mid-check, an error."""
        return frozenset() if self.mode == AUTO else frozenset({ErrorCode.SAFETY_PILOT})

    def write_expectation(self, frame: SetServo | FastWrite) -> tuple[str, Expect]:
        echo = echo_of(frame)
        refused = ErrorReply(ErrorCode.SAFETY_PILOT)
        if self.mode == AUTO:
            return reply_words(echo), lambda r: r == echo
        if self.mode == MANUAL:
            return reply_words(refused), lambda r: r == refused
        return f"{reply_words(echo)} or 0xFE", lambda r: r in (echo, refused)

    def run(self) -> None:
        failsafe = self.config.failsafe
        request = self.client.request
        raw = self.client.request_raw
        # Servo commands carry the failsafe values: the one setting that is safe to
        # leave on a real aircraft. The first answer tells who has control.
        for servo in range(1, SERVO_COUNT + 1):
            frame = SetServo(servo, failsafe[servo - 1])
            expected, ok = self.write_expectation(frame)
            name = f"set {servo_name(self.config, servo)}"
            send = functools.partial(request, frame, expect=self.refusal_expected())
            reply = self.ask(name, frame.encode(), send, expected, ok)
            if servo == 1 and self.mode == UNKNOWN:
                if reply == echo_of(frame):
                    self.mode = AUTO
                elif reply == ErrorReply(ErrorCode.SAFETY_PILOT):
                    self.mode = MANUAL
        fast = FastWrite((failsafe[0], failsafe[1], failsafe[2]))
        expected, ok = self.write_expectation(fast)
        send = functools.partial(request, fast, expect=self.refusal_expected())
        self.ask("fast write servos 1-3", fast.encode(), send, expected, ok)
        # In AUTO a read returns what the autopilot commanded (just now); in MANUAL
        # the safety pilot's sticks, which can be anything.
        for index in range(SERVO_COUNT):
            read = ReadIn(index)
            name = f"read {servo_name(self.config, index + 1)}"
            if self.mode == AUTO:
                want = ReadInReply(failsafe[index])
                text, ok = reply_words(want), functools.partial(operator.eq, want)
            else:
                text, ok = "any value", (lambda r: isinstance(r, ReadInReply))
            self.ask(name, read.encode(), functools.partial(request, read), text, ok)
        if self.mode == AUTO:
            want3 = FastReadReply((failsafe[0], failsafe[1], failsafe[2]))
            text, ok = reply_words(want3), (lambda r: r == want3)
        else:
            text, ok = "any values", (lambda r: isinstance(r, FastReadReply))
        self.ask("fast read servos 1-3", FastRead().encode(), lambda: request(FastRead()), text, ok)
        for name, data, code in (
            ("bad checksum", BAD_CHECKSUM, ErrorCode.CHECKSUM),
            ("unknown command", UNKNOWN_COMMAND, ErrorCode.GENERAL),
            ("bad read index", BAD_READ_INDEX, ErrorCode.GENERAL),
        ):
            error = ErrorReply(code)
            self.ask(
                name,
                data,
                functools.partial(raw, data, expect={code}),  # counted apart: it asks for it
                reply_words(error),
                functools.partial(operator.eq, error),
            )


_REPLY_TYPES = (ServoEcho, ReadInReply, FastWriteEcho, FastReadReply, ErrorReply)


def write_junit(path: str, port: str, mode: str, results: list[Result], started: datetime) -> None:
    """A JUnit XML report: one testcase per check, a <failure> for each that failed."""
    failures = sum(r.ran and not r.passed for r in results)
    skipped = sum(not r.ran for r in results)
    total_time = f"{sum(r.seconds for r in results):.6f}"
    suites = ET.Element(
        "testsuites",
        name="fap-console check",
        tests=str(len(results)),
        failures=str(failures),
        errors="0",
        time=total_time,
    )
    suite = ET.SubElement(
        suites,
        "testsuite",
        name=f"fap-console check {port}",
        tests=str(len(results)),
        failures=str(failures),
        errors="0",
        skipped=str(skipped),
        time=total_time,
        timestamp=started.isoformat(timespec="seconds"),
        hostname=socket.gethostname(),
    )
    props = ET.SubElement(suite, "properties")
    ET.SubElement(props, "property", name="port", value=port)
    ET.SubElement(props, "property", name="mode", value=mode)
    for r in results:
        case = ET.SubElement(
            suite, "testcase", classname="fap_console.check", name=r.name, time=f"{r.seconds:.6f}"
        )
        if not r.ran:
            ET.SubElement(case, "skipped", message=r.got)
        elif not r.passed:
            failure = ET.SubElement(
                case, "failure", message=f"expected {r.expected}, got {r.got}", type="CheckFailed"
            )
            failure.text = f"sent: {hexs(r.sent)}\nexpected: {r.expected}\ngot: {r.got}\n"
    tree = ET.ElementTree(suites)
    ET.indent(tree)
    try:
        tree.write(path, encoding="utf-8", xml_declaration=True)
    except OSError as e:
        raise CommandFailed(f"cannot write the JUnit report {path}: {e.strerror or e}") from None


def run(args: argparse.Namespace, config: ConsoleConfig, out: Output) -> int:
    port = resolve_port(args, config)
    if args.junit:
        # Before the board is touched, not after 13 checks.
        prepare(args.junit, "the JUnit report")
    started = datetime.now(UTC)
    with open_client(args, config, out) as client:
        test = SelfTest(client, config)
        test.run()
        slow = latency_note(client)
    results = test.results
    passed = sum(r.passed for r in results)
    not_run = test.not_run
    failed = len(results) - passed - not_run
    for r in results:
        out.emit(
            {
                "check": r.name,
                "sent": r.sent.hex() if r.ran else None,  # a check not run sent nothing
                "expected": r.expected,
                "got": r.got,
                "reply": r.reply.hex(),
                "pass": r.passed,
                "ran": r.ran,
                "seconds": round(r.seconds, 6),
            }
        )
    summary = {
        "command": "check",
        "port": port,
        "mode": test.mode,
        "passed": passed,
        "failed": failed,
        "not_run": not_run,
    }
    if slow is not None:
        summary["latency"] = slow
    if failed == 0 and not_run == 0:
        out.result({**summary, "ok": True})
    else:
        out.partial = summary
    if not out.json:
        from rich import box
        from rich.table import Table

        # Five narrow columns: at 80 (a pipe, an SSH session) no hex wraps; what
        # a failed check expected is said under the table, one line each.
        table = Table(
            title=f"board self-test on {port} (control: {test.mode})",
            title_justify="left",
            box=box.SIMPLE_HEAD,
            pad_edge=False,
        )
        table.add_column("#", justify="right", no_wrap=True)
        table.add_column("check")
        table.add_column("sent", no_wrap=True)
        table.add_column("reply", no_wrap=True)
        table.add_column("result", no_wrap=True)
        for n, r in enumerate(results, start=1):
            if not r.ran:
                verdict = "[yellow]NOT RUN[/]"
            else:
                verdict = "[green]PASS[/]" if r.passed else "[bold red]FAIL[/]"
            table.add_row(str(n), r.name, hexs(r.sent), r.answer, verdict)
        out.console.print(table)
        for n, r in enumerate(results, start=1):
            if r.ran and not r.passed:
                text = f"{n:>2} {r.name}: expected {r.expected}, got {r.got}"
                width = max(40, out.console.width)
                out.line(textwrap.fill(text, width, subsequent_indent="   "))
        tail = f", {not_run} not run" if not_run else ""
        out.line(f"{len(results)} checks: {passed} passed, {failed} failed{tail}")
        if slow is not None:
            out.line(textwrap.fill(slow, max(40, out.console.width)))
        if test.mode == AUTO:
            out.line("reads in AUTO must return the values just commanded (the failsafe values)")
        elif test.mode == MANUAL:
            out.line(
                "MANUAL: servo commands must be refused; reads return the safety pilot's inputs"
            )
    if args.junit:
        write_junit(args.junit, port, test.mode, results, started)
        out.note(f"JUnit report: {args.junit}")
    if test.sent_back:
        raise CommandFailed(f"check failed: {loopback_message(port)}")
    if test.link_down is not None:
        raise CommandFailed(f"check stopped: {test.link_down}")
    if not_run:
        raise CommandFailed(
            f"board not answering: {not_run} checks not run "
            f"({HUNG_AFTER} timeouts in a row; is it powered and on this port?)"
        )
    if failed:
        names = ", ".join(r.name for r in results if not r.passed)
        raise CommandFailed(f"check failed: {failed} of {len(results)} checks ({names})")
    return 0
