"""NotACapture says as a value whether the file could be read (issue 17: no decision on the
message's words): `captures` lists a file holding no record as "not a capture file" and one
it could not read with the reason, whatever the path's own words are."""

from __future__ import annotations

from pathlib import Path

import pytest

from fap_console.capture.records import read_capture
from fap_console.errors import CaptureError
from fap_console.replay.source import CaptureSource, NotACapture
from fap_console.replay.summary import summarize


def test_a_file_holding_no_record_is_not_a_capture_and_was_read(tmp_path: Path) -> None:
    path = tmp_path / "notes.jsonl"
    path.write_text("hello\n")
    with pytest.raises(NotACapture) as caught:
        CaptureSource.open(path)
    assert caught.value.unreadable is False
    assert summarize(path).problem == "not a capture file"


def test_a_file_that_cannot_be_read_says_why_even_if_its_name_says_not_a_capture(
    tmp_path: Path,
) -> None:
    path = tmp_path / "not a capture.jsonl"  # gone before it is read
    with pytest.raises(NotACapture) as caught:
        CaptureSource.open(path)
    assert caught.value.unreadable is True
    assert summarize(path).problem == f"no such capture file: {path}"


def test_a_directory_is_not_a_capture(tmp_path: Path) -> None:
    with pytest.raises(NotACapture) as caught:
        CaptureSource.open(tmp_path)
    assert caught.value.unreadable is False
    assert summarize(tmp_path).problem == "not a capture file"


@pytest.mark.parametrize(
    ("data", "said"),
    [
        (b"\xff\xfe{}\n", "{path}: not a capture file (not UTF-8 text)"),
        (
            b'{"t": 1, "dir": "tx", "hex": "00"}\n{"t": \xff}\n',
            "{path}: not a capture file (not UTF-8 text)",
        ),
        (b'{"t": 1, "dir": "tx", "hex": "00"}\n{"t": 1\n', "{path}:2: not a JSON object"),
    ],
    ids=["binary", "binary-line", "bad-json"],
)
def test_reading_a_capture_tells_a_file_of_no_text_from_a_damaged_line(
    tmp_path: Path, data: bytes, said: str
) -> None:
    path = tmp_path / "c.jsonl"
    path.write_bytes(data)
    with pytest.raises(CaptureError) as caught:
        list(read_capture(path))
    assert str(caught.value).startswith(said.format(path=path))
