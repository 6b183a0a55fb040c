"""Session: the client the console views, where it points, and (built-in emulator) its board."""

from __future__ import annotations

import itertools
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any
from urllib.parse import urlsplit

from ..config import ConsoleConfig
from .format import shorten

if TYPE_CHECKING:
    from emulator import Board

    from ..client import BoardClient, ClientView, Record

BUILTIN_LABEL = "built-in emulator"
_names = itertools.count(1)


def emulator_name(port: str) -> str | None:
    """The board name in a `fapemu://NAME?...` URL; None for other ports or an unnamed board."""
    parts = urlsplit(port)
    if parts.scheme.lower() != "fapemu":
        return None
    return parts.netloc or None


def is_emulator(port: str) -> bool:
    return urlsplit(port).scheme.lower() == "fapemu"


@dataclass
class Session:
    """One client on one port. The app swaps sessions when the user picks another port."""

    client: ClientView
    port: str
    label: str
    """What the mode bar shows for the port (the built-in emulator's name is not shown)."""
    emulator: bool
    board_name: str | None = None
    """Set when the app may flip the emulated board's switch (`m`)."""
    own_board: bool = False
    """True when the board was made for this session and is dropped with it."""
    _board: Board | None = field(default=None, repr=False)

    @property
    def aliases(self) -> tuple[tuple[str, str], ...]:
        """How messages that name the port should name it: the label, not the full URL."""
        pairs = [(self.port, self.label), (self.port.split("?", 1)[0], self.label)]
        return tuple((long, short) for long, short in pairs if long != short)

    def board(self) -> Board | None:
        """The live emulated board behind the port, or None on a real board."""
        if self.board_name is None:
            return None
        if self._board is None:
            from emulator import get_board

            self._board = get_board(self.board_name)
        return self._board

    def close(self) -> str | None:
        """Close the client (failsafe first if armed) and drop a board made for this session.

        Returns the client's line on where the failsafe went and whether the board
        confirmed it (the port named as the screen names it), or None if not armed.
        """
        try:
            outcome = self.client.close()
            return shorten(outcome, self.aliases) if outcome else None
        finally:
            if self.own_board and self.board_name is not None:
                from emulator import forget_board

                forget_board(self.board_name)


@dataclass(frozen=True)
class Opener:
    """Builds sessions with the settings create_app was given, for start-up and the port picker."""

    config: ConsoleConfig
    clock: Callable[[], float] | None = None
    wall_clock: Callable[[], float] | None = None
    record: Record = None
    emulator_options: str = ""
    """Query options for the built-in emulator, e.g. `baud=0&rc=128,128,0,128`."""
    client_options: dict[str, Any] = field(default_factory=dict)

    def __call__(self, port: str | None) -> Session:
        from ..client import BoardClient

        own = False
        name: str | None
        if port is None or (is_emulator(port) and emulator_name(port) is None):
            # An unnamed fapemu:// board is private to its port; naming it keeps it
            # just as fresh and lets `m` reach its switch.
            query = urlsplit(port).query if port is not None else ""
            options = "&".join(o for o in (self.emulator_options, query) if o)
            name = f"console-{next(_names)}"
            url = f"fapemu://{name}" + (f"?{options}" if options else "")
            label, own = BUILTIN_LABEL, True
        else:
            url, name, label = port, emulator_name(port), port.split("?", 1)[0]
        kwargs: dict[str, Any] = dict(self.client_options)
        if self.clock is not None:
            kwargs["clock"] = self.clock
        if self.wall_clock is not None:
            kwargs["wall_clock"] = self.wall_clock
        client = BoardClient(url, self.config, record=self.record, **kwargs)
        return Session(client, url, label, is_emulator(url), name, own)

    def adopt(self, client: BoardClient) -> Session:
        """A session around a client the caller built."""
        port = client.snapshot().port
        name = emulator_name(port)
        return Session(client, port, port.split("?", 1)[0], is_emulator(port), name)
