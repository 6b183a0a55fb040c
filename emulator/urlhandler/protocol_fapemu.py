"""pyserial handler for `fapemu://[NAME][?options]`: an emulated board, in process.

Options: mode=auto|manual, baud=9600 (0 = instant), rc=V1,V2,V3,V4|drift,
turnaround=T, ranges=L:H,L:H,L:H,L:H (degrees), boot=MS (deaf for MS ms after
each open, a board that resets on open), drop=N|all, corrupt=N, garbage=N,
split=T, latency=T (a time with its unit: 16ms or 0.016s). A named board is shared (see
`emulator.get_board`); its options apply on its first open only, so a reconnect
finds the board as it was. pyserial's own `baudrate` setting is ignored: the
board's `baud` option paces the bytes.
"""

from __future__ import annotations

import re
from typing import Any
from urllib.parse import urlsplit

from serial import serialutil
from serial.serialutil import PortNotOpenError, SerialBase, SerialException

from ..board import Board, get_board
from ..options import BoardConfig, OptionError, parse_query

_NAME = re.compile(r"[A-Za-z0-9_.-]*")


def parse_url(url: str) -> tuple[str, BoardConfig]:
    """`fapemu://NAME?opts` -> (NAME, config); SerialException naming what is wrong."""
    parts = urlsplit(url)
    if parts.scheme.lower() != "fapemu":
        raise SerialException(f"expected a fapemu:// URL, got {url!r}")
    if parts.path not in ("", "/") or parts.fragment or not _NAME.fullmatch(parts.netloc):
        raise SerialException(
            f"bad fapemu URL {url!r}: expected fapemu://[NAME][?option=value&...], "
            "NAME of letters, digits, '.', '_' or '-'"
        )
    try:
        return parts.netloc, parse_query(parts.query)
    except OptionError as e:
        raise SerialException(f"bad fapemu URL option: {e}") from None


class Serial(SerialBase):
    """A serial port whose other end is an emulated interface board."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        self._board: Board | None = None
        self._session = 0
        self._cancel_read = False
        super().__init__(*args, **kwargs)

    def open(self) -> None:
        if self.is_open:
            raise SerialException("Port is already open.")
        if self.port is None:
            raise SerialException("Port must be configured before it can be used.")
        name, config = self.from_url(str(self.portstr))
        board = get_board(name) if name else Board("", config)
        self._session = board.attach(config)
        self._board = board
        self._cancel_read = False
        self.is_open = True

    def from_url(self, url: str) -> tuple[str, BoardConfig]:
        """The URL's board name and options; SerialException if it has none. What every
        pyserial handler offers under this name: it parses, and opens nothing, so a
        console can check a URL before it opens the port."""
        return parse_url(url)

    def close(self) -> None:
        if self.is_open and self._board is not None:
            self._board.detach(self._session)
        self.is_open = False

    def _reconfigure_port(self, *args: object, **kwargs: object) -> None:
        """Nothing to configure: the board paces at its own `baud` option."""

    @property
    def board(self) -> Board:
        """The board on the other end of this port."""
        if self._board is None:
            raise PortNotOpenError()
        return self._board

    def _live(self) -> Board:
        if not self.is_open or self._board is None:
            raise PortNotOpenError()
        return self._board

    @property
    def in_waiting(self) -> int:
        return self._live().in_waiting(self._session)

    @property
    def out_waiting(self) -> int:
        return self._live().out_waiting(self._session)

    def read(self, size: int = 1) -> bytes:
        board = self._live()
        if size <= 0:
            return b""

        def cancelled() -> bool:
            return self._cancel_read or not self.is_open

        data = board.read(self._session, size, self.timeout, cancelled)
        self._cancel_read = False
        return data

    def cancel_read(self) -> None:
        self._cancel_read = True
        if self._board is not None:
            self._board.wake()

    def cancel_write(self) -> None:
        """Writes never block, so there is nothing to cancel."""

    def write(self, data: Any) -> int:  # any buffer pyserial's to_bytes takes
        return self._live().write(self._session, serialutil.to_bytes(data))  # type: ignore[attr-defined]  # not in the stubs

    def flush(self) -> None:
        self._live().drain(self._session)

    def reset_input_buffer(self) -> None:
        self._live().reset_input(self._session)

    def reset_output_buffer(self) -> None:
        self._live().reset_output(self._session)

    def _update_break_state(self) -> None:
        pass

    def _update_rts_state(self) -> None:
        pass

    def _update_dtr_state(self) -> None:
        pass

    @property
    def cts(self) -> bool:
        self._live()
        return True

    @property
    def dsr(self) -> bool:
        self._live()
        return True

    @property
    def ri(self) -> bool:
        self._live()
        return False

    @property
    def cd(self) -> bool:
        self._live()
        return True
