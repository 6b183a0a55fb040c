"""Crash files: the traceback of an internal error, kept where the user can find it.

An internal error (a bug in the console, never the board's bytes or a lost link)
ends in the failsafe and a one-line message naming the crash file; the file
holds what a developer needs. Writing it never raises: a crash file that cannot
be written (read-only or full state directory) must not stop the failsafe or
the message, so the caller gets None and says "no crash file".
"""

from __future__ import annotations

import os
import sys
import tempfile
import traceback
from datetime import datetime
from pathlib import Path

from ..capture.records import state_dir

CRASH_EXIT = 70
"""Exit status after an internal error (EX_SOFTWARE in sysexits.h)."""


def crashes_dir() -> Path:
    return state_dir() / "crashes"


def write_crash_file(where: str, error: BaseException, when: float | None = None) -> Path | None:
    """Write `error`'s traceback to a new file; its path, or None if none could be written.

    `where` names the part that failed ("link thread", "console"); it goes into the
    file and its name. Falls back to the system's temporary directory when the
    state directory cannot be written.
    """
    stamp = datetime.fromtimestamp(when) if when is not None else datetime.now()
    slug = "".join(c if c.isalnum() else "-" for c in where).strip("-") or "crash"
    name = f"{stamp.strftime('%Y%m%d-%H%M%S-%f')}-{slug}-{os.getpid()}.txt"
    text = "".join(
        [
            f"fap-console internal error in the {where}\n",
            f"time: {stamp.isoformat()}\n",
            f"python: {sys.version.split()[0]} on {sys.platform}\n",
            f"argv: {' '.join(sys.argv)}\n\n",
            *traceback.format_exception(type(error), error, error.__traceback__),
        ]
    )
    for folder in (crashes_dir(), Path(tempfile.gettempdir()) / "fap-console-crashes"):
        try:
            folder.mkdir(parents=True, exist_ok=True)
            path = folder / name
            with open(path, "x", encoding="utf-8") as f:
                f.write(text)
            return path
        except OSError:
            continue
    return None


def crash_line(
    what: str, path: Path | None, failsafe: str = "failsafe sent (not confirmed)"
) -> str:
    """The one line a user reads: what happened, what went on the wire, where the details are."""
    where = f"details in {path}" if path is not None else "no crash file could be written"
    return f"internal error in the {what}: {failsafe}; {where}"
