"""The product and the emulator type-check: mypy as configured in pyproject.toml."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
# An ignore says why beside it: "# type: ignore[code]  # reason".
_BARE_IGNORE = re.compile(r"#\s*type:\s*ignore(\[[^\]]*\])?\s*$")


def test_mypy_passes_on_the_checkout() -> None:
    result = subprocess.run(
        [sys.executable, "-m", "mypy", "--no-incremental", "--cache-dir", "/dev/null"],
        cwd=ROOT,
        capture_output=True,
        text=True,
    )
    assert result.returncode == 0, result.stdout + result.stderr


def test_every_type_ignore_gives_its_reason() -> None:
    bare = [
        f"{path.relative_to(ROOT)}:{n}"
        for folder in ("fap_console", "emulator")
        for path in sorted((ROOT / folder).rglob("*.py"))
        for n, line in enumerate(path.read_text().splitlines(), start=1)
        if _BARE_IGNORE.search(line)
    ]
    assert not bare, "a '# type: ignore' without a reason beside it: " + ", ".join(bare)
