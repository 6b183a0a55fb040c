"""A capture's link note says why the link went down as a value (`loss`), and a reader decides
on that value, not on the note's words; a capture written before notes had `loss` (its
detail "closed" the only sign of the console's own close) still reads and replays the same."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st

from fap_console.capture.records import Tally, encode_record, link_loss, parse_record
from fap_console.client.notes import note_of
from fap_console.config import ConsoleConfig
from fap_console.errors import LossKind
from fap_console.events import LinkChanged, Traffic
from fap_console.replay.player import Player
from fap_console.replay.source import CaptureSource
from fap_console.state import ErrorKind, LinkState, Snapshot

OLD = Path(__file__).with_name("data") / "bench.jsonl"
"""A capture from before link notes had `loss`: it ends `"state": "DISCONNECTED",
"detail": "closed"`."""


@given(
    st.sampled_from(LossKind),
    st.sampled_from(["closed", "board disconnected: /dev/ttyUSB0 (EIO)", ""]) | st.text(),
)
def test_a_written_link_note_reads_back_as_its_loss_whatever_its_words(
    loss: LossKind, detail: str
) -> None:
    note = note_of(LinkChanged(1.0, LinkState.DISCONNECTED, detail, loss), "fapemu://x", 9600)
    assert note is not None
    record = parse_record(encode_record(1.0, "rx", b"", **note), 1)
    assert link_loss(record.extra) is loss
    assert record.extra["detail"] == detail  # the words stay, to show


def test_a_link_note_from_before_loss_was_written_says_it_by_its_detail() -> None:
    old = {"note": "link", "state": "DISCONNECTED", "port": "fapemu://x", "baud": 9600}
    assert link_loss({**old, "detail": "closed"}) is LossKind.CLOSED
    assert link_loss({**old, "detail": "board disconnected: fapemu://x"}) is LossKind.LOST
    assert link_loss({**old, "detail": "closed", "loss": "lost"}) is LossKind.LOST  # the value wins
    assert link_loss({**old, "loss": "a kind from a newer console"}) is LossKind.LOST
    assert link_loss({**old, "loss": 3}) is LossKind.LOST
    assert link_loss({"note": "link", "state": "CONNECTED", "detail": "closed"}) is None
    assert [link_loss(json.loads(line)) for line in OLD.read_text().splitlines()].count(
        LossKind.CLOSED
    ) == 1


@pytest.mark.parametrize(
    ("extra", "losses"),
    [({"detail": "closed"}, 0), ({"detail": "lost it"}, 1),
     ({"detail": "closed", "loss": "lost"}, 1), ({"detail": "", "loss": "closed"}, 0),
     ({"detail": "", "loss": "open failed"}, 1)],
)  # fmt: skip
def test_the_closing_summary_counts_a_loss_by_its_value(extra: dict[str, str], losses: int) -> None:
    tally = Tally()
    tally.add(1.0, b"", {"note": "link", "state": "DISCONNECTED", **extra}, 10)
    assert tally.summary(None)["link_losses"] == losses


def with_loss(tmp_path: Path, loss: str, detail: str | None = None) -> Path:
    """`OLD` as a console that writes `loss` writes it, its closing note saying `loss`."""
    lines = []
    for line in OLD.read_text().splitlines():
        record = json.loads(line)
        if record.get("note") == "link" and record.get("state") == "DISCONNECTED":
            record["loss"] = loss
            if detail is not None:
                record["detail"] = detail
        lines.append(json.dumps(record))
    path = tmp_path / f"{loss}.jsonl"
    path.write_text("\n".join(lines) + "\n")
    return path


def replayed(path: Path) -> tuple[Snapshot, list[tuple[str, dict[str, object]]]]:
    player = Player(CaptureSource.open(path), ConsoleConfig())
    player.seek(player.end)
    events = [e for e in player.engine.history.events() if not isinstance(e, Traffic)]
    return player.snapshot(), [(type(e).__name__, {**vars(e), "t": None}) for e in events]


def test_an_old_capture_replays_as_the_same_capture_with_loss_written(tmp_path: Path) -> None:
    old_snap, old_events = replayed(OLD)
    new_snap, new_events = replayed(with_loss(tmp_path, "closed"))
    assert dataclasses.replace(new_snap, capture_path=old_snap.capture_path) == old_snap
    assert new_events == old_events
    assert ErrorKind.DISCONNECT not in old_snap.counters.errors


def test_the_replay_decides_on_the_loss_not_the_words(tmp_path: Path) -> None:
    # The same words, "closed", but the note says the link was lost: a lost link it is.
    snap, events = replayed(with_loss(tmp_path, "lost", detail="closed"))
    assert snap.counters.errors.get(ErrorKind.DISCONNECT) == 1
    losses = [e for _, e in events if e.get("kind") is ErrorKind.DISCONNECT]
    assert [e["loss"] for e in losses] == [LossKind.LOST]
    # And the console's own close with other words is still no loss.
    snap, _ = replayed(with_loss(tmp_path, "closed", detail="port closed by the console"))
    assert ErrorKind.DISCONNECT not in snap.counters.errors
