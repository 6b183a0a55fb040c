"""`fap-console replay FILE`: the console's screens over a capture, read-only."""

from __future__ import annotations

import argparse
from pathlib import Path

from ..capture.records import shown
from ..config import ConsoleConfig
from ..replay.player import Player, span_text
from ..replay.source import CaptureSource, NotACapture
from .common import CommandFailed, Output, UsageError


def open_player(
    path: Path, config: ConsoleConfig, at: float | None, speed: float, *, background: bool = True
) -> Player:
    """The player, going to `--at` (seconds from the start) on its own thread while the
    file is indexed; CommandFailed (one line) for a bad file."""
    try:
        source = CaptureSource.open(path)
    except NotACapture as e:
        raise CommandFailed(str(e)) from None
    if source.first is None:
        raise CommandFailed(f"{shown(str(path))} holds no records yet: nothing to replay")
    player = Player(source, config, background=background)
    player.speed = speed
    if at is not None:
        span = player.end - player.start
        if at > span and player.closed:
            player.close()
            raise UsageError(
                f"--at {at:g} s is past the end of the capture ({span_text(span)} long)"
            )
        player.request_seek(player.start + at)
    return player


def run(args: argparse.Namespace, config: ConsoleConfig, out: Output) -> int:
    from ..tui.terminal_guard import refusal

    player = open_player(Path(args.file), config, args.at, args.speed or 1.0)
    refused = refusal()  # after the file: a bad file is said first, terminal or not
    if refused is not None:
        player.close()
        raise UsageError(refused)
    from ..tui.replay import ReplayApp

    port = shown(player.port.split("?", 1)[0] or Path(args.file).name, 60)
    # Asked for a moment or a speed: play from there (a plain open shows the start, paused).
    app = ReplayApp(player, port, play=args.at is not None or args.speed is not None)
    app.run()
    player.close()
    return app.return_code or 0
