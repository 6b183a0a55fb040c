"""The command line of `preflight` (cli_parser.py calls `add_preflight`)."""

from __future__ import annotations

import argparse
from collections.abc import Callable

from .args import at_least, seconds


def add_preflight(command: Callable[..., argparse.ArgumentParser]) -> None:
    p = command(
        "preflight",
        "guided bench check: link, the safety pilot's switch, sticks, servos, failsafe; "
        "a report to file",
    )
    p.add_argument(
        "--steps", metavar="A,B", help="only these steps (link,switch,sticks,servos,failsafe)"
    )
    where = "where reports go (default: preflight/ in the state directory)"
    p.add_argument("--report", metavar="DIR", help=where)
    p.add_argument(
        "--junit", metavar="FILE", help="also write a JUnit XML report to FILE (and report.xml)"
    )
    p.add_argument(
        "--timeout",
        type=seconds,
        default=30.0,
        metavar="SECONDS",
        help="wait this long for the switch or a stick (30)",
    )
    p.add_argument(
        "--hold",
        type=seconds,
        default=0.5,
        metavar="SECONDS",
        help="each servo stays at each position this long (0.5)",
    )
    p.add_argument(
        "--travel",
        type=at_least(1, "travel", 100),
        default=90,
        metavar="PERCENT",
        help="share of 0-255 each stick must cover (90)",
    )
    p.add_argument(
        "--jitter",
        type=at_least(0, "jitter", 255),
        default=4,
        metavar="N",
        help="largest spread of a resting stick (4)",
    )
    p.epilog = (
        "Instructions and questions go to stderr, answers come from stdin (one line each); "
        "step results go to stdout and the last line is 'report: PATH'. Arming asks [y/n], "
        "and a servo whose failsafe is 0 (the throttle) moves only after its own [y/n]. "
        "Whatever ends the run (the end, a failure, Ctrl-C, SIGTERM, SIGHUP) it ends with "
        "STOP, the failsafe values, and a report. Exit 0 only if every step passed."
    )
