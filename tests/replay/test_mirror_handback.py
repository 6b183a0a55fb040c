"""The mirror on a hand-back: a failsafe frame sent beside a poll (issue 19) stands, though
the poll's reply, with the value before it, comes in after it."""

from __future__ import annotations

from fap_console.client.mirror import MirrorCore
from fap_console.client.scheduler import Origin, Outgoing
from fap_console.config import ConsoleConfig
from fap_console.protocol import (
    ErrorCode,
    ErrorReply,
    FastRead,
    FastReadReply,
    Request,
    ServoEcho,
    SetServo,
)
from fap_console.state import Control


def out(origin: Origin, frame: Request) -> Outgoing:
    return Outgoing(origin, frame, frame.encode())


def test_a_failsafe_frame_beside_a_poll_is_what_the_servo_stands_at() -> None:
    # As a live session recorded it: the safety pilot hands back (a probe echoed), a poll
    # goes, a STOP's failsafe frame goes beside it, and then come the poll's reply (the
    # servo at 255, before the failsafe) and the echo. Live, the STOP ended the adopting of
    # read-backs; the mirror, which only sees the frames, must not adopt the 255 either.
    events: list[object] = []
    m = MirrorCore(ConsoleConfig(), events.append, "fapemu://t")
    t = 1.0
    m.link_up(t)

    def send(o: Outgoing, reply: bytes) -> None:
        nonlocal t
        m.put_on_wire(o, t)
        m.sent(o.data, t)
        if reply:
            t += 0.005
            m.received(reply, t)

    send(out(Origin.PROBE, SetServo(1, 255)), ErrorReply(ErrorCode.SAFETY_PILOT).encode())
    send(out(Origin.PROBE, SetServo(1, 255)), ServoEcho(1, 255).encode())
    assert m.snapshot(t, None).control is Control.AUTOPILOT  # handed back: read-backs adopted
    send(out(Origin.POLL, FastRead()), b"")
    send(out(Origin.FAILSAFE, SetServo(1, 128)), b"")
    t += 0.005
    m.received(FastReadReply((255, 50, 0)).encode() + ServoEcho(1, 128).encode(), t)
    servo = m.snapshot(t, None).servos[0]
    assert (servo.commanded, servo.acknowledged, servo.readback) == (128, 128, 255)
