"""`fap-emulator`: serve an emulated interface board on a pseudo-terminal or a TCP port."""

from __future__ import annotations

import argparse
import functools
import os
import sys
from collections.abc import Callable, Sequence
from typing import NoReturn

from .board import Board
from .defects import Defects, apply_defect
from .faults import FAULT_NAMES
from .options import (
    BoardConfig,
    OptionError,
    parse_baud,
    parse_boot_ms,
    parse_fault,
    parse_mode,
    parse_ranges,
    parse_rc,
    parse_seconds,
)
from .serve import PtyTransport, Server, Stop, TcpTransport, Transport, stop_on_signals

DEFAULT_HOST = "127.0.0.1"


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:
        # One line, not usage + error: scripts show it as is.
        self.exit(2, f"{self.prog}: error: {message}\n")


def _typed(name: str, parse: Callable[[str], object]) -> Callable[[str], object]:
    def convert(text: str) -> object:
        try:
            return parse(text)
        except OptionError as e:
            # argparse says "argument --NAME: " itself; do not name the option twice.
            raise argparse.ArgumentTypeError(str(e).removeprefix(f"{name}: ")) from None

    return convert


def parse_address(text: str) -> tuple[str, int]:
    """HOST:PORT, :PORT or PORT (host 127.0.0.1); [v6]:PORT for IPv6. Port 0 = pick one."""
    host, sep, port = text.rpartition(":")
    if not sep:
        host = ""
    if host.startswith("[") and host.endswith("]"):
        host = host[1:-1]
    if not port.isdigit() or not 0 <= int(port) <= 65535:
        raise OptionError(f"tcp: expected HOST:PORT with PORT 0-65535, got {text!r}")
    return host or DEFAULT_HOST, int(port)


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(
        prog="fap-emulator",
        description="Serve an emulated interface board. Control it with lines on stdin "
        "(mode auto|manual, rc V1,V2,V3,V4|drift, fault NAME VALUE, fault clear, status, "
        "requests, quit).",
    )
    where = p.add_mutually_exclusive_group(required=True)
    where.add_argument(
        "--pty",
        metavar="PATH",
        help="make a pseudo-terminal, symlinked at PATH (PATH.lock marks it as ours; "
        "refused while another fap-emulator serves PATH)",
    )
    where.add_argument(
        "--tcp",
        metavar="HOST:PORT",
        type=_typed("tcp", parse_address),
        help="serve raw bytes over TCP for socket:// (host 127.0.0.1 unless given; port 0 picks)",
    )
    p.add_argument("--mode", type=_typed("mode", parse_mode), help="auto (default) or manual")
    p.add_argument(
        "--baud", type=_typed("baud", parse_baud), help="pace bytes at this baud (9600; 0=instant)"
    )
    p.add_argument(
        "--rc", type=_typed("rc", parse_rc), help="hold the sticks at V1,V2,V3,V4 (default: drift)"
    )
    p.add_argument(
        "--turnaround",
        type=_typed("turnaround", lambda t: parse_seconds("turnaround", t)),
        metavar="TIME",
        help="the board's time between a request and its reply (0.3ms; a unit is required)",
    )
    p.add_argument(
        "--boot-ms",
        metavar="MS",
        type=_typed("boot", parse_boot_ms),
        help="reboot on each open and ignore what arrives for MS milliseconds, as an "
        "Arduino does when the port opens (0: no reset, the default)",
    )
    p.add_argument(
        "--ranges",
        metavar="L:H,L:H,L:H,L:H",
        type=_typed("ranges", parse_ranges),
        help="permitted angle of servos 1-4 in degrees (20:80 each)",
    )
    helps = {
        "drop": "drop every Nth reply (all = a hung board)",
        "corrupt": "corrupt the checksum of every Nth reply",
        "garbage": "send N garbage bytes before every reply",
        "split": "silence between reply bytes (2ms or 0.002s: a unit is required)",
        "latency": "extra time before every reply (16ms: a USB adapter's latency timer; "
        "a unit is required)",
        "noise": "the next N servo commands arrive damaged: answered 0xFD, nothing applied",
    }
    for name in FAULT_NAMES:
        p.add_argument(
            f"--{name}",
            type=_typed(name, functools.partial(parse_fault, name)),
            metavar={"drop": "N|all", "split": "TIME", "latency": "TIME"}.get(name, "N"),
            help=helps[name],
        )
    p.add_argument(
        "--stuck-switch",
        action="store_true",
        help="a faulty board: the safety pilot's switch never takes over",
    )
    p.add_argument("--swap", metavar="A:B", help="a wiring fault: sticks A and B swapped")
    p.add_argument(
        "--mix", metavar="A:B", help="a mixing fault: channel B moves with stick A, in step"
    )
    p.add_argument("--short-stick", metavar="N", help="stick N never reaches its ends")
    p.add_argument("--jitter-stick", metavar="N", help="stick N never rests (it jitters)")
    p.add_argument("--bad-echo", metavar="N", help="servo N's echo carries another value")
    return p


def _defects(p: argparse.ArgumentParser, args: argparse.Namespace) -> Defects | None:
    given = {
        "stuck_switch": "1" if args.stuck_switch else None,
        "swap": args.swap,
        "mix": args.mix,
        "short_stick": args.short_stick,
        "jitter_stick": args.jitter_stick,
        "bad_echo": args.bad_echo,
    }
    if all(v is None for v in given.values()):
        return None
    defects = Defects()
    for name, value in given.items():
        if value is not None:
            try:
                apply_defect(defects, name, value)
            except ValueError as e:
                p.error(str(e))
    return defects


def connect_hint(path: str) -> str:
    """What to run next, for a person who started `fap-emulator --pty PATH` by hand."""
    return (
        f"fap-emulator: serving a board at {path}; connect with: fap-console --port {path} "
        "(type help here for the switch, sticks and faults)"
    )


def config_from_args(args: argparse.Namespace) -> BoardConfig:
    config = BoardConfig(
        mode=args.mode,
        baud=args.baud,
        turnaround=args.turnaround,
        ranges=args.ranges,
        boot=args.boot_ms,
    )
    if args.rc is not None:
        config.rc, config.rc_given = args.rc, True
    config.faults = {n: getattr(args, n) for n in FAULT_NAMES if getattr(args, n) is not None}
    return config


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of `fap-emulator` and `python -m emulator`."""
    parser = build_parser()
    args = parser.parse_args(argv)
    config = config_from_args(args)
    config.defects = _defects(parser, args)
    board = Board("pty" if args.pty else "tcp", config)
    transport: Transport
    try:
        with stop_on_signals():
            try:
                if args.pty:
                    transport = PtyTransport(board, args.pty)
                    announce = transport.device
                else:
                    transport = TcpTransport(board, *args.tcp)
                    announce = transport.url
            except OSError as e:
                where = args.pty or "{}:{}".format(*args.tcp)
                print(f"fap-emulator: cannot serve on {where}: {e.strerror or e}", file=sys.stderr)
                return 1
            try:
                # select() waits on sockets only on Windows: no stdin control there.
                server = Server(board, transport, control_fd=0 if os.name == "posix" else None)
                server.say(announce)  # stdout's first line: the device, for scripts
                if args.pty:
                    server.say(connect_hint(args.pty), server.err)
                server.run()
            except OSError as e:
                print(f"fap-emulator: stopped serving: {e.strerror or e}", file=sys.stderr)
                return 1
            finally:
                transport.close()
    except (Stop, KeyboardInterrupt):
        pass
    return 0


if __name__ == "__main__":
    sys.exit(main())
