"""A capture that cannot be written, through the real command line: real faults, not mocks.

Disk full from the start is /dev/full (ENOSPC on the first write). Disk full midway is
a real small file system: a 16 KiB tmpfs when this process may mount one (root, as on
CI), and always also a file-size limit (RLIMIT_FSIZE with SIGXFSZ ignored, so a write
past it fails with EFBIG instead of killing the process), which needs no privilege.
An unwritable directory is a path under a regular file: ENOTDIR even for root, whom
chmod does not stop.

Each time the board is still driven and answers, `"ok"` and the exit code say so, and
the failure is said on stderr and in the final JSON object as `capture_error`.
"""

from __future__ import annotations

import json
import os
import resource
import signal
import subprocess
import sys
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

import pytest

FAST = "fapemu://?baud=0"
SWEEP_FRAMES = 767
"""`sweep --servo 1` from failsafe 128: down to 0, up to 255, back to 128, step 1."""


@dataclass
class Done:
    code: int
    out: str
    err: str

    @property
    def final(self) -> dict[str, object]:
        """The command's final JSON object (the last line of stdout)."""
        return json.loads(self.out.splitlines()[-1])


def console(*argv: str, env: dict[str, str] | None = None, limit: int | None = None) -> Done:
    """`fap-console ARGV` in a new process; `limit`: the largest file it may write (bytes)."""

    def small_files() -> None:
        # SIGXFSZ would kill the process at the limit; ignored, the write fails with EFBIG.
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))

    proc = subprocess.run(
        [sys.executable, "-m", "fap_console.cli", *argv],
        capture_output=True,
        text=True,
        timeout=120,
        env={**os.environ, **(env or {})},
        preexec_fn=small_files if limit is not None else None,
    )
    return Done(proc.returncode, proc.stdout, proc.stderr)


def no_capture_line(err: str) -> None:
    assert not [line for line in err.splitlines() if line.startswith("capture: ")], err
    assert "Traceback" not in err


def test_disk_full_from_the_start_says_so_and_the_board_is_still_driven() -> None:
    done = console("send", "--port", FAST, "--record", "/dev/full", "--json", "1", "100")
    assert done.code == 0  # the exit code is about the board: it echoed
    final = done.final
    assert final["ok"] is True and final["reply"] == "0064aa"
    error = final["capture_error"]
    assert isinstance(error, str)
    assert "/dev/full: No space left on device; nothing was recorded" in error
    assert done.err.splitlines() == [f"fap-console: {error}"]
    no_capture_line(done.err)


@pytest.mark.parametrize("where", ["named", "default"])
def test_an_unwritable_capture_directory_leaves_capture_off_and_the_command_runs(
    tmp_path: Path, where: str
) -> None:
    blocker = tmp_path / "a-file"
    blocker.write_text("not a directory")
    if where == "named":
        args, env = ["--record", str(blocker / "sub" / "c.jsonl")], {}
    else:
        args, env = [], {"XDG_STATE_HOME": str(blocker)}
    done = console("read", "--port", FAST, "--json", *args, env=env)
    assert done.code == 0
    final = done.final
    assert final["ok"] is True and final["values"] == [0, 0, 0, 0]
    error = str(final["capture_error"])
    assert error.startswith(f"capture off: cannot create capture file {blocker}/")
    assert ": Not a directory (name another with --record FILE, or --no-record)" in error
    assert done.err.splitlines() == [f"fap-console: {error}"]
    no_capture_line(done.err)


def test_a_failing_command_reports_the_capture_failure_beside_its_own_error() -> None:
    # No board answers a loopback's "echo" honestly: the command fails (exit 1) for the
    # board's sake, and the capture's failure is still said, separately.
    done = console("send", "--port", "loop://", "--record", "/dev/full", "--json", "1", "100")
    assert done.code == 1
    final = done.final
    assert final["ok"] is False and "loopback" in str(final["error"])
    assert "nothing was recorded" in str(final["capture_error"])
    assert f"fap-console: {final['capture_error']}" in done.err.splitlines()


@dataclass
class SmallDisk:
    """A place to write a capture that fills up after a few hundred records."""

    directory: Path
    strerror: str
    limit: int | None = None
    """The per-file size limit to run the console with (RLIMIT_FSIZE), if that is the fault."""


SIZE = 16 * 1024


@pytest.fixture(params=["tmpfs", "rlimit"])
def small_disk(request: pytest.FixtureRequest, tmp_path: Path) -> Iterator[SmallDisk]:
    if request.param == "rlimit":
        yield SmallDisk(tmp_path, "File too large", limit=SIZE)
        return
    mount = tmp_path / "small"
    mount.mkdir()
    made = subprocess.run(
        ["mount", "-t", "tmpfs", "-o", f"size={SIZE}", "tmpfs", str(mount)],
        capture_output=True,
        text=True,
    )
    if made.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here ({made.stderr.strip()}); rlimit covers it")
    try:
        yield SmallDisk(mount, "No space left on device")
    finally:
        subprocess.run(["umount", str(mount)], check=True)


def test_disk_full_midway_through_a_sweep_is_said_and_decode_tells_the_truth(
    small_disk: SmallDisk, cli: Callable[..., object]
) -> None:
    path = small_disk.directory / "sweep.jsonl"
    done = console(
        "sweep", "--port", FAST, "--servo", "1", "--record", str(path), "--json",
        limit=small_disk.limit,
    )  # fmt: skip
    assert done.code == 0  # every frame verified: the board did its part
    final = done.final
    assert final["ok"] is True and final["verified"] == SWEEP_FRAMES
    assert final["errors"] == {}  # the link's errors; the capture's is capture_error
    error = str(final["capture_error"])
    assert f"cannot write {path}: {small_disk.strerror}; the file holds only the first " in error
    assert error.startswith("capture stopped at ")
    assert done.err.splitlines() == [f"fap-console: {error}"]
    no_capture_line(done.err)
    kept = int(error.rsplit("first ", 1)[1].split()[0])
    assert 100 < kept < 2 * SWEEP_FRAMES  # part of the sweep, not all of it
    assert path.read_bytes().count(b"\n") == kept  # what it says the file holds

    decoded = cli("decode", "--json", str(path))
    assert decoded.code == 0  # type: ignore[attr-defined]
    records = [json.loads(line) for line in decoded.out.splitlines()]  # type: ignore[attr-defined]
    summary = records[-1]
    # The emulator answered every frame: nothing may be called unanswered.
    assert summary["no_reply"] == 0
    assert summary["closed"] is False
    assert [r["line"] for r in records if r["kind"] == "ended_early"] == [kept]
    text = cli("decode", str(path)).out  # type: ignore[attr-defined]
    assert "no reply to" not in text
    assert "killed while writing it" not in text  # a possible reason, never the claim
    assert summary["skipped_bytes"] == {"tx": 0, "rx": 0}  # a reply cut short is no garbage
    assert "no closing record (the run was killed, the disk filled up, or it is still" in text
