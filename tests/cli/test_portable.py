"""The console and the emulator run where POSIX names are missing (as on Windows).

The subprocess below removes signal.SIGHUP and signal.SIGQUIT, and makes every
POSIX-only module (termios, fcntl, tty, pty, grp, pwd) fail to import from
`fap_console` and `emulator`. pyserial itself still loads its POSIX backend,
which it needs on this machine; what is checked is that our code never needs
those names on these paths, the TUI's under a headless pilot included.
"""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap
from pathlib import Path

WRAPPER = textwrap.dedent(
    """
    import builtins, runpy, signal, sys

    for name in ("SIGHUP", "SIGQUIT"):
        delattr(signal, name)
    POSIX_ONLY = {"termios", "fcntl", "tty", "pty", "grp", "pwd"}
    real_import = builtins.__import__

    def windows_like_import(name, globals=None, locals=None, fromlist=(), level=0):
        importer = (globals or {}).get("__name__", "")
        ours = importer.split(".")[0] in ("fap_console", "emulator", "__main__")
        if ours and level == 0 and name.split(".")[0] in POSIX_ONLY:
            raise ImportError(f"No module named {name!r} (POSIX-only, removed for this test)")
        return real_import(name, globals, locals, fromlist, level)

    builtins.__import__ = windows_like_import
    module, *sys.argv[1:] = sys.argv[1:]
    sys.argv[0] = module
    if module.endswith(".py"):
        runpy.run_path(module, run_name="__main__")
    else:
        runpy.run_module(module, run_name="__main__", alter_sys=True)
    """
)


def _run(module: str, *args: str, timeout: float = 60) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-c", WRAPPER, module, *args],
        capture_output=True,
        text=True,
        timeout=timeout,
    )


def test_ports_send_and_read_run_without_posix_names() -> None:
    run = _run("fap_console.cli", "ports", "--json")
    assert run.returncode == 0, run.stderr
    assert any(json.loads(line)["emulator"] for line in run.stdout.splitlines())
    run = _run("fap_console.cli", "send", "--port", "fapemu://?baud=0", "--no-record", "1", "77")
    assert run.returncode == 0, run.stderr
    run = _run("fap_console.cli", "read", "--port", "fapemu://?baud=0", "--no-record", "--json")
    assert run.returncode == 0, run.stderr
    assert json.loads(run.stdout.splitlines()[-1])["ok"] is True


def test_the_tcp_emulator_serves_the_console_without_posix_names() -> None:
    emu = subprocess.Popen(
        [sys.executable, "-c", WRAPPER, "emulator", "--tcp", "127.0.0.1:0", "--baud", "0"],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        assert emu.stdout is not None
        url = emu.stdout.readline().strip()
        assert url.startswith("socket://127.0.0.1:"), emu.stderr.read() if emu.stderr else ""
        run = _run("fap_console.cli", "send", "--port", url, "--no-record", "2", "0x40")
        assert run.returncode == 0, run.stderr
        run = _run("fap_console.cli", "read", "--port", url, "--no-record", "--json")
        assert run.returncode == 0, run.stderr
        assert json.loads(run.stdout.splitlines()[-1])["values"][1] == 0x40
    finally:
        emu.kill()
        emu.wait(10)


def test_the_tui_arms_moves_and_stops_without_posix_names() -> None:
    """Headless pilot (portable_tui.py): arm, move servo 1, STOP, as a user would."""
    run = _run(str(Path(__file__).with_name("portable_tui.py")), timeout=120)
    assert run.returncode == 0, run.stderr[-2000:]
    seen = json.loads(run.stdout.splitlines()[-1])
    assert seen["moved"] == seen["failsafe"] + 1
    assert seen["after_stop"] == seen["failsafe"]
