"""`send`, `fast-write` and `read`: one explicit request each, its reply checked and reported."""

from __future__ import annotations

import argparse
import shlex
from typing import Any

from ..config import ConsoleConfig
from ..errors import EchoMismatch, RequestTimeout
from ..protocol import (
    SERVO_COUNT,
    ErrorReply,
    FastRead,
    FastReadReply,
    FastWrite,
    ReadIn,
    ReadInReply,
    Reply,
    Request,
    SetServo,
    echo_of,
)
from .common import CommandFailed, Output, confirm_full_travel, open_client, resolve_port
from .describe import angle, frame_hex, mismatch_text, reply_word, servo_name, value_text
from .honesty import is_loopback, loopback_message, returned_request


def _rtt_ms(client: Any) -> float | None:
    last = client.snapshot().rtt.last
    return round(last * 1000, 3) if last is not None else None


def _reason(error: RequestTimeout) -> str:
    """The client's reason for a missing echo, without its own words on the effect
    (the command line says that once, with how to check)."""
    return "; ".join(part for part in str(error).split("; ") if "effect" not in part)


def _mark_sent(client: Any, record: dict[str, Any], frame: Request) -> None:
    """`"sent"` is the frame once bytes went out (a lost link may have sent none)."""
    if client.snapshot().counters.tx_bytes:
        record["sent"] = frame.encode().hex()


def _refused(reply: ErrorReply, what: str) -> CommandFailed:
    hint = " (the safety pilot has control)" if reply.code == 0xFE else ""
    return CommandFailed(f"{what}: the board answered {reply.label}{hint}")


def _confirm_throttle(
    args: argparse.Namespace, config: ConsoleConfig, servos: list[int], values: list[int]
) -> None:
    """The sweep's rule: a servo whose failsafe is 0 goes above it only with --yes (or a y)."""
    risky = [
        (s, v) for s, v in zip(servos, values, strict=True) if config.failsafe[s - 1] == 0 and v > 0
    ]
    if not risky or getattr(args, "yes", False):
        return
    names = ", ".join(f"{servo_name(config, s)} to {v}" for s, v in risky)
    whose = "its failsafe is" if len(risky) == 1 else "their failsafes are"
    confirm_full_travel(
        f"{args.command} sets {names} and {whose} 0 (a motor or a release?)",
        "Send it?",
        f"{args.command} of {names} not confirmed: nothing was sent",
    )


def _write(
    args: argparse.Namespace, config: ConsoleConfig, out: Output, frame: SetServo | FastWrite
) -> int:
    """Send one write, demand its exact echo (an explicit command is its own intent: no arming)."""
    servos = [frame.servo] if isinstance(frame, SetServo) else [1, 2, 3]
    values = [frame.value] if isinstance(frame, SetServo) else list(frame.values)
    what = ", ".join(
        f"{servo_name(config, s)} to {value_text(config, s, v)}"
        for s, v in zip(servos, values, strict=True)
    )
    _confirm_throttle(args, config, servos, values)  # before the port is even opened
    port = resolve_port(args, config)
    record: dict[str, Any] = {
        "command": args.command,
        "port": port,
        "servos": servos,
        "names": [config.servos[s - 1].name for s in servos],
        "values": values,
        "angles": [angle(config, s, v) for s, v in zip(servos, values, strict=True)],
        # Set once bytes are on the wire: a port that never opened sent nothing.
        "sent": None,
        "reply": None,
        "rtt_ms": None,
    }
    out.partial = record
    with open_client(args, config, out) as client:
        try:
            reply = client.request(frame)
        except RequestTimeout as e:
            _mark_sent(client, record, frame)
            # No echo is not "not done": the command may have reached the board
            # and only its echo been lost or garbled on the way back.
            raise CommandFailed(
                f"set {what}: {_reason(e)}; it may still have taken effect: "
                f"check with: fap-console read --port {shlex.quote(port)}"
            ) from None
        except EchoMismatch as e:
            _mark_sent(client, record, frame)
            if isinstance(e.received, Reply):
                record["reply"] = e.received.encode().hex()
            raise CommandFailed(f"set {what}: {mismatch_text(e)}") from None
        _mark_sent(client, record, frame)
        record.update(reply=reply.encode().hex(), rtt_ms=_rtt_ms(client))
        if isinstance(reply, ErrorReply):
            record["code"] = reply.code
            raise _refused(reply, f"set {what}")
        if reply != echo_of(frame):
            # The client raises EchoMismatch for a wrong echo; any other reply is wrong too.
            raise CommandFailed(
                f"set {what}: expected the echo {frame_hex(frame.encode())}, "
                f"got {reply_word(reply)}"
            )
        # An echo is the command itself: a loopback "verifies" it too.
        if is_loopback(client):
            raise CommandFailed(f"set {what}: {loopback_message(port)}")
    out.result({**record, "ok": True})
    rtt = record["rtt_ms"]
    took = f" in {rtt:.1f} ms" if rtt is not None else ""
    out.line(f"set {what}: echoed{took}")
    return 0


def _read(args: argparse.Namespace, config: ConsoleConfig, out: Output) -> int:
    requests: list[Request] = [FastRead()] if args.fast else [ReadIn(i) for i in range(SERVO_COUNT)]
    replies: list[Reply] = []
    port = resolve_port(args, config)
    out.partial = {"command": "read", "port": port, "fast": bool(args.fast)}
    with open_client(args, config, out) as client:
        for request in requests:
            reply = client.request(request)
            if isinstance(reply, ErrorReply):
                raise _refused(reply, f"read ({frame_hex(request.encode())})")
            expected = FastReadReply if args.fast else ReadInReply
            if not isinstance(reply, expected):
                raise CommandFailed(
                    f"read ({frame_hex(request.encode())}): got {reply_word(reply)}"
                )
            replies.append(reply)
        # Four reads that come back as the requests themselves (values 0, 1, 2, 3)
        # are a loopback; one fast read of zeros could be a fresh board: ask again.
        sent_back = all(
            returned_request(q.encode(), r) for q, r in zip(requests, replies, strict=True)
        )
        if sent_back and (not args.fast or is_loopback(client)):
            raise CommandFailed(f"read: {loopback_message(port)}")
        rtt = _rtt_ms(client)
    first = replies[0]
    values = (
        list(first.values)
        if isinstance(first, FastReadReply)
        else [r.value for r in replies if isinstance(r, ReadInReply)]
    )
    servos = list(range(1, len(values) + 1))
    out.result(
        {
            "command": "read",
            "port": port,
            "fast": bool(args.fast),
            "values": values,
            "names": [config.servos[s - 1].name for s in servos],
            "angles": [angle(config, s, v) for s, v in zip(servos, values, strict=True)],
            "rtt_ms": rtt,
            "ok": True,
        }
    )
    if not out.json:
        from rich.table import Table

        table = Table("servo", "name", "value", "angle", box=None, pad_edge=False)
        for s, v in zip(servos, values, strict=True):
            table.add_row(str(s), config.servos[s - 1].name, str(v), f"{angle(config, s, v):.1f}°")
        out.console.print(table)
        out.line("(in MANUAL these are the safety pilot's inputs; in AUTO, the last commands)")
    return 0


def run(args: argparse.Namespace, config: ConsoleConfig, out: Output) -> int:
    if args.command == "send":
        return _write(args, config, out, SetServo(args.servo, args.value))
    if args.command == "fast-write":
        return _write(args, config, out, FastWrite((args.v1, args.v2, args.v3)))
    return _read(args, config, out)
