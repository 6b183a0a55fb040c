"""Files the user names for the console to write, and the one rule for them.

--record, --junit, preflight --report and plot -o all follow it: a folder missing
on the way to the file is made (as `mkdir -p` would, and as pytest's --junitxml
does), so a CI job can name `reports/check.xml` in a fresh checkout. A report or
plot that cannot be written (a file where a folder must be, no permission, the name
of a folder) is refused in one line before a board is touched; a capture that
cannot be written is said in one line and the command goes on without it
(capture.py, which makes its folder the same way; so does the pre-flight report's
folder in preflight/report.py).
"""

from __future__ import annotations

import errno
import os
from pathlib import Path

from ..errors import FapError


class OutputUnwritable(FapError):
    """An output file cannot be written; the message names it and says why (exit 1)."""


def prepare(path: str | os.PathLike[str], what: str) -> Path:
    """Make the folders on the way to `path` and check the file can be written there.

    `what` names the file in the message ("the JUnit report"). Nothing is created
    but the folders; the file is written later by its owner.
    """
    target = Path(path)
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        if target.is_dir():
            raise IsADirectoryError(errno.EISDIR, "it is a directory")
        writable = os.access(target, os.W_OK) if target.exists() else _creatable(target.parent)
        if not writable:
            raise PermissionError(errno.EACCES, "permission denied")
    except OSError as e:
        raise OutputUnwritable(f"cannot write {what} {target}: {_words(e)}") from None
    return target


def _creatable(folder: Path) -> bool:
    return os.access(folder, os.W_OK | os.X_OK)


def _words(error: OSError) -> str:
    if isinstance(error, FileExistsError | NotADirectoryError):
        # mkdir's words for a file standing where a folder on the way must be.
        return "a file is in the way of a folder on its path"
    text = error.strerror or str(error) or type(error).__name__
    return text[:1].lower() + text[1:]
