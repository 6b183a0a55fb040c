"""load_config: the example file, every kind of bad file, and the CLI's one-line report."""

from __future__ import annotations

from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st

from fap_console.cli import main
from fap_console.config import ConfigError, ConsoleConfig, ServoConfig, load_config
from fap_console.protocol import ServoRange

EXAMPLE = Path(__file__).parents[2] / "docs" / "example-config.toml"


def write(tmp_path: Path, text: str | bytes) -> Path:
    path = tmp_path / "console.toml"
    if isinstance(text, bytes):
        path.write_bytes(text)
    else:
        path.write_text(text)
    return path


def test_the_shipped_example_loads_as_the_defaults_plus_its_port() -> None:
    config = load_config(EXAMPLE)
    assert config == ConsoleConfig(port="fapemu://")


def test_the_dead_man_is_read_from_the_file_and_0_turns_it_off(tmp_path: Path) -> None:
    assert ConsoleConfig().deadman == 120
    assert load_config(write(tmp_path, "deadman = 30\n")).deadman == 30
    assert load_config(write(tmp_path, "deadman = 0\n")).deadman == 0


def test_a_file_sets_only_what_it_names(tmp_path: Path) -> None:
    path = write(
        tmp_path,
        'port = "/dev/ttyUSB1"\nbaud = 19200\nwindow = 2\n'
        '[servo.2]\nname = "pitch"\nlow = -30\nhigh = 30.5\n'
        "[servo.3]\nfailsafe = 10\n",
    )
    config = load_config(path)
    assert config.port == "/dev/ttyUSB1"
    assert (config.baud, config.window, config.poll_hz) == (19200, 2, 10.0)
    assert config.servos[1] == ServoConfig("pitch", ServoRange(-30.0, 30.5), 128)
    assert config.servos[2] == ServoConfig("throttle", failsafe=10)
    assert config.servos[0] == ConsoleConfig().servos[0]


BAD = [
    # (file text, line, key, words in the message)
    ("baud = \n", 1, "baud", "not valid TOML"),
    ('port = "x"\n[servo.1\n', 2, None, "not valid TOML"),
    ("prot = 1\n", 1, "prot", "unknown key"),
    ("[servo.1]\ncolour = 'red'\n", 2, "servo.1.colour", "unknown key"),
    ("[servo.5]\nname = 'x'\n", 1, "servo.5", "numbered 1-4"),
    ("\n\n[servo.1]\nname = 'a'\nfailsafe = 300\n", 5, "servo.1.failsafe", "0-255"),
    ("[servo]\n1 = { name = 'a', failsafe = 'x' }\n", 2, "servo.1.failsafe", "integer"),
    ("window = true\n", 1, "window", "integer"),
    ("window = 11\n", 1, "window", "1-10"),
    ("max_in_flight_bytes = 2\n", 1, "max_in_flight_bytes", "3-1024"),
    ("max_in_flight_bytes = 'half'\n", 1, "max_in_flight_bytes", "integer"),
    ("baud = 0\n", 1, "baud", "1-4000000"),
    ("baud = 9600.0\n", 1, "baud", "integer"),
    ("poll_hz = -1\n", 1, "poll_hz", "0-50"),
    ("poll_hz = 'fast'\n", 1, "poll_hz", "number"),
    ("probe_hz = 5\n", 1, "probe_hz", "at most 2"),
    ("deadman = -1\n", 1, "deadman", "0-86400"),
    ("deadman = 'long'\n", 1, "deadman", "number"),
    ("deadman = inf\n", 1, "deadman", "0-86400"),
    ("port = ''\n", 1, "port", "device path"),
    ("port = 5\n", 1, "port", "device path"),
    ("servo = 3\n", 1, "servo", "tables"),
    ("[servo.1]\nlow = 70\n[servo.2]\nhigh = 20\nlow = 20\n", 4, "servo.2.high", "different ends"),
    ("servo.3.low = 80\nservo.3.high = 80\n", 2, "servo.3.high", "different ends"),
    ("# servos\n\n[servos.3]\nname = 'x'\n", 3, "servos", "unknown key"),
    ("servos.3.name = 'x'\n", 1, "servos", "unknown key"),
    ("[servo.3]\nname = 'x'\n[servo.5]\nlow = 1\n", 3, "servo.5", "numbered 1-4"),
    ("[servo.1]\nlow = nan\n", 2, "servo.1.low", "-360-360"),
    ("[servo.2]\nname = 'rudder'\n", 2, "servo.2.name", "already servo 1"),
    ("[servo.1]\nname = 'elevator'\n", 2, "servo.1.name", "already servo 2"),
    ("[servo.4]\nname = 'a very long servo name'\n", 2, "servo.4.name", "1-16 characters"),
]


@pytest.mark.parametrize(("text", "line", "key", "words"), BAD)
def test_a_bad_file_names_the_file_line_and_key(
    tmp_path: Path, text: str, line: int, key: str | None, words: str
) -> None:
    path = write(tmp_path, text)
    with pytest.raises(ConfigError) as caught:
        load_config(path)
    e = caught.value
    assert (e.line, e.key) == (line, key)
    message = str(e)
    assert "\n" not in message
    assert str(path) in message
    assert f"line {line}" in message
    if key:
        assert key in message
    assert words in message


def test_missing_unreadable_and_binary_files(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="no such file"):
        load_config(tmp_path / "absent.toml")
    with pytest.raises(ConfigError, match="directory"):
        load_config(tmp_path)
    with pytest.raises(ConfigError, match="not UTF-8"):
        load_config(write(tmp_path, b"port = 1\n\xff\xfe\n"))


def test_nothing_is_half_applied(tmp_path: Path) -> None:
    """A file with good keys before a bad one yields no config at all, and the base is untouched."""
    base = ConsoleConfig()
    path = write(tmp_path, "baud = 19200\n[servo.1]\nname = 'yaw'\nfailsafe = -1\n")
    with pytest.raises(ConfigError):
        load_config(path, base)
    assert base == ConsoleConfig()


names = st.text(alphabet=st.characters(categories=["L", "N"]), min_size=1, max_size=16)
angles = st.floats(-360, 360, allow_nan=False).map(lambda a: round(a, 3))


@given(
    servo=st.integers(1, 4),
    name=names,
    low=angles,
    span=st.floats(-100, 100).map(lambda a: round(a, 2)),  # below 0: a reversed servo
    failsafe=st.integers(0, 255),
    window=st.integers(1, 8),
)
def test_any_valid_servo_table_is_read_back_exactly(
    tmp_path_factory: pytest.TempPathFactory,
    servo: int,
    name: str,
    low: float,
    span: float,
    failsafe: int,
    window: int,
) -> None:
    high = low + span
    if abs(high) > 360 or low == high:
        return
    others = {s.name for i, s in enumerate(ConsoleConfig().servos) if i != servo - 1}
    if name in others:
        return
    path = tmp_path_factory.mktemp("cfg") / "c.toml"
    path.write_text(
        f'window = {window}\n[servo.{servo}]\nname = "{name}"\n'
        f"low = {low!r}\nhigh = {high!r}\nfailsafe = {failsafe}\n",
        encoding="utf-8",
    )
    config = load_config(path)
    assert config.window == window
    assert config.servos[servo - 1] == ServoConfig(name, ServoRange(low, high), failsafe)


@given(st.text(max_size=200))
def test_any_text_gives_a_config_or_a_one_line_config_error(
    tmp_path_factory: pytest.TempPathFactory, text: str
) -> None:
    path = tmp_path_factory.mktemp("cfg") / "c.toml"
    path.write_text(text, encoding="utf-8", errors="surrogatepass")
    try:
        load_config(path)
    except ConfigError as e:
        assert "\n" not in str(e)
        assert str(path) in str(e)


_VALUES = st.sampled_from(["5", "'x'", "true", "1.5", "-3", "999", "''", "[1]", "{ a = 1 }"])
_TOP = st.sampled_from(["port", "baud", "poll_hz", "window", "probe_hz", "servo", "servos"])
_SERVO = st.sampled_from(["1", "2", "3", "4", "5", "x"])
_SERVO_KEY = st.sampled_from(["name", "low", "high", "failsafe", "colour"])
_LINES = st.one_of(
    st.builds("{} = {}".format, _TOP, _VALUES),
    st.builds("servo.{}.{} = {}".format, _SERVO, _SERVO_KEY, _VALUES),
    st.builds("servos.{}.{} = {}".format, _SERVO, _SERVO_KEY, _VALUES),
    st.builds(
        "[{}.{}]\n{} = {}".format, st.sampled_from(["servo", "servos"]), _SERVO, _SERVO_KEY, _VALUES
    ),
)


@given(st.lists(_LINES, max_size=6))
def test_every_error_in_a_config_file_has_a_line_number(
    tmp_path_factory: pytest.TempPathFactory, lines: list[str]
) -> None:
    path = tmp_path_factory.mktemp("cfg") / "c.toml"
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    try:
        load_config(path)
    except ConfigError as e:
        assert e.line is not None, str(e)
        assert f", line {e.line}" in str(e)


def test_a_reversed_servo_maps_0_to_low(tmp_path: Path) -> None:
    config = load_config(write(tmp_path, "[servo.1]\nlow = 80\nhigh = 20\n"))
    r = config.servos[0].range
    assert (r.angle(0), r.angle(255)) == (80, 20)
    assert r.value(80) == 0 and r.value(20) == 255


def test_the_cli_reports_a_bad_config_in_one_line_and_exits_1(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = write(tmp_path, "[servo.2]\nfailsafe = 999\n")
    assert main(["--config", str(path), "read", "--port", "fapemu://?baud=0"]) == 1
    out, err = capsys.readouterr()
    assert out == ""
    assert (
        err
        == f"fap-console: bad config {path}, line 2, key servo.2.failsafe: must be 0-255, got 999\n"
    )
