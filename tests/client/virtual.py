"""The client core and the emulator's board model on one virtual clock (sans-I/O both sides)."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import replace

from emulator import BoardConfig, BoardModel
from fap_console.client import ClientCore
from fap_console.client.scheduler import Origin, Outgoing
from fap_console.config import ConsoleConfig
from fap_console.events import Traffic
from fap_console.protocol import Reply, Request

STEP = 0.0002
"""Virtual seconds per tick: finer than a byte time at 9600 baud (1.04 ms)."""

DEFAULT = ConsoleConfig()

Outcome = Reply | BaseException


class VirtualBench:
    """A core and a board model on one virtual clock, wired together."""

    def __init__(
        self,
        config: ConsoleConfig = DEFAULT,
        board: BoardConfig | None = None,
        *,
        boot_wait: bool = False,
    ):
        """`boot_wait` False: the board is taken to be up already (no boot wait; that
        has its own tests), so only the frames a test asks for cross the wire."""
        if not boot_wait:
            config = replace(config, boot_wait=0)
        self.events: list = []
        self.core = ClientCore(config, self.events.append, "virtual")
        self.model = BoardModel(board)
        self.t = 0.0
        self.on_send: Callable[[float], None] | None = None
        self.core.link_up(0.0, 0.0)

    def run(self, seconds: float, each_tick: Callable[[float], None] | None = None) -> None:
        end = self.t + seconds
        core, model = self.core, self.model
        while self.t < end:
            t = self.t
            if each_tick is not None:
                each_tick(t)
            out = core.service(t, t)
            if out:
                if self.on_send is not None:
                    self.on_send(t)
                model.write(out, t)
                core.sent(out, t, t)
            data = model.read(t)
            if data:
                core.received(data, t, t)
            self.t = round(t + STEP, 9)

    def ask(
        self, frames: Sequence[Request], timeout: float | None = None, limit: float = 30.0
    ) -> list[Outcome]:
        """Submit `frames` as explicit requests; run until each has its reply or error."""
        outcomes: list[Outcome | None] = [None] * len(frames)
        done = [False] * len(frames)
        for i, frame in enumerate(frames):

            def finish(reply: Reply | None, error: BaseException | None, i: int = i) -> None:
                outcomes[i] = error if error is not None else reply
                done[i] = True

            self.core.submit(Outgoing(Origin.EXPLICIT, frame, frame.encode(), finish, timeout))
        end = self.t + limit
        while not all(done):
            assert self.t < end, f"requests still unanswered after {limit} virtual s"
            self.run(0.001)
        return outcomes  # type: ignore[return-value]

    def tx(self, since: float = 0.0) -> list:
        return [
            e.frame
            for e in self.events
            if isinstance(e, Traffic) and e.dir == "tx" and e.t >= since
        ]
