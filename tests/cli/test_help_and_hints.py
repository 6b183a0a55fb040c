"""--help says what a user needs (captures, exit codes, --baud), and errors point the right way."""

from __future__ import annotations

import socket

import pytest

from fap_console.cli import main
from fap_console.commands.common import port_hint

COMMANDS = ("ports", "send", "fast-write", "read", "sweep", "check", "decode")


def _help(capsys: pytest.CaptureFixture[str], *argv: str) -> str:
    assert main([*argv, "--help"]) == 0
    return capsys.readouterr().out


def test_the_top_level_help_lists_exit_codes_and_the_default_capture(
    capsys: pytest.CaptureFixture[str], tmp_path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("XDG_STATE_HOME", str(tmp_path))
    text = _help(capsys)
    flat = " ".join(text.split())
    for code in ("0 success", "1 a runtime failure", "2 a usage error", "130 interrupted"):
        assert code in flat
    assert "143 SIGTERM" in flat and "129 SIGHUP" in flat
    assert "without --record or --no-record a capture is still written" in flat
    # argparse may wrap the path at a hyphen: compare it with the whitespace gone.
    assert f"{tmp_path}/fap-console/captures/" in "".join(text.split())


@pytest.mark.parametrize("command", ["send", "fast-write", "read", "sweep", "check"])
def test_board_commands_say_baud_does_not_pace_the_emulator(
    capsys: pytest.CaptureFixture[str], command: str
) -> None:
    flat = " ".join(_help(capsys, command).split())
    assert "fapemu:// paces itself at its URL's baud=, not this" in flat
    assert "a capture is still written" in flat


@pytest.mark.parametrize("command", COMMANDS)
def test_every_subcommand_has_help(capsys: pytest.CaptureFixture[str], command: str) -> None:
    assert f"usage: fap-console {command}" in _help(capsys, command)


USAGE = [
    (["fast-write", "--port", "fapemu://", "1", "2", "3", "4"],
     "fap-console fast-write: unrecognized arguments: 4 (see 'fap-console fast-write --help')"),
    (["decode", "--port", "fapemu://", "capture.jsonl"],
     "fap-console decode: takes no --port: it reads a capture file and opens no port "
     "(see 'fap-console decode --help')"),
    (["--port", "fapemu://", "decode", "capture.jsonl"],
     "fap-console: decode takes no --port: it reads a capture file and opens no port"),
    (["ports", "--baud", "9600"],
     "fap-console ports: takes no --baud: it lists this machine's serial ports and opens none "
     "(see 'fap-console ports --help')"),
]  # fmt: skip


@pytest.mark.parametrize(("argv", "line"), USAGE, ids=[" ".join(a) for a, _ in USAGE])
def test_usage_errors_point_at_the_subcommand(
    capsys: pytest.CaptureFixture[str], argv: list[str], line: str
) -> None:
    assert main(argv) == 2
    out, err = capsys.readouterr()
    assert (out, err) == ("", line + "\n")


def test_a_refused_network_connection_asks_whether_the_server_runs(cli) -> None:
    with socket.socket() as s:  # a free port that nothing listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    run = cli("read", "--port", f"socket://127.0.0.1:{port}", "--no-record")
    assert run.code == 1
    line = run.error_line()
    assert "Connection refused" in line
    assert line.endswith("; is the emulator (fap-emulator --tcp) or the server running?")


def test_permission_denied_on_a_plain_file_says_who_may_open_it(tmp_path) -> None:
    # Not a serial device: no group to join, so the line says where to look instead.
    import grp

    from fap_console.link.ports import permission_message

    board = tmp_path / "board"
    board.write_text("")
    board.chmod(0o600)
    group = grp.getgrgid(board.stat().st_gid).gr_name
    assert permission_message(str(board)) == (
        f"permission denied on {board}: {board} is -rw-------, group {group}; "
        f"check who may open it (ls -l {board})"
    )
    assert port_hint("fapemu://", "could not open fapemu://: x") == "could not open fapemu://: x"


@pytest.mark.parametrize(
    ("command", "phrases"),
    [
        ("sweep", ["sent its failsafe value", "--yes", "first safety pilot refusal (0xFE)",
                   "5 frames in a row", "loopback"]),
        ("send", ["no arming", "may still have applied it", "loopback", "0x00-0xFF"]),
        ("fast-write", ["no arming", "may still have applied it", "0x00-0xFF"]),
        ("read", ["in MANUAL, the safety pilot's inputs", "loopback"]),
        ("check", ["failsafe values", "two timeouts in a row", "checked before the board"]),
        ("decode", ["no reply", "cut short", "not a capture"]),
    ],
)  # fmt: skip
def test_each_subcommand_help_says_how_it_behaves(
    capsys: pytest.CaptureFixture[str], command: str, phrases: list[str]
) -> None:
    flat = " ".join(_help(capsys, command).split())
    for phrase in phrases:
        assert phrase in flat, phrase
