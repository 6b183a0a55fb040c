"""`fap-console replay FILE`: the console's screens over a capture, read-only."""

from __future__ import annotations

import argparse
from pathlib import Path

from ..config import ConsoleConfig
from ..replay.player import Player
from ..replay.source import CaptureSource, NotACapture
from .common import CommandFailed, Output, UsageError


def open_player(path: Path, config: ConsoleConfig, at: float | None, speed: float) -> Player:
    """The player at `--at` (seconds from the start); CommandFailed (one line) for a bad file."""
    try:
        source = CaptureSource.open(path)
    except NotACapture as e:
        raise CommandFailed(str(e)) from None
    if not source.records:
        raise CommandFailed(f"{path} holds no records yet: nothing to replay")
    player = Player(source, config)
    player.speed = speed
    if at is not None:
        span = player.end - player.start
        if at > span and source.closed:
            raise UsageError(f"--at {at:g} s is past the end of the capture ({span:.1f} s long)")
        player.seek_offset(at)
    return player


def run(args: argparse.Namespace, config: ConsoleConfig, out: Output) -> int:
    from ..tui.terminal_guard import refusal

    player = open_player(Path(args.file), config, args.at, args.speed)
    refused = refusal()  # after the file: a bad file is said first, terminal or not
    if refused is not None:
        raise UsageError(refused)
    from ..tui.replay import ReplayApp

    port = player.scout.port.split("?", 1)[0] or Path(args.file).name
    app = ReplayApp(player, port)
    app.run()
    return app.return_code or 0
