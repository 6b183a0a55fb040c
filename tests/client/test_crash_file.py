"""Crash files: written under the state directory, or the temp dir when that fails."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from fap_console.link.crash import crash_line, crashes_dir, write_crash_file


def _raised() -> BaseException:
    try:
        raise RuntimeError("decoder exploded")
    except RuntimeError as e:
        return e


def test_crash_file_holds_the_traceback(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("XDG_STATE_HOME", str(tmp_path))
    path = write_crash_file("link thread", _raised())
    assert path is not None and path.parent == crashes_dir()
    text = path.read_text()
    assert "internal error in the link thread" in text
    assert "RuntimeError: decoder exploded" in text
    assert "_raised" in text  # the frame where it was raised


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes anywhere")
def test_read_only_state_dir_falls_back(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    tmp_path.chmod(0o500)
    monkeypatch.setenv("XDG_STATE_HOME", str(tmp_path))
    path = write_crash_file("console", _raised())
    assert path is not None and not path.is_relative_to(tmp_path)


def test_state_dir_that_is_a_file_falls_back(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    blocker = tmp_path / "state"
    blocker.write_text("not a directory")
    monkeypatch.setenv("XDG_STATE_HOME", str(blocker))
    path = write_crash_file("console", _raised())
    assert path is not None and path.exists() and not path.is_relative_to(blocker)


def test_crash_line_names_the_file_or_says_none() -> None:
    assert crash_line("link thread", Path("/x/c.txt")) == (
        "internal error in the link thread: failsafe sent (not confirmed); details in /x/c.txt"
    )
    assert "no crash file could be written" in crash_line("console", None)
