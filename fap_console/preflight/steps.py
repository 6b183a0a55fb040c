"""The five steps; each fills in its StepReport (result, summary, evidence, table rows)."""

from __future__ import annotations

from typing import TYPE_CHECKING

from ..commands.honesty import is_loopback, wire_baud
from ..errors import EchoMismatch, LinkDown, RequestTimeout
from ..events import ArmChanged, FailsafeNews, Problem, Subject
from ..motors import Kind, kind_of
from ..protocol import SERVO_COUNT, ErrorCode, ErrorReply, FastReadReply, ReadIn, ReadInReply
from ..state import ErrorKind, LinkState
from . import probes
from .model import ENTER, FAIL, PASS, SKIPPED, StepReport
from .probes import AUTO, MANUAL
from .runner import countdown
from .sticks import (
    UNSEEN,
    Channel,
    Sample,
    analyse,
    at_rest_after_travel,
    first_read_late,
    noisy_note,
)

if TYPE_CHECKING:
    from .runner import Preflight

ROUND_TRIPS = 10
PROTOCOL_CHECKS = (
    ("bad checksum", bytes([0x04, 0x00, 0x55]), ErrorCode.CHECKSUM),
    ("unknown command", bytes([0x07, 0x00, 0xAA]), ErrorCode.GENERAL),
    ("bad read index", bytes([0x04, 0x04, 0xAA]), ErrorCode.GENERAL),
)
"""Requests no board acts on (no servo moves): each must get its error frame."""
ECHO_WAIT = 1.0
POSITIONS = (("low", 0), ("centre", 128), ("high", 255))


RTT_DEFINITION = "request written to reply read, timed by the client (the status line's RTT)"


def _ms(seconds: float) -> float:
    return round(seconds * 1000, 2)


def _rtt_text(times: list[float]) -> str:
    mean = sum(times) / len(times)
    return f"mean {_ms(mean)} ms (min {_ms(min(times))}, max {_ms(max(times))}, {len(times)} reads)"


def link(run: Preflight, step: StepReport) -> None:
    # A board that resets when the port opens: the client waits for its first answer.
    # (A port still opening is no answer either: CONNECTING read as a failed link.)
    snap = run.client.wait_for(
        lambda s: s.link not in (LinkState.WAITING, LinkState.CONNECTING),
        run.config.boot_wait + ECHO_WAIT,
    )
    # NO RESPONSE (it never answered): the reads below time out and say so, with the hint.
    if snap.link not in (LinkState.CONNECTED, LinkState.NO_RESPONSE):
        step.result, step.summary = FAIL, f"link {snap.link}: {snap.link_detail}"
        return
    if is_loopback(run.client):
        step.result, step.summary = FAIL, "the port sends back what it is sent: a loopback"
        return
    times = []
    for _ in range(ROUND_TRIPS):
        run.person.check()
        reply = run.client.request(ReadIn(0), timeout=probes.REQUEST_TIMEOUT)
        if not isinstance(reply, ReadInReply):
            step.result, step.summary = FAIL, f"a read was answered {reply!r}"
            return
        # The client's own figure, as the status line's RTT shows it: from the request's
        # bytes written to its reply's read. Timing the call here would add the hops
        # between this thread and the link thread, and read as a slow board.
        rtt = run.client.snapshot().rtt.last
        if rtt is not None:
            times.append(rtt)
    if not times:
        step.result, step.summary = FAIL, "the client measured no round trip"
        return
    baud, _how = wire_baud(snap.port, run.config)
    wire = 6 * 10 / baud if baud else None  # 3 bytes each way, 10 bits a byte
    mean = sum(times) / len(times)
    step.evidence["rtt_ms"] = {
        "min": _ms(min(times)),
        "mean": _ms(mean),
        "max": _ms(max(times)),
        "count": len(times),
        "definition": RTT_DEFINITION,
    }
    step.evidence["wire_ms"] = _ms(wire) if wire else None
    step.table.append(("round trip (0x04), as the status line's RTT", _rtt_text(times)))
    if wire:
        rest = (
            f"; the other {_ms(mean - wire)} ms are the board's and the port's"
            if mean > wire
            else ""
        )
        step.table.append(("wire time at the baud", f"{_ms(wire)} ms{rest}"))
    checks = {}
    fast = run.client.request_raw(bytes([0x06, 0, 0, 0, 0xAA]), timeout=probes.REQUEST_TIMEOUT)
    checks["fast read"] = isinstance(fast, FastReadReply)
    for name, data, code in PROTOCOL_CHECKS:
        try:
            reply = run.client.request_raw(data, timeout=probes.REQUEST_TIMEOUT, expect={code})
        except (RequestTimeout, EchoMismatch):
            reply = None
        checks[name] = reply == ErrorReply(code)
    step.evidence["protocol"] = checks
    for name, ok in checks.items():
        step.table.append((name, "as the spec says" if ok else "WRONG answer"))
    failed = [n for n, ok in checks.items() if not ok]
    if failed:
        step.result, step.summary = FAIL, "protocol self-check failed: " + ", ".join(failed)
    else:
        step.result = PASS
        step.summary = f"board answers, round trip {mean * 1000:.1f} ms, {len(checks)} checks pass"


def switch(run: Preflight, step: StepReport) -> None:
    if not run.ensure_auto(step):
        return
    step.evidence["held"] = list(run.hands.held)
    if not run.wait_for_mode(
        MANUAL, "Flip the safety pilot's switch to MANUAL now", step, "to_manual"
    ):
        step.result = FAIL
        step.summary = f"no takeover within {run.limits.timeout:g} s: commands still echoed"
        step.table.append(("takeover", step.summary))
        return
    refused = run.hands.refusals()
    step.evidence["refused"] = f"{refused}/{SERVO_COUNT}"
    took = step.evidence["to_manual"]
    step.table.append(("takeover seen after the prompt", f"{took['prompt_to_detected_ms']} ms"))
    step.table.append(("first evidence", f"{took['first_evidence']}"))
    step.table.append(("servo commands refused", f"{refused}/{SERVO_COUNT}"))
    if not run.wait_for_mode(AUTO, "Now switch to AUTO again", step, "to_auto"):
        step.result = FAIL
        step.summary = f"control did not come back within {run.limits.timeout:g} s of AUTO"
        return
    echoed = sum(run.hands.probe(n) == AUTO for n in range(1, SERVO_COUNT + 1))
    step.evidence["echoed"] = f"{echoed}/{SERVO_COUNT}"
    back = step.evidence["to_auto"]["prompt_to_detected_ms"]
    step.table.append(("back to AUTO after the prompt", f"{back} ms"))
    step.table.append(("servo commands echoed again", f"{echoed}/{SERVO_COUNT}"))
    ok = refused == SERVO_COUNT and echoed == SERVO_COUNT
    step.result = PASS if ok else FAIL
    step.summary = (
        f"takeover seen {took['prompt_to_detected_ms']:.0f} ms after the prompt, "
        f"{refused}/{SERVO_COUNT} refused; AUTO again after {back:.0f} ms, "
        f"{echoed}/{SERVO_COUNT} echoed"
    )


HAND_RESTS = {"motor": 0, "centring": 128}
"""Where a hand lets each kind of stick go: a throttle closed, a sprung stick at its centre."""


def stick_prompt(n: int, name: str, kind: Kind) -> str:
    if kind == "motor":
        return (
            f"Move stick {n} ({name}) through its full travel and back, then leave it at its "
            "low end (closed)"
        )
    return f"Move stick {n} ({name}) through its full travel and back, then let it go"


STALLED_RETRIES = 2
"""How often a stick whose movement a stall in the reads hid is asked for again."""


def _read_stick(run: Preflight, n: int, name: str) -> tuple[list[Sample], bool]:
    """Read the sticks until stick `n` rests after travelling (True) or the wait ends."""
    samples: list[Sample] = []
    deadline = run.clock() + run.limits.timeout
    while run.clock() < deadline:
        sent = run.clock()
        values = run.hands.read_all()
        samples.append(Sample(sent, run.clock(), values))
        seen = [s.values[n - 1] for s in samples]
        run.person.show(
            f"stick {n} ({name}): now {seen[-1]}, min {min(seen)}, max {max(seen)}"
            f" · {countdown(deadline - run.clock())}"
        )
        if at_rest_after_travel(samples):
            return samples, True
    return samples, False


def sticks(run: Preflight, step: StepReport) -> None:
    auto = run.hands.learn_held() == AUTO
    if auto and not run.wait_for_mode(
        MANUAL, "Flip the safety pilot's switch to MANUAL now, for the sticks", step, "to_manual"
    ):
        step.result = FAIL
        step.summary = f"no takeover within {run.limits.timeout:g} s: the sticks cannot be read"
        return
    channels = []
    for n in range(1, SERVO_COUNT + 1):
        servo = run.config.servos[n - 1]
        name, kind = servo.name, kind_of(servo.name, servo.failsafe)
        prompt = stick_prompt(n, name, kind)
        for attempt in range(1 + STALLED_RETRIES):
            run.person.tell(prompt, f"stick {n} sweep {HAND_RESTS[kind]}")
            prompted = run.clock()  # shown now: the person cannot have moved it before
            samples, rested = _read_stick(run, n, name)
            seen = analyse(n, name, samples, run.limits, kind=kind, rested=rested, since=prompted)
            if seen.missed and attempt < STALLED_RETRIES:
                # A stall in the reads (a loaded machine), or a movement begun before the
                # first read, hid part of it: judged on what was seen, a good stick would
                # fail, so the person moves it again.
                if seen.moved is None:
                    why = "the reads stalled while it may have moved"
                elif first_read_late(samples, prompted):
                    why = "the first read came late (which way it went first went unseen)"
                elif seen.unseen <= UNSEEN:
                    why = "it was moving before the first read (its ends went unseen)"
                else:
                    why = (
                        f"the reads stalled {seen.unseen:.1f} s while it moved "
                        "(its ends went unseen)"
                    )
                prompt = f"{stick_prompt(n, name, kind)}, once more: {why}"
                continue
            said = run.person.ask(
                f"Did stick {n} ({name}) go to its high end first (right / up / open)? "
                "Enter if unsure [y/n]",
                "yn" + ENTER,
            )
            channel = analyse(
                n,
                name,
                samples,
                run.limits,
                kind=kind,
                said_high_first={"y": True, "n": False}.get(said),
                rested=rested,
                since=prompted,
            )
            break
        channels.append(channel)
        found = "; ".join(channel.problems) or "ok"
        if (note := noisy_note(channel)) is not None:
            found += f"; {note}"
        step.table.append(
            (
                f"stick {n} ({name})",
                f"min {channel.min}, centre {channel.centre}, max {channel.max}, "
                f"jitter {channel.jitter}: {found}",
            )
        )
    step.evidence["channels"] = [c.as_json() for c in channels]
    run.report.suggested_config = suggested_config(run.report.port, channels)
    back = True
    if auto:
        back = run.wait_for_mode(AUTO, "Sticks done: switch to AUTO again", step, "to_auto")
    bad = [c for c in channels if not c.passed]
    step.result = PASS if not bad and back else FAIL
    if bad:
        step.summary = "; ".join(f"stick {c.servo}: {c.problems[0]}" for c in bad)
    elif not back:
        step.summary = "the switch did not give control back (AUTO not seen)"
    else:
        step.summary = "four sticks: " + ", ".join(f"{c.min}-{c.centre}-{c.max}" for c in channels)


def suggested_config(port: str, channels: list[Channel]) -> str:
    """The config block of the measured rests (report.md's end), for the `--config` file."""
    lines = [
        f"# Measured by fap-console preflight on {port}: the safety pilot's sticks.",
        "# failsafe = where each sprung stick rests (its trim); a motor's is 0 (motor off);",
        "# min/max are the stick's travel.",
    ]
    for c in channels:
        lines.append(f"[servo.{c.servo}]")
        found = f"{c.name}: stick {c.min}-{c.max}, jitter {c.jitter}"
        if c.kind == "motor":
            # Whatever its stick reads, a motor fails safe off, and a failsafe of 0 keeps
            # the console's guards on it (--yes, [y/n], the LOCK).
            lines.append(f"failsafe = 0  # {found}; a motor: its low end, motor off")
            if not c.passed:
                lines.append("# its stick FAILED the check: fix it before you fly")
        elif c.passed:
            lines.append(f"failsafe = {c.centre}  # {found}")
        else:  # a rest measured on a faulty stick is no trim to fly with
            lines.append(f"# failsafe = {c.centre}  # {found}: FAILED, fix it first")
        if c.reversed:
            lines.append("# reversed: swap this servo's low and high angles")
    return "\n".join(lines) + "\n"


def servos(run: Preflight, step: StepReport) -> None:
    if not run.ensure_auto(step):
        return
    moves = ", ".join(f"{s.name} {s.failsafe}" for s in run.config.servos)
    question = (
        f"Arm? The servos go to their failsafe values first ({moves}), then each runs "
        "low, centre, high and back [y/n]"
    )
    if not run.rearm and run.person.ask(question, "yn") != "y":
        step.result, step.summary = SKIPPED, "not armed: the person said no"
        return
    cursor, _ = run.client.events_since(0)
    run.client.arm()
    step.evidence["arming"] = _arming_outcome(run, cursor)
    results = []
    for n in range(1, SERVO_COUNT + 1):
        results.append(_one_servo(run, step, n))
    step.evidence["servos"] = results
    ran = [r for r in results if r["result"] != SKIPPED]
    failed = [r for r in ran if r["result"] == FAIL]
    if not ran:
        step.result, step.summary = SKIPPED, "every servo skipped"
    elif failed:
        step.result = FAIL
        step.summary = "; ".join(f"servo {r['servo']} ({r['name']}): {r['why']}" for r in failed)
    else:
        step.result = PASS
        step.summary = f"{len(ran)} servos echoed and confirmed by the person"


def _arming_outcome(run: Preflight, cursor: int) -> str:
    deadline = run.clock() + 2.0
    while run.clock() < deadline:
        cursor, events = run.client.events_since(cursor)
        for e in events:
            if (
                isinstance(e, ArmChanged)
                and e.failsafe is FailsafeNews.OUTCOME
                and e.round is Subject.ARMING
            ):
                return e.reason
        run.person.check()
        run.sleep(0.01)
    return "arming: no answer about the failsafe within 2 s"


def _one_servo(run: Preflight, step: StepReport, n: int) -> dict:
    servo = run.config.servos[n - 1]
    out: dict = {"servo": n, "name": servo.name, "positions": [], "result": SKIPPED, "why": ""}
    what = "has failsafe 0 (a motor or a release?)"
    if servo.failsafe:
        what = f"is a motor by its name (failsafe {servo.failsafe}: should be 0)"
    if kind_of(servo.name, servo.failsafe) == "motor" and (
        run.person.ask(
            f"Servo {n} ({servo.name}) {what}: run it low, centre, high and back? [y/n]",
            "yn",
        )
        != "y"
    ):
        out["why"] = "not confirmed (failsafe 0)"
        step.table.append((f"servo {n} ({servo.name})", "SKIPPED: not confirmed"))
        return out
    for where, value in (*POSITIONS, ("back", servo.failsafe)):
        echoed, why = _move(run, n, value)
        out["positions"].append({"at": where, "value": value, "echoed": echoed})
        if not echoed:
            out["result"], out["why"] = FAIL, f"{where} ({value}) not echoed: {why}"
            run.client.set_servo(n, servo.failsafe)
            step.table.append((f"servo {n} ({servo.name})", f"FAIL: {out['why']}"))
            return out
        _hold(run)
    answer = run.person.ask(
        f"Did servo {n} ({servo.name}) move freely, low, centre, high and back, the right way? "
        "r if reversed [y/n]",
        "ynr",
    )
    out["person"] = {
        "y": "moved freely, right way",
        "r": "reversed",
        "n": "did not move freely or the right way",
    }.get(answer, "no answer")
    if answer == "y":
        out["result"] = PASS
    else:
        out["result"], out["why"] = FAIL, f"the person says: {out['person']}"
    step.table.append(
        (f"servo {n} ({servo.name})", f"{out['result']}: echoes verified, {out['person']}")
    )
    return out


def _move(run: Preflight, n: int, value: int) -> tuple[bool, str]:
    cursor, _ = run.client.events_since(0)
    run.person.check()
    if not run.client.set_servo(n, value):
        return False, "refused by the console (disarmed)"
    try:
        run.client.wait_for(lambda s: s.servos[n - 1].acknowledged == value, ECHO_WAIT)
        return True, ""
    except (RequestTimeout, LinkDown):
        _, events = run.client.events_since(cursor)
        kinds = (ErrorKind.ECHO_MISMATCH, ErrorKind.SAFETY_PILOT, ErrorKind.TIMEOUT)
        said = [e.message for e in events if isinstance(e, Problem) and e.kind in kinds]
        return False, said[0] if said else f"no echo within {ECHO_WAIT:g} s"


def _hold(run: Preflight) -> None:
    end = run.clock() + run.limits.hold
    while run.clock() < end:
        run.person.check()
        run.sleep(min(0.05, max(0.0, end - run.clock())))


def failsafe(run: Preflight, step: StepReport) -> None:
    stopped = run.stop_outcome()
    line = stopped.line
    run.report.failsafe = line
    values = run.hands.read_all()
    want = list(run.config.failsafe)
    step.evidence["stop"] = line
    step.evidence["readback"] = list(values)
    step.evidence["failsafe"] = want
    for n, (got, expected) in enumerate(zip(values, want, strict=True), start=1):
        name = run.config.servos[n - 1].name
        verdict = "ok" if got == expected else "WRONG"
        step.table.append(
            (f"servo {n} ({name})", f"read back {got}, failsafe {expected}: {verdict}")
        )
    if list(values) == want and stopped.confirmed:
        step.result, step.summary = PASS, f"{line}; read back {','.join(map(str, values))}"
    else:
        step.result, step.summary = FAIL, f"{line}; read back {list(values)}, failsafe {want}"
    if stopped.refused:
        step.summary += " (the safety pilot has control: switch to AUTO)"
