"""The protocol core and the package root stay free of I/O, threads and UI."""

import json
import pkgutil
import subprocess
import sys

FORBIDDEN = ["serial", "textual", "rich", "asyncio", "threading", "socket", "select", "termios"]


def _modules_after(stmt: str) -> set[str]:
    code = f"import sys, json; {stmt}; print(json.dumps(sorted(sys.modules)))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return set(json.loads(out.stdout))


def test_protocol_imports_no_io_thread_or_ui_module() -> None:
    loaded = _modules_after("import fap_console.protocol")
    bad = [m for m in loaded if m.split(".")[0] in FORBIDDEN]
    assert bad == []


def test_every_protocol_module_imports_no_io_thread_or_ui_module() -> None:
    import fap_console.protocol as protocol

    names = sorted(m.name for m in pkgutil.iter_modules(protocol.__path__))
    assert "words" in names
    loaded = _modules_after("; ".join(f"import fap_console.protocol.{n}" for n in names))
    bad = [m for m in loaded if m.split(".")[0] in FORBIDDEN]
    assert bad == []


def test_package_root_is_light() -> None:
    loaded = _modules_after("import fap_console")
    bad = [m for m in loaded if m.split(".")[0] in FORBIDDEN]
    assert bad == []
