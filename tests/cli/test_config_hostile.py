"""Hostile config files: control characters in displayed strings, files that are not files,
files too big to be a config, and a BOM (which is fine)."""

from __future__ import annotations

import os
import subprocess
import sys
import threading
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st

from fap_console import display_text
from fap_console.cli import main
from fap_console.config import MAX_CONFIG_BYTES, ConfigError, load_config


def write(tmp_path: Path, text: str | bytes) -> Path:
    path = tmp_path / "console.toml"
    if isinstance(text, bytes):
        path.write_bytes(text)
    else:
        path.write_text(text, encoding="utf-8")
    return path


# TOML escapes, as a user would type them: the file itself is plain ASCII.
HOSTILE = [
    ("\\n", "U+000A (newline)"),
    ("\\u001b[31m", "U+001B (escape)"),
    ("\\r", "U+000D (carriage return)"),
    ("\\t", "U+0009 (tab)"),
    ("\\u007f", "U+007F (delete)"),
    ("\\u009b", "U+009B (control sequence introducer)"),
    ("\\u202e", "U+202E (right-to-left override)"),
    ("\\u2066", "U+2066 (left-to-right isolate)"),
    ("\\u200b", "U+200B (zero width space)"),
    ("\\u2028", "U+2028 (line separator)"),
]


@pytest.mark.parametrize(("escape", "named"), HOSTILE)
def test_a_control_character_in_a_servo_name_is_refused_with_file_line_and_key(
    tmp_path: Path, escape: str, named: str
) -> None:
    path = write(tmp_path, f'# servos\n[servo.3]\nname = "ab{escape}c"\n')
    with pytest.raises(ConfigError) as caught:
        load_config(path)
    e = caught.value
    assert (e.line, e.key) == (3, "servo.3.name")
    assert named in str(e)
    assert "character 3" in str(e)
    assert display_text.is_safe(str(e))


@pytest.mark.parametrize(("escape", "named"), HOSTILE[1:])  # a newline at the end is stripped
def test_a_control_character_in_the_port_is_refused(
    tmp_path: Path, escape: str, named: str
) -> None:
    path = write(tmp_path, f'baud = 9600\nport = "fapemu://{escape}x"\n')
    with pytest.raises(ConfigError) as caught:
        load_config(path)
    assert (caught.value.line, caught.value.key) == (2, "port")
    assert named in str(caught.value)


def test_the_cli_says_it_in_one_safe_line_and_reads_nothing(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = write(tmp_path, '[servo.1]\nname = "\\u001b[31mX"\n')
    assert main(["--config", str(path), "read", "--port", "fapemu://?baud=0"]) == 1
    out, err = capsys.readouterr()
    assert out == ""
    assert err == (
        f"fap-console: bad config {path}, line 2, key servo.1.name: must be plain text, "
        "no control characters: '\\x1b[31mX' holds U+001B (escape), character 1\n"
    )


def test_a_quoted_key_or_a_file_name_with_an_escape_is_shown_escaped(tmp_path: Path) -> None:
    path = tmp_path / "a\x1b[2Jb.toml"
    path.write_text('"\\u001b[2J" = 1\n', encoding="utf-8")
    with pytest.raises(ConfigError) as caught:
        load_config(path)
    message = str(caught.value)
    assert "\x1b" not in message
    assert "a\\x1b[2Jb.toml" in message and "key \\x1b[2J" in message


def test_names_in_any_script_are_still_fine(tmp_path: Path) -> None:
    path = write(tmp_path, '[servo.1]\nname = "Höhe ruder"\n[servo.2]\nname = "昇降舵 ✈"\n')
    config = load_config(path)
    assert [s.name for s in config.servos[:2]] == ["Höhe ruder", "昇降舵 ✈"]


_NAMES = (
    st.text(st.characters(exclude_categories=["Cs"]), min_size=1, max_size=16)
    .map(str.strip)
    .filter(lambda n: n and n not in {"rudder", "elevator", "throttle"})
)


@given(_NAMES)
def test_a_name_loads_exactly_when_every_character_shows(
    tmp_path_factory: pytest.TempPathFactory, name: str
) -> None:
    path = tmp_path_factory.mktemp("cfg") / "c.toml"
    quoted = "".join(f"\\U{ord(c):08x}" for c in name)  # any character, as a TOML escape
    path.write_text(f'[servo.4]\nname = "{quoted}"\n', encoding="utf-8")
    try:
        config = load_config(path)
    except ConfigError as e:
        assert not display_text.is_safe(name), str(e)
        assert (e.line, e.key) == (2, "servo.4.name")
        assert display_text.is_safe(str(e))
    else:
        assert display_text.is_safe(name)
        assert config.servos[3].name == name


# -- files that are not config files -------------------------------------------------------
def test_a_utf8_bom_is_accepted(tmp_path: Path) -> None:
    path = write(tmp_path, b'\xef\xbb\xbf[servo.1]\nname = "yaw"\n')
    assert load_config(path).servos[0].name == "yaw"


def test_a_directory_is_refused(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="is a directory, not a file"):
        load_config(tmp_path)


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="POSIX FIFOs")
def test_a_fifo_is_refused_at_once_not_waited_on(tmp_path: Path) -> None:
    fifo = tmp_path / "config.toml"
    os.mkfifo(fifo)
    outcome: list[BaseException | None] = []

    def load() -> None:
        try:
            load_config(fifo)
            outcome.append(None)
        except BaseException as e:  # noqa: BLE001 - handed to the test thread
            outcome.append(e)

    # A reader of a FIFO with no writer blocks in open(); a daemon thread cannot hang the run.
    thread = threading.Thread(target=load, daemon=True)
    thread.start()
    thread.join(timeout=10)
    if thread.is_alive():
        # Unblock the reader so the thread ends, then fail.
        with open(fifo, "wb"):
            pass
        pytest.fail("load_config blocked on a FIFO")
    assert isinstance(outcome[0], ConfigError)
    assert "is a pipe (FIFO), not a file" in str(outcome[0])


@pytest.mark.skipif(not Path("/dev/zero").exists(), reason="needs /dev/zero")
def test_dev_zero_is_refused_at_once(tmp_path: Path) -> None:
    # In a child with its memory capped: a reader that never stops dies of MemoryError
    # in a second instead of taking the machine's memory.
    code = (
        "import resource, sys\n"
        "resource.setrlimit(resource.RLIMIT_AS, (1 << 30, 1 << 30))\n"
        "from fap_console.cli import main\n"
        "sys.exit(main(['--config', '/dev/zero', 'read', '--port', 'fapemu://?baud=0']))\n"
    )
    done = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=60, cwd=tmp_path
    )
    assert done.returncode == 1, done.stderr
    assert done.stderr == ("fap-console: bad config /dev/zero: is a character device, not a file\n")


def test_a_file_over_a_megabyte_is_refused_without_parsing_it(tmp_path: Path) -> None:
    path = write(tmp_path, b"# " + b"x" * MAX_CONFIG_BYTES + b"\n")
    with pytest.raises(ConfigError, match=r"over the 1,000,000-byte limit"):
        load_config(path)
    at_limit = write(tmp_path, b"#" * (MAX_CONFIG_BYTES - 1) + b"\n")
    assert load_config(at_limit).baud == 9600


def test_a_port_given_with_a_control_character_is_a_usage_error(
    capsys: pytest.CaptureFixture[str],
) -> None:
    assert main(["read", "--port", "fapemu://\x1b[31m"]) == 2
    out, err = capsys.readouterr()
    assert out == ""
    assert "\x1b" not in err and "holds U+001B (escape), character 10" in err
    assert err.count("\n") == 1


def test_a_config_built_in_code_with_a_control_character_in_a_name_is_refused() -> None:
    from fap_console.config import ConsoleConfig, ServoConfig

    with pytest.raises(ValueError, match=r"servo 2's name 'a\\nb' holds U\+000A"):
        ConsoleConfig(servos=(ServoConfig("a"), ServoConfig("a\nb"), *ConsoleConfig().servos[2:]))
