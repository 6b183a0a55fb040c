"""Exit codes that agree: every bad argument is a usage error (2), said before anything starts;
output paths follow one rule (a missing folder is made); a command does not fail on a config
it does not read."""

from __future__ import annotations

import json
import socket
from collections.abc import Iterator
from pathlib import Path

import pytest

from emulator import Board, get_board

BAD_URLS = [
    ("bogus://x", "bad port URL bogus://x: unknown scheme 'bogus'"),
    ("fapemu://?nosuch=1", "bad port URL fapemu://?nosuch=1: bad fapemu URL option: unknown"),
    ("fapemu://?mode=sideways", "mode: expected auto or manual"),
    ("fapemu://bad name", "bad port URL fapemu://bad name: bad fapemu URL"),
    ("socket://localhost", "bad port URL socket://localhost: expected socket://HOST:PORT"),
    ("rfc2217://host:99999", "bad port URL rfc2217://host:99999: expected rfc2217://HOST:PORT"),
]
COMMANDS = [["send", "1", "2"], ["read"], ["sweep", "--servo", "1"], ["check"], ["preflight"]]


@pytest.fixture
def named_board(board_name: str) -> Iterator[Board]:
    yield get_board(board_name)


@pytest.mark.parametrize(("url", "words"), BAD_URLS, ids=[u for u, _ in BAD_URLS])
@pytest.mark.parametrize("command", COMMANDS, ids=[c[0] for c in COMMANDS])
def test_a_port_url_that_can_never_open_is_a_usage_error(
    cli, url: str, words: str, command: list[str]
) -> None:
    run = cli(command[0], "--port", url, "--no-record", *command[1:])
    assert run.code == 2
    assert run.out == ""
    assert words in run.error_line()


@pytest.mark.parametrize(("url", "words"), BAD_URLS[:2])
def test_the_terminal_console_refuses_a_bad_url_the_same_way(cli, url: str, words: str) -> None:
    run = cli("--port", url)
    assert run.code == 2
    assert words in run.error_line()


def test_an_empty_port_is_a_usage_error_too(cli) -> None:
    run = cli("read", "--port", "")
    assert run.code == 2
    assert "argument --port: must be a device path or URL" in run.error_line()


def test_a_bad_url_from_the_config_names_the_file(cli, tmp_path: Path) -> None:
    config = tmp_path / "bench.toml"
    config.write_text('port = "bogus://y"\n', encoding="utf-8")
    run = cli("--config", str(config), "read", "--no-record")
    assert run.code == 2
    assert run.error_line() == (
        f"fap-console: bad port URL bogus://y (the port in {config}): unknown scheme 'bogus' "
        "(use a device path, fapemu://, socket://HOST:PORT, rfc2217://HOST:PORT or loop://)"
    )


def test_with_json_a_bad_url_ends_in_an_ok_false_object(cli) -> None:
    run = cli("read", "--json", "--port", "bogus://x", "--no-record")
    assert run.code == 2
    final = json.loads(run.out.splitlines()[-1])
    assert final["ok"] is False and final["command"] == "read"
    assert run.error_line().endswith(final["error"])


def test_a_good_url_whose_port_will_not_open_is_still_a_runtime_failure(cli) -> None:
    # Bound and not listening: a connection is refused for as long as it is held.
    with socket.socket() as held:
        held.bind(("127.0.0.1", 0))
        port = held.getsockname()[1]
        run = cli("read", "--port", f"socket://127.0.0.1:{port}", "--no-record")
    assert run.code == 1
    assert f"could not open socket://127.0.0.1:{port}" in run.error_line()


@pytest.mark.parametrize("steps", ["", " ", ",", " , "])
def test_preflight_with_no_step_named_is_a_usage_error_and_sends_nothing(
    cli, named_board: Board, steps: str
) -> None:
    run = cli("preflight", "--port", f"{named_board.url}?baud=0", "--no-record", "--steps", steps)
    assert run.code == 2
    assert run.error_line() == "fap-console: --steps: no step given"
    assert named_board.request_mark() == 0


# -- output paths: a folder missing on the way is made -------------------------------------
def test_check_makes_the_junit_reports_folder(cli, tmp_path: Path) -> None:
    junit = tmp_path / "reports" / "ci" / "check.xml"
    run = cli("check", "--port", "fapemu://?baud=0", "--no-record", "--junit", str(junit))
    assert run.code == 0, run.err
    assert junit.read_text(encoding="utf-8").startswith("<?xml")


def test_preflight_makes_the_junit_reports_folder(cli, tmp_path: Path) -> None:
    junit = tmp_path / "reports" / "preflight.xml"
    run = cli(
        "preflight", "--port", "fapemu://?baud=0", "--steps", "link",
        "--report", str(tmp_path / "runs"), "--junit", str(junit),
    )  # fmt: skip
    assert run.code == 0, run.err
    assert "<testsuite" in junit.read_text(encoding="utf-8")


def test_record_makes_the_captures_folder(cli, tmp_path: Path) -> None:
    capture = tmp_path / "captures" / "today" / "read.jsonl"
    run = cli("read", "--port", "fapemu://?baud=0", "--record", str(capture))
    assert run.code == 0, run.err
    assert capture.read_text(encoding="utf-8").count("\n") > 2


def test_plot_makes_the_output_folder(cli, tmp_path: Path) -> None:
    pytest.importorskip("matplotlib")
    capture = tmp_path / "read.jsonl"
    assert cli("read", "--port", "fapemu://?baud=0", "--record", str(capture)).code == 0
    picture = tmp_path / "plots" / "read.svg"
    run = cli("plot", "-o", str(picture), str(capture))
    assert run.code == 0, run.err
    assert picture.read_text(encoding="utf-8").lstrip().startswith("<?xml")


@pytest.mark.parametrize("command", [["check"], ["preflight", "--steps", "link"]])
def test_a_junit_path_through_a_file_fails_before_the_board_is_touched(
    cli, tmp_path: Path, named_board: Board, command: list[str]
) -> None:
    blocker = tmp_path / "notes.txt"
    blocker.write_text("a file, not a folder\n", encoding="utf-8")
    junit = blocker / "check.xml"
    if command[0] == "preflight":
        command = [*command, "--report", str(tmp_path / "runs")]
    port = f"{named_board.url}?baud=0"
    run = cli(*command, "--port", port, "--no-record", "--junit", str(junit))
    assert run.code == 1
    assert run.error_line() == (
        f"fap-console: cannot write the JUnit report {junit}: "
        "a file is in the way of a folder on its path"
    )
    assert named_board.request_mark() == 0


# -- a config a command does not read ------------------------------------------------------
@pytest.mark.parametrize("config", ["/dev/zero", "bad.toml", "missing.toml"])
def test_ports_does_not_fail_on_a_config_it_does_not_read(cli, tmp_path: Path, config: str) -> None:
    if config == "/dev/zero" and not Path(config).exists():
        pytest.skip("needs /dev/zero")
    path = config if config.startswith("/") else str(tmp_path / config)
    if config == "bad.toml":
        Path(path).write_text("port = 5\n", encoding="utf-8")
    for argv in (["--config", path, "ports"], ["ports", "--config", path]):
        run = cli(*argv)
        assert run.code == 0, run.err
        assert "fapemu://" in run.out


def test_a_command_that_reads_the_config_still_refuses_a_bad_one(cli, tmp_path: Path) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text("port = 5\n", encoding="utf-8")
    run = cli("--config", str(bad), "read")
    assert run.code == 1
    assert "bad config" in run.error_line()
