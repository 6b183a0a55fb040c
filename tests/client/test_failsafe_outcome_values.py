"""A failsafe round's outcome line comes with its outcome as values (`ArmChanged.confirmed`,
`.refused`), which the capture's arm note keeps and a replay gives back: the pre-flight's
failsafe step decides on them, never on the line's words (issue 17)."""

from __future__ import annotations

from pathlib import Path

from benches import QUIET
from virtual import VirtualBench

from emulator import BoardConfig, Mode
from fap_console.capture.records import encode_record, parse_record
from fap_console.client.notes import note_of
from fap_console.config import ConsoleConfig
from fap_console.events import ArmChanged, FailsafeNews
from fap_console.replay.player import Player
from fap_console.replay.source import CaptureSource

T0 = 1797402920.0


def outcomes(events: list) -> list[tuple[str, bool | None, tuple[int, ...]]]:
    return [
        (e.reason, e.confirmed, e.refused)
        for e in events
        if isinstance(e, ArmChanged) and e.failsafe is FailsafeNews.OUTCOME
    ]


def test_a_confirmed_round_says_so_as_a_value_and_a_lost_one_too() -> None:
    v = VirtualBench(QUIET)
    v.core.arm_now(0.0, 0.0)
    v.run(0.5)
    assert outcomes(v.events) == [("arming: failsafe confirmed by the board", True, ())]
    v.model.injector.set("drop", 1)  # fault drop all
    v.core.stop(v.t, v.t)
    v.run(1.5)
    line, confirmed, refused = outcomes(v.events)[1]
    assert line.startswith("STOP: failsafe NOT confirmed") and (confirmed, refused) == (False, ())
    others = [
        e for e in v.events if isinstance(e, ArmChanged) and e.failsafe is not FailsafeNews.OUTCOME
    ]
    assert others and all(e.confirmed is None and e.refused == () for e in others)


def test_a_round_the_safety_pilot_refused_names_the_servos() -> None:
    v = VirtualBench(QUIET, BoardConfig(mode=Mode.MANUAL, rc=(11, 22, 33, 44), rc_given=True))
    v.core.arm_now(0.0, 0.0)
    v.run(0.5)
    [(line, confirmed, refused)] = outcomes(v.events)
    assert "refused by the safety pilot" in line
    assert (confirmed, refused) == (False, (0, 1, 2, 3))


def test_the_arm_note_keeps_the_outcome_and_a_replay_gives_it_back(tmp_path: Path) -> None:
    v = VirtualBench(QUIET, BoardConfig(mode=Mode.MANUAL, rc=(11, 22, 33, 44), rc_given=True))
    v.core.arm_now(0.0, 0.0)
    v.run(0.5)
    [outcome] = [
        e for e in v.events if isinstance(e, ArmChanged) and e.failsafe is FailsafeNews.OUTCOME
    ]
    note = note_of(outcome, "fapemu://x", 9600)
    assert note is not None
    line = encode_record(T0, "rx", b"", **note)
    assert (parse_record(line, 1).extra["refused"]) == [1, 2, 3, 4]  # servo numbers, as said
    old = {k: v for k, v in note.items() if k not in ("confirmed", "refused")}
    for extra, values in [(note, (False, (0, 1, 2, 3))), (old, (None, ()))]:
        path = tmp_path / "arm.jsonl"
        path.write_text(encode_record(T0, "rx", b"", **extra) + "\n")
        player = Player(CaptureSource.open(path), ConsoleConfig())
        player.seek(player.end)
        [replayed] = [e for e in player.engine.history.events() if isinstance(e, ArmChanged)]
        assert (replayed.confirmed, replayed.refused) == values
        assert replayed.reason == outcome.reason
