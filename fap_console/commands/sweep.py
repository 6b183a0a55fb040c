"""`fap-console sweep`: the servo bench test, failsafe -> 0 -> 255 -> 0 -> failsafe, verified."""

from __future__ import annotations

import argparse
import contextlib
import textwrap
import time
from collections import Counter, deque
from collections.abc import Callable
from concurrent.futures import Future
from dataclasses import dataclass, replace
from typing import Any

from .. import signals
from ..client import latency
from ..config import ConsoleConfig
from ..errors import CorruptReply, EchoMismatch, FapError, LinkDown, NotSent, RequestTimeout
from ..protocol import ErrorCode, ErrorReply, Reply, SetServo, echo_of
from ..state import ErrorKind
from .common import (
    CommandFailed,
    Output,
    confirm_full_travel,
    latency_note,
    open_client,
    resolve_port,
)
from .describe import mismatch_text, reply_word, servo_name, value_text
from .honesty import is_loopback, loopback_message, too_fast, wire_baud, wire_limit
from .window import AutoWindow

LOOKAHEAD = 2
"""Frames queued in the client beyond a fixed window: enough that it never waits for us."""

_round_trip_clock = time.perf_counter
"""The window's own clock, apart from the run's stopwatch (`time.perf_counter`)."""

FRAME_BYTES = 3
"""Every frame of a sweep is a 0x00-0x03 servo command: 3 bytes."""

MAX_TIMEOUTS_IN_A_ROW = 5
"""Frames in a row with no valid answer (timeouts, replies with bad checksums) that end
the sweep."""
_UNANSWERED = (str(ErrorKind.TIMEOUT), str(ErrorKind.CORRUPT_REPLY))
"""A board silent for this many frames is gone: stop instead of timing out every frame."""


def _ramp(start: int, end: int, step: int) -> list[int]:
    """start -> end in steps of `step`, both ends included; down is up reversed (same values)."""
    if end < start:
        return _ramp(end, start, step)[::-1]
    return [*range(start, end, step), end]


def sweep_values(failsafe: int, step: int, repeat: int) -> list[int]:
    """The bench test's path: failsafe -> 0, (0 -> 255 -> 0) `repeat` times, 0 -> failsafe.

    Steps of `step`, every turning point included, never the same value twice
    in a row (so a throttle, failsafe 0, sweeps exactly 0 -> 255 -> 0).
    """
    path = _ramp(failsafe, 0, step)
    for _ in range(repeat):
        path += _ramp(0, 255, step) + _ramp(255, 0, step)
    path += _ramp(0, failsafe, step)
    return [v for i, v in enumerate(path) if i == 0 or v != path[i - 1]]


def path_text(failsafe: int, repeat: int) -> str:
    """The path in words: "128 (failsafe) -> 0 -> 255 -> 0 -> 128 (failsafe)"."""
    core = "0 -> 255 -> 0" + (f" (x{repeat})" if repeat > 1 else "")
    if failsafe == 0:
        return f"{core}, from and back to its failsafe 0"
    return f"{failsafe} (failsafe) -> {core} -> {failsafe} (failsafe)"


class Tally:
    """What happened to each frame of the sweep."""

    def __init__(self, out: Output) -> None:
        self.out = out
        self.verified = 0
        self.failures: Counter[str] = Counter()
        self.timeouts_in_a_row = 0
        """Frames in a row with no valid answer (a timeout or a reply with a bad checksum)."""
        self.unanswered: Counter[str] = Counter()
        """Those frames by kind, for the line that stops the sweep."""
        self.judged = 0
        self.not_sent = 0
        """Frames withdrawn, never sent, when the sweep stopped early."""
        self.latency: str | None = None
        """The client's line about round trips far over the wire's, if it said one."""

    def after_stop(self, rest: list[tuple[SetServo, Reply | BaseException]]) -> None:
        """The frames queued when the sweep stopped: those that had gone out are
        judged (never raising again), those withdrawn are counted as never sent."""
        self.not_sent = 0
        for frame, outcome in rest:
            if isinstance(outcome, NotSent):
                self.not_sent += 1
                continue
            with contextlib.suppress(CommandFailed, FapError):
                self.judge(frame, outcome)

    def judge(self, frame: SetServo, outcome: Reply | BaseException) -> None:
        self.judged += 1
        why: str | None = None
        # The failure's word is the client's ErrorKind for it, so "failed" and "errors"
        # in the summary name the same thing the same way.
        if isinstance(outcome, CorruptReply):
            why = str(ErrorKind.CORRUPT_REPLY)
        elif isinstance(outcome, RequestTimeout):
            why = str(ErrorKind.TIMEOUT)
        elif isinstance(outcome, EchoMismatch):
            why = "echo mismatch"
        elif isinstance(outcome, BaseException):
            raise outcome
        elif isinstance(outcome, ErrorReply):
            why = outcome.label
        elif outcome != echo_of(frame):
            why = "echo mismatch"
        if why in _UNANSWERED:
            self.timeouts_in_a_row += 1
            self.unanswered[why] += 1
        else:
            self.timeouts_in_a_row = 0
            self.unanswered.clear()
        if why is None:
            self.verified += 1
            return
        self.failures[why] += 1
        if isinstance(outcome, EchoMismatch):
            got = mismatch_text(outcome)
        else:
            got = reply_word(outcome) if not isinstance(outcome, BaseException) else str(outcome)
        self.out.emit(
            {
                "event": "failure",
                "frame": self.judged,
                "value": frame.value,
                "error": why,
                "detail": got,
            }
        )
        if isinstance(outcome, ErrorReply) and outcome.code == ErrorCode.SAFETY_PILOT:
            # The safety pilot's hands are on the sticks: the bench test is over,
            # even if control comes back a moment later.
            raise CommandFailed(f"safety pilot took control at frame {self.judged}: sweep stopped")
        if self.timeouts_in_a_row >= MAX_TIMEOUTS_IN_A_ROW:
            raise CommandFailed(self._stopped_line())

    def _stopped_line(self) -> str:
        n = self.timeouts_in_a_row
        if set(self.unanswered) == {str(ErrorKind.TIMEOUT)}:
            return (
                f"sweep stopped: no answer to {n} frames in a row ({self.verified} verified "
                "before that); is the board powered and on this port?"
            )
        kinds = ", ".join(f"{kind} x{count}" for kind, count in self.unanswered.items())
        return (
            f"sweep stopped: no valid answer to {n} frames in a row ({kinds}; {self.verified} "
            "verified before that); the board answers but its bytes arrive damaged: check "
            "the wiring, the ground and --baud"
        )


def _outcome(future: Future[Reply]) -> Reply | BaseException:
    try:
        return future.result()
    except (RequestTimeout, EchoMismatch, LinkDown, NotSent) as e:
        return e


def run(args: argparse.Namespace, config: ConsoleConfig, out: Output) -> int:
    servo = args.servo
    failsafe_value = config.failsafe[servo - 1]
    label = servo_name(config, servo)
    if failsafe_value == 0 and not args.yes:
        _confirm_full_travel(label)  # before the port is even opened
    values = sweep_values(failsafe_value, args.step, args.repeat)
    auto: AutoWindow | None = None
    if getattr(args, "window", None) is None:  # --window auto, the default
        wire = wire_baud(resolve_port(args, config), config)[0] or 0  # 0: unpaced
        auto = AutoWindow(FRAME_BYTES, wire, config.max_in_flight_bytes)
        # The client may keep as many in flight as the cap allows; the sweep hands it
        # only as many frames as the window says, so the window is what is on the wire.
        config = replace(config, window=auto.limit)
        window_text = f"window auto (1-{auto.limit})"
    else:
        window_text = f"window {config.window}"
    frames = [SetServo(servo, v) for v in values]
    tally = Tally(out)
    out.line(
        f"sweep {label}: {path_text(failsafe_value, args.repeat)}, step {args.step}, "
        f"{window_text}: {len(frames)} frames"
    )
    ended: BaseException | None = None
    port = resolve_port(args, config)
    loopback = False
    with open_client(args, config, out) as client:
        start: float | None = None
        try:
            # A loopback would "verify" every frame: find out before moving anything.
            loopback = is_loopback(client)
            if loopback:
                raise CommandFailed(loopback_message(port))
            start = time.perf_counter()
            with out.progress(len(frames), "sweep") as advance:
                if auto is None:
                    _sweep(client, frames, config.window, tally, advance)
                else:
                    _sweep_auto(client, frames, auto, tally, advance)
        except LinkDown as e:
            ended = CommandFailed(disconnected(e, tally.verified, len(frames)))
        except BaseException as e:  # a failure, Ctrl-C or a signal: failsafe first, then report
            ended = e
        elapsed = time.perf_counter() - start if start is not None else 0.0
        failsafe = return_to_failsafe(client, config, servo, loopback=loopback)
        late = signals.SHIELD.take_held()  # Ctrl-C or a signal while the failsafe was out
        ended = ended if ended is not None else late
        snap = client.snapshot()
        tally.latency = latency_note(client)
        if tally.latency is None and auto is not None:
            tally.latency = _hidden_latency(auto, port, config, tally.judged)
    return _report(args, config, out, len(frames), tally, elapsed, snap, failsafe, ended, auto)


def disconnected(error: LinkDown, verified: int, total: int) -> str:
    """The client's "board disconnected: PORT (why)", with how far the sweep got."""
    text = str(error)
    where = text.find("board disconnected")
    if where < 0:
        return f"board disconnected after {verified} of {total} frames verified ({text})"
    rest = text[where + len("board disconnected") :]
    return f"board disconnected after {verified} of {total} frames verified{rest}"


def _confirm_full_travel(label: str) -> None:
    confirm_full_travel(
        f"sweep runs {label} up to 255 and its failsafe is 0 (a motor or a release?)",
        "Sweep it?",
        f"sweep of {label} not confirmed: nothing was sent",
    )


def _sweep(
    client: Any,
    frames: list[SetServo],
    window: int,
    tally: Tally,
    advance: Callable[[int], None],
) -> None:
    # Frames are queued in the client ahead of the window it keeps on the
    # wire, so the link thread sends the next frame the moment a reply frees
    # a slot, with no round trip through this thread (stop-and-wait stays
    # stop-and-wait on the wire). Timeouts start when a frame is sent.
    queued: deque[tuple[SetServo, Future[Reply]]] = deque()
    try:
        for frame in frames:
            if len(queued) >= window + LOOKAHEAD:
                sent, future = queued.popleft()
                tally.judge(sent, _outcome(future))
                advance(1)
            queued.append((frame, client.submit(frame)))
        while queued:
            sent, future = queued.popleft()
            tally.judge(sent, _outcome(future))
            advance(1)
    except BaseException:
        # Stopped early (5 timeouts, the safety pilot, Ctrl-C): the frames still
        # queued are never sent, and those already on the wire are reported, so
        # nothing goes out that the run does not account for.
        client.cancel_queued_writes("sweep stopped")
        tally.after_stop([(f, _outcome(fut)) for f, fut in queued])
        raise


def _sweep_auto(
    client: Any,
    frames: list[SetServo],
    auto: AutoWindow,
    tally: Tally,
    advance: Callable[[int], None],
) -> None:
    # The window is the sweep's: a frame is handed to the client only while fewer than
    # `auto.size` are unanswered, and the client (its own window at the cap) sends it at
    # once. Each echo's round trip runs from that hand-off to the moment its future is
    # settled on the link thread (a done-callback's stamp, not when this thread wakes).
    queued: deque[tuple[SetServo, Future[Reply], float, int, int, list[float]]] = deque()
    clock = _round_trip_clock
    last_done = -float("inf")
    try:
        for frame in frames:
            while len(queued) >= auto.size:
                last_done = _judge_auto(queued.popleft(), auto, tally, last_done)
                advance(1)
            done_at: list[float] = []
            number = auto.sent()
            sent_at = clock()
            future = client.submit(frame)
            future.add_done_callback(lambda _f, stamps=done_at: stamps.append(clock()))
            queued.append((frame, future, sent_at, number, len(queued), done_at))
        while queued:
            last_done = _judge_auto(queued.popleft(), auto, tally, last_done)
            advance(1)
    except BaseException:
        client.cancel_queued_writes("sweep stopped")
        tally.after_stop([(f, _outcome(fut)) for f, fut, *_ in queued])
        raise


def _hidden_latency(auto: AutoWindow, port: str, config: ConsoleConfig, echoes: int) -> str | None:
    """The client's latency advice, for a window that grew before the client had seen
    enough round trips alone on the wire to say it: the shortest round trip of the
    sweep (every one was at least that) far over the wire's own time."""
    baud, _ = wire_baud(port, config)
    if auto.base is None or not baud or echoes < latency.SAMPLES:
        return None
    over = auto.base - latency.wire_time(FRAME_BYTES, FRAME_BYTES, baud)
    if over <= latency.EXCESS:
        return None
    return latency.advice(auto.base, over, latency.usb_device(port))


def _judge_auto(
    item: tuple[SetServo, Future[Reply], float, int, int, list[float]],
    auto: AutoWindow,
    tally: Tally,
    last_done: float,
) -> float:
    """Judge the oldest frame and tell the window how its echo came back; its stamp."""
    frame, future, sent_at, number, ahead, done_at = item
    outcome = _outcome(future)
    done = done_at[0] if done_at else _round_trip_clock()
    rtt = done - sent_at
    clean = not isinstance(outcome, BaseException) and outcome == echo_of(frame)
    auto.observe(number, rtt, done >= last_done, auto.on_time(rtt, ahead), not clean)
    tally.judge(frame, outcome)
    return done


@dataclass(frozen=True)
class Failsafe:
    """How the swept servo's return to its failsafe value went."""

    servo: int
    value: int
    ok: bool
    line: str
    """One line for people: what was sent and what came of it."""


def return_to_failsafe(
    client: Any, config: ConsoleConfig, servo: int, *, loopback: bool = False
) -> Failsafe:
    """Send the servo's failsafe value (from the config) and wait for its echo; never raises.

    It goes out behind the few sweep frames already queued in the client (at
    most window + LOOKAHEAD), so it is the last thing the servo is told. A
    signal arriving meanwhile is held (see `signals.Shield`) until the
    answer is in.
    """
    value = config.failsafe[servo - 1]
    frame = SetServo(servo, value)
    what = f"{servo_name(config, servo)} to {value_text(config, servo, value)}"
    with signals.SHIELD.shielded():
        try:
            reply = client.request(frame)
        except EchoMismatch as e:
            return Failsafe(
                servo, value, False, f"failsafe NOT confirmed: {what}: {mismatch_text(e)}"
            )
        except FapError as e:  # no answer, the link gone
            return Failsafe(servo, value, False, f"failsafe NOT confirmed: {what}: {e}")
    if loopback:
        return Failsafe(servo, value, False, f"failsafe: {what} sent, but no board is there")
    if reply == echo_of(frame):
        return Failsafe(servo, value, True, f"failsafe: {what} sent and echoed")
    if isinstance(reply, ErrorReply):
        hint = ": the safety pilot has control" if reply.code == 0xFE else ""
        return Failsafe(servo, value, False, f"failsafe {what} refused ({reply.label}){hint}")
    return Failsafe(servo, value, False, f"failsafe NOT confirmed: {what}: got {reply_word(reply)}")


def _ms(seconds: float | None) -> float | None:
    return round(seconds * 1000, 3) if seconds is not None else None


def _report(
    args: argparse.Namespace,
    config: ConsoleConfig,
    out: Output,
    total: int,
    tally: Tally,
    elapsed: float,
    snap: Any,
    failsafe: Failsafe,
    ended: BaseException | None,
    auto: AutoWindow | None = None,
) -> int:
    rate = tally.verified / elapsed if elapsed > 0 else 0.0
    port = resolve_port(args, config)
    baud, how = wire_baud(port, config)
    # An auto window that grew is held to the sending wire; one that never left 1, to
    # stop-and-wait.
    pipelined = auto.peak if auto is not None else config.window
    limit = wire_limit(baud, pipelined)
    suspicious = too_fast(rate, limit)
    # The link's errors; a capture failure is the console's, said as capture_error.
    errors = {
        str(kind): n for kind, n in snap.counters.errors.items() if n and kind != ErrorKind.CONSOLE
    }
    rtt = snap.rtt
    ok = tally.verified == total and ended is None and failsafe.ok and not suspicious
    summary = {
        "command": "sweep",
        "servo": args.servo,
        "name": config.servos[args.servo - 1].name,
        "step": args.step,
        "repeat": args.repeat,
        "window": "auto" if auto is not None else config.window,
        "window_max": pipelined,
        "frames": total,
        "verified": tally.verified,
        "failed": dict(tally.failures),
        "seconds": round(elapsed, 6),
        "frames_per_s": round(rate, 3),
        "wire_baud": baud,
        "theoretical_per_s": round(limit, 3) if limit else None,
        "ratio": round(rate / limit, 4) if limit else None,
        "faster_than_wire": suspicious,
        "rtt_ms": {"last": _ms(rtt.last), "mean": _ms(rtt.mean), "p99": _ms(rtt.p99)},
        "errors": errors,
        "failsafe": {"servo": failsafe.servo, "value": failsafe.value, "ok": failsafe.ok},
    }
    if ok:
        out.result({**summary, "ok": True})
    else:
        out.partial = summary  # printed with "ok": false and the error by the entry point
    kind = "stop-and-wait" if pipelined == 1 else "sending-wire"
    if limit is None:
        versus = f"no wire limit to compare with: {how}"
    elif suspicious:
        versus = f"FASTER than the {limit:.1f}/s {kind} limit at {how}"
    else:
        versus = f"{rate / limit:.1%} of {limit:.1f}/s, the {kind} limit at {how}"
    if elapsed > 0:
        out.line(
            f"verified {tally.verified}/{total} frames in {elapsed:.3f} s: "
            f"{rate:.1f} frames/s ({versus})"
        )
    else:
        out.line(f"verified 0/{total} frames: none sent")
    if rtt.count:
        out.line(
            f"round trip: last {rtt.last * 1000:.2f} ms, mean {rtt.mean * 1000:.2f} ms, "
            f"p99 {rtt.p99 * 1000:.2f} ms over {rtt.count} replies"
        )
    out.line("errors: " + (", ".join(f"{k} x{n}" for k, n in sorted(errors.items())) or "none"))
    if auto is not None:
        out.line(f"window: auto, up to {auto.peak} frames in flight (cap {auto.limit})")
    if tally.latency is not None:
        note = tally.latency
        if auto is not None and auto.peak > 1 and limit:
            note += (
                f". The auto window hid it here: up to {auto.peak} frames in flight, "
                f"{rate / limit:.0%} of the sending wire"
            )
        out.line(textwrap.fill(note, max(40, out.console.width)))
    out.line(failsafe.line)
    if ended is not None:
        raise ended
    if tally.verified != total:
        failed = ", ".join(f"{k} x{n}" for k, n in tally.failures.most_common())
        raise CommandFailed(
            f"sweep failed: {total - tally.verified} of {total} frames not verified ({failed})"
        )
    if suspicious:
        raise CommandFailed(
            f"{rate:.0f} frames/s is faster than the wire at {baud} baud allows "
            f"({limit:.0f}/s): is this a loopback, not a board? (or is --baud wrong?)"
        )
    if not failsafe.ok:
        raise CommandFailed(failsafe.line)
    return 0
