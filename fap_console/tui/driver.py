"""The console's terminal driver: textual's LinuxDriver with the keys read on the event loop.

textual 8.2.8 reads the terminal on a thread of its own (`textual-input`): it wakes
from select(), parses the bytes, and hands each event to the event loop with
`run_coroutine_threadsafe`, which wakes the loop's thread in turn. A key thus waits
for two threads to be scheduled (and for the GIL between them) before the app sees
it, on two cores the link thread and everything else on the machine share: issue
19's traces put up to 8 ms of a key's p99 in that hand-off. Here the loop watches
the terminal itself (`loop.add_reader`): one wake-up, and the key is posted to the
app's queue from the loop's own thread.

What textual's input thread also does, done here the same way: one XTermParser for
a run of application mode, fed from an incremental UTF-8 decoder (a bracketed paste
and a sequence split across reads come out whole); its escape timeout (a lone ESC
is the Escape key once `ESCDELAY` has passed with nothing after it) is a timer on
the loop at the parser's own deadline, where the thread looked every 0.1 s; a read
that fails panics the app as the thread's wrapper does, and end of input stops the
reading (the thread spun on it). Resizes (SIGWINCH), suspend and resume are
textual's own: stopping application mode stops the reading through `disable_input`,
starting it again starts a new reading.

Written against textual `textual_compat.WRITTEN_FOR` (it overrides the driver's
input thread and reads its parser's deadline, neither of them public): on any other
version, or with TEXTUAL_DRIVER set, `driver_for` hands back textual's own driver.
"""

from __future__ import annotations

import asyncio
import os
import threading
from codecs import getincrementaldecoder
from typing import TYPE_CHECKING, Any

from textual._time import get_time
from textual._xterm_parser import XTermParser
from textual.drivers.linux_driver import LinuxDriver

from .textual_compat import EXACT

if TYPE_CHECKING:
    from textual.driver import Driver
    from textual.message import Message

READ_SIZE = 4096
"""Bytes taken from the terminal per wake-up (textual's input thread takes as many)."""
TICK_SLACK = 0.001
"""Seconds past the parser's escape deadline the timer fires, so the parser, reading
its own clock, finds the deadline passed."""


class LoopInputDriver(LinuxDriver):
    """LinuxDriver, its input thread replaced by a reader on the event loop."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self._loop_thread = threading.get_ident()  # textual builds its driver on the loop
        self._parser: XTermParser | None = None
        self._decode: Any = None
        self._tick: asyncio.TimerHandle | None = None

    def start_application_mode(self) -> None:
        # textual starts its input thread last of all; it returns before that when the
        # terminal is not ours to take (a background job): then there is nothing to read.
        self._key_thread = None
        super().start_application_mode()
        if self._key_thread is not None:
            self._start_reading()

    def _run_input_thread(self) -> None:
        """textual's input thread: nothing to do, the loop reads the terminal."""

    def disable_input(self) -> None:
        self._stop_reading()
        super().disable_input()

    def send_message(self, message: Message) -> None:
        if threading.get_ident() == self._loop_thread:
            self._app.post_message(message)  # on the loop already: straight to its queue
        else:
            super().send_message(message)

    def _start_reading(self) -> None:
        self._parser = XTermParser(self._debug)
        self._decode = getincrementaldecoder("utf-8")().decode
        self._loop.add_reader(self.fileno, self._on_input)

    def _stop_reading(self) -> None:
        if threading.get_ident() != self._loop_thread:
            self._loop.call_soon_threadsafe(self._stop_reading)
            return
        self._loop.remove_reader(self.fileno)
        if self._tick is not None:
            self._tick.cancel()
            self._tick = None
        self._parser = None

    def _on_input(self) -> None:
        parser = self._parser
        if parser is None:
            return
        try:
            text = self._decode(os.read(self.fileno, READ_SIZE))
            if not text:
                self._stop_reading()  # end of input: nothing more will come
                return
            for event in parser.feed(text):
                self.process_message(event)
            self._schedule_tick(parser)
        except Exception:
            self._fail()

    def _schedule_tick(self, parser: XTermParser) -> None:
        if self._tick is not None:
            self._tick.cancel()
            self._tick = None
        deadline = parser._timeout_time
        if deadline is not None:
            delay = max(0.0, deadline - get_time()) + TICK_SLACK
            self._tick = self._loop.call_later(delay, self._on_tick)

    def _on_tick(self) -> None:
        self._tick = None
        parser = self._parser
        if parser is None:
            return
        try:
            for event in parser.tick():
                self.process_message(event)
            self._schedule_tick(parser)
        except Exception:
            self._fail()

    def _fail(self) -> None:
        """What textual's input thread does when reading fails: stop, and panic the app."""
        import rich.traceback

        traceback = rich.traceback.Traceback()
        self._stop_reading()
        self._app.call_later(self._app.panic, traceback)


def driver_for(stock: type[Driver]) -> type[Driver]:
    """The driver the console runs on, given the one textual picked: ours in its place
    when that is textual's LinuxDriver of the version this module was read from."""
    if EXACT and stock is LinuxDriver and not os.environ.get("TEXTUAL_DRIVER"):
        return LoopInputDriver
    return stock
