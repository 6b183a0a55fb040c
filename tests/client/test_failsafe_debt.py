"""The failsafe is owed until the board echoes it (issue 15's three reports, in the core).

On virtual time: the core and the emulator's board model (VirtualBench), or the
core alone with the board's answers written by hand. A cable pulled means the
link goes down and the board keeps driving what it was told (its own power).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace

import pytest
from virtual import VirtualBench

from emulator import Mode
from emulator.defects import Defects
from fap_console.client import ClientCore
from fap_console.client.scheduler import Origin, Outgoing
from fap_console.config import ConsoleConfig
from fap_console.events import ArmChanged, LinkChanged, Problem
from fap_console.protocol import (
    FastRead,
    FastReadReply,
    ReadIn,
    ReadInReply,
    Request,
    RequestDecoder,
    SetServo,
)
from fap_console.state import Control, ErrorKind, LinkState, Refused

POLLING = ConsoleConfig(poll_hz=10, boot_wait=0)
FAILSAFE = POLLING.failsafe
FAILSAFE_FRAMES = {SetServo(i + 1, v).encode() for i, v in enumerate(FAILSAFE)}
READS = {FastRead().encode(), ReadIn(3).encode(), ReadIn(0).encode()}
"""Polls and syncs: they move nothing, so they may go while the failsafe is owed."""


def reasons(events: list, since: float = 0.0) -> list[str]:
    return [e.reason for e in events if isinstance(e, ArmChanged) and e.t >= since]


def armed_throttle_at(v: VirtualBench, value: int) -> None:
    v.core.arm_now(v.t, v.t)
    v.run(0.5)
    v.core.set_servo(3, value, v.t, v.t)
    v.run(0.5)
    assert v.model.firmware.commanded[2] == value


def servo_commands(v: VirtualBench, mark: int) -> list[bytes]:
    """The servo commands the board decoded after `mark`, as bytes."""
    return [bytes(f) for f in v.model.firmware.log.since(mark) if f[0] <= 0x03]


def test_a_refused_failsafe_stays_owed_and_is_the_first_command_after_the_hand_back() -> None:
    """Report 1: the cable is pulled for 3 s, the pilot takes over meanwhile; on
    reconnect the failsafe is refused (0xFE). It stays owed, goes again at the probe
    rate, and is what the board takes first when the pilot hands back."""
    v = VirtualBench(POLLING)
    armed_throttle_at(v, 192)
    v.core.link_down("board disconnected: virtual (unplugged)", v.t, v.t)
    v.model.reset_link(v.t)  # the cable: the board keeps its state (192 on the throttle)
    v.run(1.0)
    v.model.firmware.set_mode(Mode.MANUAL)
    v.run(2.0)
    v.core.link_up(v.t, v.t)
    v.run(3.0)
    assert reasons(v.events)[-1].startswith("link back: failsafe sent, refused by the safety pilot")
    snap = v.core.snapshot(v.t, None)
    assert snap.owed == tuple((i, Refused()) for i in range(4))
    assert snap.control is Control.SAFETY_PILOT and snap.control_seen is None
    # Harmless in MANUAL (refused), so they keep going at the probe rate (2 Hz).
    recent = v.tx(v.t - 1.0)
    assert recent and {f.encode() for f in recent if isinstance(f, SetServo)} <= FAILSAFE_FRAMES
    assert 4 * 2 <= sum(isinstance(f, SetServo) for f in recent) <= 4 * 3
    mark = v.model.firmware.log.total
    handed_back = v.t
    v.model.firmware.set_mode(Mode.AUTO)  # the board drives 192 again, for now
    v.run(3.0)
    assert set(servo_commands(v, mark)[:4]) == FAILSAFE_FRAMES  # the first it takes
    assert v.model.firmware.commanded == FAILSAFE
    snap = v.core.snapshot(v.t, None)
    assert snap.owed == () and snap.control is Control.AUTOPILOT
    confirmed = next(
        e
        for e in v.events
        if isinstance(e, ArmChanged)
        and e.reason.endswith("confirmed by the board")
        and e.t > handed_back
    )
    assert confirmed.t - handed_back <= 0.5 + 0.05  # one probe period and the round trips
    assert confirmed.reason == "failsafe sent again, confirmed by the board"


class HandBoard:
    """The core alone, and a board whose answers the test writes: as a board in AUTO
    answers (it takes and echoes servo commands) unless told otherwise."""

    def __init__(self) -> None:
        self.events: list = []
        self.core = ClientCore(POLLING, self.events.append, "hand")
        self.t = 0.0
        self.decoder = RequestDecoder()
        self.holds = [0, 0, 0, 0]

    def board_reply(self, req: Request) -> bytes:
        if isinstance(req, SetServo):
            self.holds[req.servo - 1] = req.value
            return req.encode()
        if isinstance(req, ReadIn):
            return ReadInReply(self.holds[req.index]).encode()
        return FastReadReply((self.holds[0], self.holds[1], self.holds[2])).encode()

    def tick(self, answer: Callable[[Request], bytes | None] | None = None) -> list:
        """One service call; each request answered by `answer(request)` (bytes; None: the
        board's echo or reply). The requests sent."""
        out = self.core.service(self.t, self.t)
        sent = []
        if out:
            self.core.sent(out, self.t, self.t)
            for req in self.decoder.feed(out):
                sent.append(req)
                reply = answer(req) if answer is not None else None
                if reply is None:
                    reply = self.board_reply(req)
                self.t += 0.007
                if reply:
                    self.core.received(reply, self.t, self.t)
        self.t += 0.001
        return sent

    def run(self, seconds: float, answer: Callable[[Request], bytes | None] | None = None) -> list:
        end, sent = self.t + seconds, []
        while self.t < end:
            sent += self.tick(answer)
        return sent


BAD_ANSWERS = {
    "checksum 0xFD": b"\xff\xfd\xaa",
    "general 0xFF": b"\xff\xff\xaa",
    "wrong echo": b"\x02\x05\xaa",
    "corrupted reply": b"\x02\x00\x55",
    "unmatched (a read reply)": b"\x04\x00\xaa",
}


@pytest.mark.parametrize("bad", BAD_ANSWERS.values(), ids=BAD_ANSWERS.keys())
def test_only_the_echo_pays_the_throttle_s_failsafe(bad: bytes) -> None:
    """Report 2: after a reconnect the throttle's failsafe frame is answered with
    anything but its echo: it stays owed, goes again within 250 ms of that outcome
    (a corrupted or unmatched reply ends at the frame's deadline), and no servo
    command but the failsafe goes before it is echoed (read-back polls may)."""
    h = HandBoard()
    h.core.link_up(h.t, h.t)
    h.core.arm_now(h.t, h.t)
    h.run(0.2)
    h.core.set_servo(3, 200, h.t, h.t)
    h.run(0.2)
    h.core.link_down("board disconnected: hand (unplugged)", h.t, h.t)
    h.t += 1.0
    h.core.link_up(h.t, h.t)
    bad_given = False

    def answer(req: Request) -> bytes | None:
        nonlocal bad_given
        if req == SetServo(3, 0) and not bad_given:
            bad_given = True
            return bad
        return None

    while not bad_given:
        h.tick(answer)
    said = len(reasons(h.events))
    while len(reasons(h.events)) == said:  # the round's line: servo 3 is not confirmed
        assert not [f for f in h.tick(answer) if f.encode() not in FAILSAFE_FRAMES | READS]
    not_confirmed = h.t
    assert reasons(h.events)[-1].startswith("link back: failsafe sent, NOT confirmed")
    assert h.core.failsafe_owed
    assert [i for i, _ in h.core.snapshot(h.t, None).owed] == [2]
    again: list = []
    while SetServo(3, 0) not in again:
        again += h.tick(answer)
        assert not [f for f in again if f.encode() not in FAILSAFE_FRAMES | READS]
    assert h.t - not_confirmed <= 0.25
    h.run(0.5, answer)
    assert not h.core.failsafe_owed
    assert reasons(h.events)[-1] == "failsafe sent again, confirmed by the board"


def test_a_board_that_answers_after_a_silence_is_shown_answering() -> None:
    """Report 3: the line goes quiet for 3 s while the pilot takes over; once back, the
    board answers every frame with 0xFE at once. Its answers are answers: CONNECTED,
    SAFETY PILOT within a second, never a "late reply" for a fresh request."""
    v = VirtualBench(POLLING)
    armed_throttle_at(v, 192)
    v.model.injector.set("drop", 1)
    v.run(0.5)
    v.model.firmware.set_mode(Mode.MANUAL)
    v.run(2.5)
    assert v.core.link is LinkState.NO_RESPONSE
    back = v.t
    v.model.injector.clear()
    v.run(4.0)
    first_answer = next(e.t for e in v.events if e.t >= back and getattr(e, "dir", "") == "rx")
    connected = next(
        e.t
        for e in v.events
        if isinstance(e, LinkChanged) and e.t >= back and e.state is LinkState.CONNECTED
    )
    assert connected - first_answer < 1.0
    assert v.core.link is LinkState.CONNECTED and v.core.control is Control.SAFETY_PILOT
    late = [
        e.message
        for e in v.events
        if isinstance(e, Problem) and e.kind is ErrorKind.UNMATCHED and e.t >= connected
    ]
    assert late == []
    assert v.core.failsafe_owed  # refused: the pilot has it, the failsafe waits for AUTO
    v.model.firmware.set_mode(Mode.AUTO)
    v.run(3.0)
    assert v.model.firmware.commanded == FAILSAFE and not v.core.failsafe_owed


def test_nothing_owed_and_disarmed_the_control_word_follows_the_sticks() -> None:
    """A new user's try (item 2): `a`, `y`, `space`, then the switch to MANUAL. The
    read-backs leave the values the board holds: that is evidence of MANUAL."""
    v = VirtualBench(POLLING)
    v.core.arm_now(v.t, v.t)
    v.run(0.5)
    v.core.stop(v.t, v.t)
    v.run(0.5)
    assert v.core.control is Control.AUTOPILOT and not v.core.failsafe_owed
    v.model.firmware.set_mode(Mode.MANUAL)
    v.model.firmware.sticks.set((128, 128, 192, 128))
    switched = v.t
    v.run(1.0)
    changes = [e for e in v.events if e.t >= switched and hasattr(e, "new")]
    assert changes and changes[0].new is Control.SAFETY_PILOT
    assert changes[0].t - switched <= 1 / POLLING.poll_hz + 0.05
    # Sticks at rest on the failsafe values: no evidence either way, so the word goes
    # old ("last seen"), never stays a confident stale one.
    v.model.firmware.sticks.set(FAILSAFE)
    v.model.firmware.set_mode(Mode.AUTO)
    v.run(3.0)
    snap = v.core.snapshot(v.t, None)
    assert snap.control_seen is not None and snap.control_seen <= v.t - 2.0


def test_a_stop_the_pilot_refuses_owes_only_what_the_board_may_not_hold() -> None:
    """The board echoed the failsafe and nothing was sent since: a STOP refused in MANUAL
    still sends all four frames, but owes nothing (0xFE: nothing applied). After a
    write of 192 to the throttle, the same STOP owes the throttle."""
    v = VirtualBench(POLLING)
    v.core.arm_now(v.t, v.t)
    v.run(0.5)
    v.core.stop(v.t, v.t)
    v.run(0.5)
    v.model.firmware.set_mode(Mode.MANUAL)
    mark = v.model.firmware.log.total
    v.core.stop(v.t, v.t)
    v.run(1.0)
    assert set(servo_commands(v, mark)) == FAILSAFE_FRAMES  # sent all the same
    assert reasons(v.events)[-1].startswith("STOP: failsafe refused by the safety pilot")
    assert v.core.snapshot(v.t, None).owed == ()
    v.model.firmware.set_mode(Mode.AUTO)
    armed_throttle_at(v, 192)
    v.model.firmware.set_mode(Mode.MANUAL)
    v.run(0.5)  # a probe is refused: control SAFETY PILOT, the board holds 192
    v.core.stop(v.t, v.t)
    v.run(1.0)
    assert v.core.snapshot(v.t, None).owed == ((2, Refused()),)
    assert v.model.firmware.commanded[2] == 192


def test_closing_during_the_boot_wait_after_a_reconnect_sends_what_is_owed_at_once() -> None:
    """Owed after a loss while armed; the board not answering yet on the new link (the
    boot wait: nothing else goes). A close sends the failsafe now, past the wait."""
    v = VirtualBench(replace(POLLING, boot_wait=3.0), boot_wait=True)
    v.run(0.5)  # the boot wait's first read answered
    armed_throttle_at(v, 192)
    v.core.link_down("board disconnected: virtual (unplugged)", v.t, v.t)
    v.model.reset_link(v.t)
    v.model.injector.set("drop", 1)  # still booting, as far as the console can tell
    v.core.link_up(v.t, v.t)
    v.run(0.5)
    assert v.core.link is LinkState.WAITING and v.core.failsafe_owed
    assert not [f for f in v.tx(v.t - 0.5) if isinstance(f, SetServo)]  # held by the wait
    v.model.injector.set("drop", 0)
    closing = v.t
    assert v.core.close_failsafe(v.t, v.t)
    v.run(0.1)
    assert {f.encode() for f in v.tx(closing) if isinstance(f, SetServo)} == FAILSAFE_FRAMES
    assert v.model.firmware.commanded == FAILSAFE
    assert (
        reasons(v.events)[-1] == "failsafe sent to virtual before closing: confirmed by the board"
    )


def test_while_owed_an_explicit_read_is_answered_and_an_explicit_write_waits() -> None:
    """A board that never echoes servo 1 right (a wrong echo: the debt is never paid).
    A read moves nothing, so it goes between the unpaid frames (the pre-flight's reads
    after its STOP, a script's `read`); a write waits behind the debt, and so does a read
    queued after it (explicit requests keep their order)."""
    v = VirtualBench(POLLING)
    v.model.firmware.defects = Defects(bad_echo=1)
    v.core.arm_now(v.t, v.t)
    v.run(0.5)
    v.core.stop(v.t, v.t)
    v.run(0.5)
    assert [i for i, _ in v.core.snapshot(v.t, None).owed] == [0]
    (read,) = v.ask([FastRead()], timeout=0.5, limit=2.0)
    assert isinstance(read, FastReadReply)
    mark = v.model.firmware.log.total
    answered: list[object] = []
    for frame in (SetServo(2, 200), ReadIn(1)):
        done = lambda reply, error: answered.append(reply or error)  # noqa: E731
        v.core.submit(Outgoing(Origin.EXPLICIT, frame, frame.encode(), done, 0.5))
    v.run(3.0)
    assert answered == []
    assert SetServo(2, 200).encode() not in servo_commands(v, mark)
    assert v.model.firmware.commanded[1] == FAILSAFE[1]
