"""Fault containment for the UI: an unhandled exception ends the console at the failsafe.

Textual ends an app on any exception a widget's render, an action, a timer or a
message handler lets out, and prints a traceback after restoring the terminal.
The console goes to the failsafe first (before the terminal is restored: the
client's link thread does not depend on the UI), keeps the traceback in a crash
file, and exits 70 (EX_SOFTWARE) with one line on stderr that names the file.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from ..link.crash import CRASH_EXIT, crash_line, write_crash_file
from ..state import ArmState
from .textual_compat import keep_for_run_test

if TYPE_CHECKING:
    from .app import ConsoleApp


def contain(app: ConsoleApp, error: BaseException) -> None:
    """Failsafe, crash file, exit 70; `app.crash_message` is the line to print at exit."""
    if app.crash_message is not None:
        return  # a second error on the way out: the first one is the story
    try:
        armed = app.client.snapshot().arm is ArmState.ARMED
    except Exception:  # noqa: BLE001 - whatever broke, the failsafe goes out below
        armed = True
    try:
        outcome = app.close_session()
        if outcome:
            failsafe = outcome
        elif armed:
            failsafe = "failsafe sent (not confirmed)"
        else:
            failsafe = "not armed, no failsafe needed"
    except Exception as close_error:  # noqa: BLE001
        failsafe = f"failsafe may not have gone out ({type(close_error).__name__}: {close_error})"
    path = write_crash_file("console", error)
    app.crash_message = "fap-console: " + crash_line("console", path, failsafe)
    app.exit(return_code=CRASH_EXIT)
    keep_for_run_test(app, error)
    app.panic()  # ends the app now, with no traceback on the screen: the file has it
