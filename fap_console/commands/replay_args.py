"""The command lines of `replay`, `plot` and `captures` (cli.py calls `add_commands`)."""

from __future__ import annotations

import argparse
from collections.abc import Callable


def _parse_at(text: str) -> float:
    # The player brings the engine and the client's core: imported only when --at is given,
    # not for every command line (plot, decode, captures start without it).
    from ..replay.player import parse_at

    return parse_at(text)


def _parse_speed(text: str) -> float:
    from ..replay.player import parse_speed

    return parse_speed(text)


def _typed(parse: Callable[[str], float]) -> Callable[[str], float]:
    def convert(text: str) -> float:
        try:
            return parse(text)
        except ValueError as e:
            raise argparse.ArgumentTypeError(str(e)) from None

    convert.__name__ = parse.__name__.removeprefix("_parse_")
    return convert


def _servo(text: str) -> int:
    if text.strip() not in ("1", "2", "3", "4"):
        raise argparse.ArgumentTypeError(f"bad servo {text!r}: give 1, 2, 3 or 4")
    return int(text)


def add_commands(command: Callable[..., argparse.ArgumentParser]) -> None:
    p = command("replay", "see a recorded session again, on the console's own screens", board=False)
    p.add_argument("file", metavar="FILE", help="capture file (JSON lines), even one being written")
    p.add_argument(
        "--at",
        type=_typed(_parse_at),
        metavar="TIME",
        help="start at TIME from the capture's start: seconds, M:SS or H:MM:SS",
    )
    p.add_argument(
        "--speed",
        type=_typed(_parse_speed),
        metavar="X",
        help="playback speed, 0.25 to 64 (1); with --at or --speed the replay plays at once",
    )
    p.epilog = (
        "Read-only: no port is opened and nothing is sent. The capture's bytes go through the "
        "console's own client logic on a virtual clock. Keys: enter play/pause, +/- speed, "
        "left/right 1 s, shift+left/right 10 s, home/end, e/E next/previous error, n/N "
        "next/previous control change, ? all keys."
    )

    p = command("plot", "plot a capture: commanded, echoed and read-back values", board=False)
    p.add_argument("file", metavar="FILE", help="capture file (JSON lines)")
    p.add_argument(
        "-o", "--output", metavar="OUT", help="OUT.png or OUT.svg (default: FILE's name .png here)"
    )
    p.add_argument(
        "--servo", type=_servo, action="append", metavar="N", help="only servo N (repeatable)"
    )
    p.add_argument("--terminal", action="store_true", help="draw it as text in the terminal")
    p.epilog = (
        "Per servo: the values sent (commanded), echoed by the board, and read back, with "
        "the control bands (AUTOPILOT / SAFETY PILOT / UNKNOWN) shaded and errors marked. "
        "Images need matplotlib: pip install 'fap-console[plot]'; --terminal needs nothing."
    )

    p = command("captures", "list recorded sessions, newest first", board=False)
    p.add_argument("dir", metavar="DIR", nargs="?", help="where to look (default: the captures)")
