"""Capture files: writer/reader round trip, bad lines reported by line number, default place."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st
from waiting import DEADLINE

from fap_console.capture import (
    CaptureWriter,
    captures_dir,
    default_capture_path,
    encode_record,
    parse_record,
    read_capture,
    state_dir,
)
from fap_console.errors import CaptureError

records = st.lists(
    st.tuples(
        st.floats(min_value=0, max_value=4e9, allow_nan=False),
        st.sampled_from(["tx", "rx"]),
        st.binary(max_size=64),
    ),
    max_size=30,
)


@given(records)
def test_every_record_written_is_read_back_in_order(tmp_path_factory, recs) -> None:
    path = tmp_path_factory.mktemp("cap") / "c.jsonl"
    w = CaptureWriter(path)
    for t, d, data in recs:
        w.write(t, d, data)
    w.close()
    got = [(r.t, r.dir, r.data) for r in read_capture(path)]
    assert got == [(round(t, 6), d, data) for t, d, data in recs]


def test_lines_are_on_disk_before_close(tmp_path: Path) -> None:
    path = tmp_path / "c.jsonl"
    w = CaptureWriter(path)
    w.write(1.5, "tx", b"\x00\x3a\xaa", frame="SetServo")
    line = path.read_text()  # read while the writer is still open
    assert json.loads(line) == {"t": 1.5, "dir": "tx", "hex": "003aaa", "frame": "SetServo"}
    w.close()


@pytest.mark.parametrize(
    "line, why",
    [
        ("not json", "not a JSON object"),
        ("[1, 2]", "not a JSON object"),
        ('{"dir": "tx", "hex": "00"}', '"t" must be a number'),
        ('{"t": 1, "dir": "up", "hex": "00"}', '"dir" must be "tx" or "rx"'),
        ('{"t": 1, "dir": "rx", "hex": "0g"}', '"hex" is not hex digits'),
        ('{"t": 1, "dir": "rx"}', '"hex" must be a string'),
        ('{"t": 1, "dir": "rx", "hex": "00', "not a JSON object"),
    ],
)
def test_a_bad_line_is_reported_with_file_and_line_number(
    tmp_path: Path, line: str, why: str
) -> None:
    path = tmp_path / "c.jsonl"
    path.write_text(encode_record(1.0, "tx", b"\x00\x01\xaa") + "\n\n" + line + "\n")
    it = read_capture(path)
    assert next(it).data == b"\x00\x01\xaa"
    with pytest.raises(CaptureError) as e:
        next(it)
    msg = str(e.value)
    assert msg.startswith(f"{path}:3: ") and why in msg and "\n" not in msg


def test_extra_keys_are_kept() -> None:
    r = parse_record('{"t": 2, "dir": "rx", "hex": "ff", "note": "x"}', 7)
    assert (r.t, r.dir, r.data, r.line, r.extra) == (2.0, "rx", b"\xff", 7, {"note": "x"})


def test_missing_and_unwritable_files_are_one_line_errors(tmp_path: Path) -> None:
    with pytest.raises(CaptureError, match="cannot read capture file"):
        list(read_capture(tmp_path / "nope.jsonl"))
    blocker = tmp_path / "file"
    blocker.write_text("")
    with pytest.raises(CaptureError, match="--no-record"):
        CaptureWriter(blocker / "sub" / "c.jsonl")


def test_binary_file_is_not_a_capture(tmp_path: Path) -> None:
    path = tmp_path / "c.bin"
    path.write_bytes(b"\xff\xfe\x00garbage")
    with pytest.raises(CaptureError, match="not a capture file"):
        list(read_capture(path))


def test_default_place_is_under_xdg_state_home(_isolated_state_dir: Path) -> None:
    assert captures_dir() == _isolated_state_dir / "fap-console" / "captures"
    p = default_capture_path("fapemu://bench?baud=0", 0.0)
    assert p.parent == captures_dir() and p.suffix == ".jsonl" and "fapemu-bench" in p.name


def test_relative_xdg_state_home_is_ignored(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("XDG_STATE_HOME", "relative/dir")
    assert captures_dir() == Path.home() / ".local" / "state" / "fap-console" / "captures"


def _state_dir_in_a_fresh_process(env: dict[str, str]) -> Path:
    """`state_dir()` as a new console process with `env` sees it (nothing cached)."""
    code = "from fap_console.capture import state_dir; print(state_dir())"
    done = subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=60
    )
    assert done.returncode == 0, done.stderr
    return Path(done.stdout.strip())


@pytest.mark.skipif(sys.platform != "linux", reason="XDG is the Linux convention")
def test_xdg_state_home_is_honoured(tmp_path: Path) -> None:
    env = {**os.environ, "XDG_STATE_HOME": str(tmp_path / "state")}
    assert _state_dir_in_a_fresh_process(env) == tmp_path / "state" / "fap-console"


@pytest.mark.skipif(os.name != "posix", reason="HOME is the POSIX convention")
@pytest.mark.parametrize("home", ["", "relative/home"])
def test_an_empty_or_relative_home_counts_as_unset(home: str) -> None:
    import pwd

    env = {k: v for k, v in os.environ.items() if not k.startswith("XDG_")}
    env["HOME"] = home
    got = _state_dir_in_a_fresh_process(env)
    assert not str(got).startswith("/.local")  # what HOME="" gave before
    assert got.is_absolute()
    real_home = Path(pwd.getpwuid(os.getuid()).pw_dir)
    assert got.parts[-1] == "fap-console" and got.is_relative_to(real_home)


def test_no_home_at_all_falls_back_to_a_private_temporary_directory(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    import platformdirs

    def no_home(*args: object, **kwargs: object) -> str:
        raise RuntimeError("could not determine the home directory")  # as platformdirs says

    monkeypatch.setattr(platformdirs, "user_state_dir", no_home)
    got = state_dir()
    assert got.parent == Path(tempfile.gettempdir()) and got.name.startswith("fap-console-")


def test_a_lazy_writer_creates_the_file_with_its_first_record(tmp_path: Path) -> None:
    path = tmp_path / "sub" / "c.jsonl"
    w = CaptureWriter(path, lazy=True)
    assert path.parent.is_dir() and not path.exists()
    w.write(1.0, "rx", b"\xff")
    assert [r.data for r in read_capture(path)] == [b"\xff"]
    w.close()
    CaptureWriter(tmp_path / "never.jsonl", lazy=True).close()
    assert not (tmp_path / "never.jsonl").exists()
    CaptureWriter(tmp_path / "eager.jsonl").close(5.0)
    # Not lazy: made at once, and closed cleanly with nothing in it.
    lines = [json.loads(line) for line in (tmp_path / "eager.jsonl").read_text().splitlines()]
    assert [{k: v for k, v in o.items() if k != "summary"} for o in lines] == [
        {"t": 5.0, "dir": "rx", "hex": "", "end": "closed", "records": 0}
    ]
    assert list(read_capture(tmp_path / "eager.jsonl")) == []


def test_a_directory_is_not_a_capture_file(tmp_path: Path) -> None:
    for lazy in (False, True):
        with pytest.raises(CaptureError, match="is a directory"):
            CaptureWriter(tmp_path, lazy=lazy)


@pytest.mark.parametrize("port", ["nosuch://x", "/nonexistent/ttyUSB9", "{tmp}"])
def test_a_run_that_never_opens_its_port_leaves_no_capture(
    tmp_path: Path, _isolated_state_dir: Path, port: str
) -> None:
    from fap_console.client import BoardClient
    from fap_console.config import ConsoleConfig
    from fap_console.state import LinkState

    port = port.format(tmp=tmp_path)  # a directory is no serial port
    client = BoardClient(port, ConsoleConfig(poll_hz=0), reconnect=False)
    client.start()
    try:
        client.wait_for(lambda s: s.link is LinkState.DISCONNECTED, DEADLINE)
    finally:
        client.close()
    assert client.capture_path is not None
    assert not client.capture_path.exists()
    assert list(captures_dir().glob("*")) == []


def test_a_write_to_a_full_disk_stops_the_capture_without_raising() -> None:
    w = CaptureWriter("/dev/full", lazy=True)  # ENOSPC on every write, even for root
    w.write(1.0, "tx", b"\x00\x80\xaa")
    w.write(2.0, "rx", b"\x00\x80\xaa")  # ignored: the capture has stopped
    w.close()
    assert w.records == 0 and w.failure is not None
    assert w.failure.reason == "no space left"
    assert w.failure.message == (
        "capture failed: cannot write /dev/full: No space left on device; nothing was recorded"
    )


def test_a_path_under_a_regular_file_is_not_a_directory(tmp_path: Path) -> None:
    from fap_console.capture import CaptureUnwritable

    blocker = tmp_path / "file"
    blocker.write_text("")
    for path in (blocker / "c.jsonl", blocker / "sub" / "c.jsonl"):  # EEXIST, ENOTDIR
        with pytest.raises(CaptureUnwritable) as e:
            CaptureWriter(path, lazy=True)
        assert e.value.failure.reason == "not a directory"
        assert str(e.value).startswith(f"capture off: cannot create capture file {path}: ")


def test_a_clean_close_ends_the_file_with_a_closing_record_old_readers_skip(
    tmp_path: Path,
) -> None:
    path = tmp_path / "c.jsonl"
    w = CaptureWriter(path, lazy=True)
    w.write(1.0, "tx", b"\x00\x80\xaa")
    w.write(1.006, "rx", b"\x00\x80\xaa")
    w.close(2.0)
    w.close(3.0)  # idempotent: one closing record
    last = path.read_text().splitlines()[-1]
    closing = json.loads(last)
    summary = closing.pop("summary")
    assert closing == {"t": 2.0, "dir": "rx", "hex": "", "end": "closed", "records": 2}
    # The session in brief, for `captures`: what the writer saw (no client: no counts).
    assert summary == {
        "start": 1.0, "end": 1.006, "port": "", "link_losses": 0,
        "armed": {"times": 0, "seconds": 0.0}, "bytes": len(path.read_bytes()) - len(last) - 1,
    }  # fmt: skip
    # A reader of the plain record format takes it as zero bytes received.
    old = parse_record(last)
    assert (old.dir, old.data) == ("rx", b"")
    assert [r.data for r in read_capture(path)] == [b"\x00\x80\xaa", b"\x00\x80\xaa"]


def test_a_client_whose_capture_fails_counts_a_console_problem_not_a_board_error() -> None:
    from fap_console.client import BoardClient
    from fap_console.config import ConsoleConfig
    from fap_console.events import Problem
    from fap_console.protocol import ReadIn
    from fap_console.state import ErrorKind

    client = BoardClient(
        "fapemu://?baud=0", ConsoleConfig(poll_hz=0), record="/dev/full", reconnect=False
    )
    client.start()
    try:
        assert client.request(ReadIn(0)).encode() == b"\x04\x00\xaa"  # the board still answers
        snap = client.wait_for(lambda s: s.capture_failed is not None, DEADLINE)
    finally:
        client.close()
    assert snap.capture_failed == "no space left" and snap.capture_path == "/dev/full"
    assert snap.counters.errors == {ErrorKind.CONSOLE: 1}
    problems = [e for e in client.events_since(0)[1] if isinstance(e, Problem)]
    kinds = [p.kind for p in problems]  # (closing the port adds a disconnect)
    assert kinds.count(ErrorKind.CONSOLE) == 1 and ErrorKind.GENERAL not in kinds
    assert client.capture_failure is not None and client.capture_records == 0
