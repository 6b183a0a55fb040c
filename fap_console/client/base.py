"""The state one board client holds, and the few helpers every rule uses.

`ClientCore` (core.py) is this state plus the rules, each in its own module:
matching.py, control.py, writes.py; their words are in messages.py. The arm
state and the failsafe debt are not fields here: they are the `SafetyTable`'s
(safety.py), a part the core owns and asks.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable
from typing import TYPE_CHECKING

from ..bootwait import BootWait
from ..config import ConsoleConfig
from ..deadman import Deadman
from ..errors import LinkDown, LossKind
from ..events import ClientEvent, LinkChanged, Problem
from ..latency import LatencyAdvisor, usb_device
from ..protocol import SERVO_COUNT, Reply, ReplyDecoder
from ..scheduler import Outgoing, Scheduler
from ..state import ArmState, Control, ControlChange, ErrorKind, LinkState
from ..stats import RttStats, WireMeter
from . import messages
from .matching import Matcher, Pending
from .safety import SafetyTable, Silence

TIMELINE = 8
"""Control changes kept in `Snapshot.control_timeline`."""

UP = (LinkState.CONNECTED, LinkState.NO_RESPONSE)
"""Link states in which frames go out."""


class CoreBase:
    """Every field of the client's state, in one place (the rules' modules read and set them)."""

    def __init__(
        self,
        config: ConsoleConfig,
        emit: Callable[[ClientEvent], None],
        port: str = "",
        polling: bool | None = None,
    ) -> None:
        self.config = config
        self.port = port
        self._emit = emit
        self.seq = 0
        self.link = LinkState.CONNECTING
        self.link_detail = ""
        self.control = Control.UNKNOWN
        self._known_control = Control.UNKNOWN
        """The last control other than UNKNOWN (a hand-back can go through UNKNOWN)."""
        self.safety = SafetyTable(config.failsafe, config.probe_hz)
        """The arm state and the failsafe debt: the table every rule asks (safety.py)."""
        self.commanded: list[int | None] = [None] * SERVO_COUNT
        self.acknowledged: list[int | None] = [None] * SERVO_COUNT
        self.readback: list[int | None] = [None] * SERVO_COUNT
        self.readback_stale = False
        """The read-backs are from before the board stopped answering or the link went down."""
        # What the board holds as the autopilot's command: the last echo, or the
        # value adopted on return to AUTO; None once a write to it went unconfirmed
        # (it may or may not have taken effect). Probes re-send it, so they never
        # move a servo.
        self._expected: list[int | None] = [None] * SERVO_COUNT
        self._readback_at: list[float] = [-math.inf] * SERVO_COUNT
        self._probe_read: tuple[int, float] | None = None
        """(servo index, when sent) of a probe's read, whose answer the probe re-sends."""
        self.polling = config.poll_hz > 0 if polling is None else polling
        self.fast_write = False
        self.sched = Scheduler()
        self.matcher = Matcher(config.baud)
        self._decoder = ReplyDecoder()
        self._unsent: list[Outgoing] = []
        self.rtt = RttStats()
        self.wire = WireMeter(config.baud)
        self.tx_bytes = self.rx_bytes = self.tx_frames = self.rx_frames = 0
        self.errors: dict[ErrorKind, int] = {}
        self.expected_errors: dict[ErrorKind, int] = {}
        """Error answers requests were sent to get (Outgoing.expect): not in `errors`."""
        self.garbage_bytes = 0
        self.probe_refusals = 0
        self.timeline: deque[ControlChange] = deque(maxlen=TIMELINE)
        self._next_poll = -math.inf
        self._last_probe = -math.inf
        self._last_evidence = -math.inf
        self._evidence_wall = 0.0
        """The wall time of the last evidence of who has control."""
        self._control_stale = False
        """No evidence for CONTROL_FRESH (control.py): `control` is old news."""
        self._probe_wanted = False
        self._adopt: set[int] = set()
        self.failsafe_outcome: str | None = None
        """The outcome line of the latest failsafe round, once every frame of it is answered."""
        self._wall = 0.0
        """The wall time of the latest call, for events raised where none is passed."""
        self._now = 0.0
        """The monotonic time of the latest call, for outcomes reached in a callback."""
        self._timeouts_in_row = 0
        self._rx_at = -math.inf
        """When the board last sent any byte."""
        self._share = 0.0
        self._fail_why = Silence.LINK_LOST
        """What a frame that `fail_all` ends got: the link lost, or the port closed."""
        self._loss = LossKind.CLOSED
        """Why the link went down last (the link words a LOST one itself)."""
        self.deadman = Deadman(0)
        """The operator-presence check (off until a person's view asks: `watch_operator`),
        ticked by `service` on the link thread, so a UI that cannot run still STOPs."""
        self.deadman_warning: str | None = None
        self.boot = BootWait(config.boot_wait)
        """The wait for a first answer after each open (boot.py)."""
        self.latency = LatencyAdvisor(config.baud, usb_device(port))
        """Round trips against the wire's time, said once when far over (boot.py)."""

    @property
    def arm(self) -> ArmState:
        """Armed or not: the safety table's (nothing else changes it)."""
        return self.safety.arm

    @property
    def in_flight(self) -> deque[Pending]:
        """Requests on the wire, oldest first (the matcher's window)."""
        return self.matcher.in_flight

    # -- helpers every rule uses ----------------------------------------------------
    def _changed(self) -> None:
        self.seq += 1

    def _count(self, kind: ErrorKind, n: int = 1) -> None:
        self.errors[kind] = self.errors.get(kind, 0) + n

    def _problem(self, wall: float, kind: ErrorKind, message: str, expected: bool = False) -> None:
        if expected:
            self.expected_errors[kind] = self.expected_errors.get(kind, 0) + 1
        else:
            self._count(kind)
        self._emit(Problem(wall, kind, message, expected))
        self._changed()

    def _set_link(self, wall: float, state: LinkState, detail: str) -> None:
        if state is self.link and detail == self.link_detail:
            return
        self.link, self.link_detail = state, detail
        if state in (LinkState.NO_RESPONSE, LinkState.DISCONNECTED):
            self.readback_stale = True
        self._emit(LinkChanged(wall, state, detail))
        self._changed()

    def _link_down_error(self, detail: str) -> LinkDown:
        return LinkDown(messages.link_down_error(detail, self._loss is LossKind.LOST), self._loss)

    def _resolve(self, out: Outgoing, reply: Reply | None, error: BaseException | None) -> None:
        if out.done is not None:
            out.done(reply, error)

    if TYPE_CHECKING:  # the rules' modules call each other through self (see core.py)

        def read_once(self) -> None: ...
        def _set_control(self, now: float, wall: float, new: Control) -> None: ...
        def _unconfirmed(self, out: Outgoing) -> None: ...
        def _resend(self, out: Outgoing) -> None: ...
        def _probe(self, now: float) -> Outgoing | None: ...
        def _read_back(self, i: int, value: int, now: float, wall: float) -> None: ...
        def _board_error(self, out: Outgoing, reply: Reply, now: float, wall: float) -> None: ...
        def _report_garbage(self, p: Pending) -> None: ...
        def _in_flight_write(self, key: int) -> object: ...
