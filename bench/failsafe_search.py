"""The stateful search for holes in the failsafe, at length: 10,000 runs by default.

Run: python bench/failsafe_search.py [--runs N] [--steps N] [--seed N]
     (10,000 runs of up to 30 steps: about 20-40 min on a busy 2-core machine)

The machine is tests/client/failsafe_machine.py's FailsafeSearch (its rules and
invariants are in that module's docstring): the suite runs a few dozen examples of
it, this runs many more, then prints what the search covered: every rule and how
often it fired, every state reached (arm / link / control / debt / the board's
mode), and the virtual time it ran. Exit 0 when nothing was found; otherwise the
shrunk failing sequence is printed by hypothesis and the exit code is 1.
"""

from __future__ import annotations

import argparse
import sys
import time
import traceback
from pathlib import Path

from report import emit, table

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "client"))

from failsafe_machine import COVERAGE, FailsafeSearch  # noqa: E402
from hypothesis import HealthCheck, settings  # noqa: E402
from hypothesis.stateful import run_state_machine_as_test  # noqa: E402


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--runs", type=int, default=10_000)
    p.add_argument("--steps", type=int, default=30)
    p.add_argument("--seed", type=int, default=None)
    args = p.parse_args()
    runs = {"n": 0, "virtual": 0.0}
    original_teardown = FailsafeSearch.teardown

    def counted_teardown(self: FailsafeSearch) -> None:
        runs["n"] += 1
        runs["virtual"] += self.line.t
        original_teardown(self)

    FailsafeSearch.teardown = counted_teardown  # type: ignore[method-assign]
    chosen = settings(
        max_examples=args.runs,
        stateful_step_count=args.steps,
        deadline=None,
        database=None,  # every run a fresh search, not a replay of the last failures
        derandomize=args.seed is not None,
        suppress_health_check=list(HealthCheck),
    )
    t0 = time.monotonic()
    found: BaseException | None = None
    try:
        run_state_machine_as_test(FailsafeSearch, settings=chosen)
    except BaseException as e:  # the shrunk case is printed above by hypothesis
        found = e
    took = time.monotonic() - t0
    rules = sorted((k[5:], v) for k, v in COVERAGE.items() if k.startswith("rule "))
    states = sorted(
        ((k[6:], v) for k, v in COVERAGE.items() if k.startswith("state ")), key=lambda kv: -kv[1]
    )
    print(f"runs: {runs['n']} (asked {args.runs}), {args.steps} steps at most each")
    print(f"virtual time: {runs['virtual']:.0f} s; wall time: {took:.0f} s")
    print()
    table("rules fired", ["rule", "times"], rules)
    print()
    table(
        f"states reached (arm/link/control/debt/board mode): {len(states)}",
        ["state", "steps"],
        states,
    )
    print()
    if found is not None:
        # The shrunk steps are in the exception's notes (hypothesis adds them there).
        print("".join(traceback.format_exception(found)))
        first = str(found).splitlines()[0] if str(found) else ""
        print(f"FOUND: {type(found).__name__}: {first}")
    else:
        print("found nothing: every invariant held after every step")
    emit(
        "failsafe_search",
        {"runs": runs["n"], "virtual_s": runs["virtual"], "states": len(states)},
        **{"pass": found is None and runs["n"] >= args.runs, "rules": dict(rules)},
    )
    return 0 if found is None else 1


if __name__ == "__main__":
    sys.exit(main())
