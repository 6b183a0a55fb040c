"""The README's replay section stays true: its key table is the replay's, its plot is of
the sweep capture next to it, at the size `plot` draws it."""

from __future__ import annotations

import struct
from pathlib import Path

import pytest

from fap_console.cli import main
from fap_console.config import ConsoleConfig
from fap_console.replay.series import plot_data
from fap_console.replay.source import CaptureSource
from fap_console.tui.replay import markdown_table

ROOT = Path(__file__).resolve().parents[2]
README = (ROOT / "README.md").read_text(encoding="utf-8")


def test_the_replay_key_table_is_the_replays() -> None:
    assert "<!-- readme:replay-keys -->\n" + markdown_table() in README


def test_the_readme_plot_is_of_the_committed_sweep(tmp_path: Path) -> None:
    assert "(docs/sweep-plot.png)" in README
    data = plot_data(CaptureSource.open(ROOT / "docs" / "sweep-capture.jsonl"), ConsoleConfig())
    sent = data.servos[0].commanded.v
    turns = [sent[0], min(sent), max(sent), sent[-1]]
    assert turns == [128, 0, 255, 128]
    assert data.servos[0].echoed.v == sent  # every value sent was echoed
    assert not data.errors
    pytest.importorskip("matplotlib")
    out = tmp_path / "again.png"
    assert (
        main(["plot", str(ROOT / "docs" / "sweep-capture.jsonl"), "--servo", "1", "-o", str(out)])
        == 0
    )

    def size(p: Path) -> tuple[int, int]:
        return struct.unpack(">II", p.read_bytes()[16:24])

    assert size(out) == size(ROOT / "docs" / "sweep-plot.png")
