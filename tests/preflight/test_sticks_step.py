"""The sticks step on virtual time: a board whose sticks sweep on a clock the test moves, and a
person whose reads stall where the test says (a loaded machine, made exact)."""

from __future__ import annotations

import re
import threading
from collections.abc import Callable

import emulator
from fap_console.client import BoardClient
from fap_console.config import ConsoleConfig
from fap_console.preflight.model import Report, StepReport
from fap_console.preflight.runner import Preflight

READ = 0.02
"""Virtual seconds each read of the sticks takes (9600 baud)."""


class VirtualClock:
    def __init__(self) -> None:
        self.t = 1000.0
        self._lock = threading.Lock()

    def __call__(self) -> float:
        with self._lock:
            return self.t

    def advance(self, seconds: float) -> None:
        with self._lock:
            self.t += seconds


class Bench:
    """The person at the bench: flips the switch and sweeps each stick asked for; between
    two reads, `stall(stick, attempt, seconds_into_the_sweep)` says how long the machine
    stops (0: a read's time)."""

    def __init__(
        self, board: emulator.Board, clock: VirtualClock, stall: Callable[[int, int, float], float]
    ) -> None:
        self.board, self.clock, self.stall = board, clock, stall
        self.prompts: list[str] = []
        self.swept: tuple[int, int, float] | None = None
        self.attempts: dict[int, int] = {}
        self.stalled: set[tuple[int, int]] = set()

    def tell(self, text: str, cue: str = "") -> None:
        self.prompts.append(text)
        if "switch to MANUAL" in text:
            self.board.set_mode("manual")
        elif "switch to AUTO" in text:
            self.board.set_mode("auto")
        elif m := re.match(r"Move stick (\d)", text):
            n = int(m.group(1))
            self.attempts[n] = self.attempts.get(n, 0) + 1
            self.swept = (n, self.attempts[n], self.clock())
            self.board.sweep_stick(n)

    def ask(self, text: str, keys: str) -> str:
        self.prompts.append(text)
        if "Repeat" in text:
            return "n"  # the step's own verdict is the one under test
        return "y"  # the emulator's sweep goes up first

    def show(self, text: str) -> None:
        self.clock.advance(READ)
        if self.swept is not None:
            n, attempt, start = self.swept
            stall = self.stall(n, attempt, self.clock() - start)
            if stall and (n, attempt) not in self.stalled:
                self.stalled.add((n, attempt))
                self.clock.advance(stall)

    def begin(self, name: str) -> None:
        pass

    def done(self, step: StepReport) -> None:
        pass

    def check(self) -> None:
        pass


def run_sticks(board_name: str, stall: Callable[[int, int, float], float]) -> tuple[Report, Bench]:
    clock = VirtualClock()
    board = emulator.get_board(board_name, clock=clock)
    with BoardClient(
        f"fapemu://{board_name}?baud=0&turnaround=0&rc=128,128,0,128",
        ConsoleConfig(),
        polling=False,
    ) as client:
        client.start()
        person = Bench(board, clock, stall)
        report = Preflight(
            client, client.config, person, steps=["sticks"], clock=clock, sleep=clock.advance
        ).run()
    return report, person


def over_the_bottom(stick: int, attempts: set[int]) -> Callable[[int, int, float], float]:
    """0.9 s of no reads from 1.3 s into the sweep of `stick` (on its way down, at 95) to
    2.2 s (on its way up, at 64): the hold at 0 goes unseen, in each of `attempts`."""
    return lambda n, attempt, t: 0.9 if n == stick and attempt in attempts and t >= 1.3 else 0.0


def test_a_stall_that_hid_a_sticks_travel_asks_for_it_once_more(board_name: str) -> None:
    report, person = run_sticks(board_name, over_the_bottom(2, {1}))
    step = report.step("sticks")
    assert step is not None and step.result == "PASS", step
    again = [p for p in person.prompts if p.startswith("Move stick 2")]
    assert again == [
        "Move stick 2 (elevator) through its full travel and back, then let it go",
        "Move stick 2 (elevator) through its full travel and back, then let it go, once more: "
        "the reads stalled 0.9 s while it moved (its ends went unseen)",
    ]
    # Asked which way it went only once it was seen: the person answers about one movement.
    assert sum(p.startswith("Did stick 2") for p in person.prompts) == 1
    elevator = step.evidence["channels"][1]
    assert (elevator["min"], elevator["centre"], elevator["max"]) == (0, 128, 255)
    assert elevator["unseen_s"] < 0.25 and elevator["first"] == "high"
    assert person.attempts == {1: 1, 2: 2, 3: 1, 4: 1}


def test_a_stick_never_seen_whole_fails_and_says_the_reads_stalled(board_name: str) -> None:
    report, person = run_sticks(board_name, over_the_bottom(2, {1, 2, 3}))
    step = report.step("sticks")
    assert step is not None and step.result == "FAIL"
    assert person.attempts[2] == 3  # asked twice more, then judged on what was seen
    assert step.summary.startswith("stick 2: travel ")
    assert step.summary.endswith(
        "but the reads stalled 0.9 s while it was read: its ends may have gone unseen"
    )
    assert [c["result"] for c in step.evidence["channels"]] == ["PASS", "FAIL", "PASS", "PASS"]
