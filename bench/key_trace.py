"""Stamps along a key's path inside the console, for `tui_latency.py --trace` (a profile).

Loaded into the console's own process (`python -c "import key_trace; ..."`): it wraps,
by their public names, the places a servo key passes through, and appends
`(wall time, stage)` to the file named by FAP_KEY_TRACE as it goes (one line each,
flushed, so a console killed at the end still leaves its stamps):

  read      textual's input thread got the key's bytes (XTermParser.feed)
  queued    the driver handed the Key event to the app's loop (Driver.send_message)
  app       the Key event reached the app (ConsoleApp.on_event)
  action    the slider ran its binding (ServoSlider.action_nudge)
  intent    the Changed message reached the app, client.set_servo called
  woken     the intent is in the core and Link.wake returned (after its hand-over)
  service   the link thread's service() began, for the call that hands the frame out
  written   the frame's write() returned (LinkSide.sent)

Also the time the event loop spent in each screen update (`Screen._on_timer_update`:
textual's layout, render and write of a frame) and in `refresh_from_client`, as
`busy <stage> <start> <end>` lines, so a key that waited behind a repaint shows as one.
"""

from __future__ import annotations

import os
import threading
import time
from typing import Any

_OUT = open(os.environ["FAP_KEY_TRACE"], "a", buffering=1)  # noqa: SIM115 - the process's life
_LOCK = threading.Lock()
_ARROWS = ("\x1b[C", "\x1b[D")


def stamp(stage: str, *extra: object) -> None:
    line = " ".join([f"{time.time():.6f}", stage, *map(str, extra)])
    with _LOCK:
        _OUT.write(line + "\n")


def _wrap(owner: Any, name: str, before: Any = None, after: Any = None) -> None:
    original = getattr(owner, name)

    def wrapper(*args: Any, **kwargs: Any) -> Any:
        if before is not None:
            before(*args, **kwargs)
        result = original(*args, **kwargs)
        if after is not None:
            after(result, *args, **kwargs)
        return result

    setattr(owner, name, wrapper)


def _timed(owner: Any, name: str, label: str) -> None:
    original = getattr(owner, name)

    def wrapper(*args: Any, **kwargs: Any) -> Any:
        start = time.time()
        try:
            return original(*args, **kwargs)
        finally:
            stamp("busy", label, f"{start:.6f}", f"{time.time():.6f}")

    setattr(owner, name, wrapper)


def install() -> None:
    from textual import events
    from textual._xterm_parser import XTermParser
    from textual.driver import Driver
    from textual.screen import Screen

    from fap_console.client import BoardClient
    from fap_console.client.linkside import LinkSide
    from fap_console.protocol import SetServo
    from fap_console.tui.app import ConsoleApp
    from fap_console.tui.widgets.slider import ServoSlider

    def on_feed(parser: Any, data: str) -> None:
        if any(a in data for a in _ARROWS):
            stamp("read")

    def on_send(driver: Any, message: Any) -> None:
        if isinstance(message, events.Key) and message.key in ("left", "right"):
            stamp("queued")

    def on_event(app: Any, event: Any) -> None:
        if isinstance(event, events.Key) and event.key in ("left", "right"):
            stamp("app")

    _wrap(XTermParser, "feed", before=on_feed)
    _wrap(Driver, "send_message", before=on_send)
    _wrap(ConsoleApp, "on_event", before=on_event)
    _wrap(ServoSlider, "action_nudge", before=lambda *a, **k: stamp("action"))
    _wrap(
        BoardClient,
        "set_servo",
        before=lambda self, servo, value: stamp("intent", servo, value),
        after=lambda result, self, servo, value: stamp("woken", servo, value),
    )
    servo_frames = {SetServo(1, v).encode(): v for v in range(256)}

    original_service = LinkSide.service

    def service(self: Any, waiting: Any) -> bytes:
        start = time.time()
        out = original_service(self, waiting)
        for i in range(0, len(out) - 2):
            v = servo_frames.get(out[i : i + 3])
            if v is not None:
                stamp("service", 1, v, f"{start:.6f}")
        return out

    LinkSide.service = service  # type: ignore[method-assign]

    def on_sent(self: Any, data: bytes) -> None:
        for i in range(0, len(data) - 2):
            v = servo_frames.get(data[i : i + 3])
            if v is not None:
                stamp("written", 1, v)

    _wrap(LinkSide, "sent", before=on_sent)
    _timed(Screen, "_on_timer_update", "display")
    _timed(ConsoleApp, "refresh_from_client", "refresh")
