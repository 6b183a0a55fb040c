"""The README stays true: its pilot-test example runs, its key table is the console's."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text(encoding="utf-8")


def _block_after(marker: str) -> str:
    match = re.search(rf"<!-- {marker} -->\n```\w+\n(.*?)```", README, re.S)
    assert match, f"no code block after <!-- {marker} --> in README.md"
    return match.group(1)


def test_pilot_example_runs_against_the_emulator(tmp_path: Path) -> None:
    script = tmp_path / "test_bench.py"
    script.write_text(_block_after("readme:pilot-example"), encoding="utf-8")
    env = {**os.environ, "XDG_STATE_HOME": str(tmp_path / "state")}
    result = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", str(script)],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=60,
        env=env,
    )
    assert result.returncode == 0, result.stdout[-2000:] + result.stderr[-2000:]
    assert "1 passed" in result.stdout


def test_key_table_is_the_consoles() -> None:
    from fap_console.tui.keys import markdown_table

    assert markdown_table() in README


def test_ci_runs_the_readme_test_command() -> None:
    out = subprocess.run(
        ["awk", *_ci_awk(), "README.md"], cwd=ROOT, capture_output=True, text=True, check=True
    )
    assert out.stdout.strip() == _block_after("quickstart:test").strip()


def _ci_awk() -> list[str]:
    ci = (ROOT / ".ci" / "run").read_text(encoding="utf-8")
    match = re.search(r"awk '([^']*)' README.md", ci)
    assert match, ".ci/run no longer reads its command from README.md"
    return [match.group(1)]


def test_screenshot_exists() -> None:
    assert "docs/screenshot.svg" in README
    assert (ROOT / "docs" / "screenshot.svg").is_file()
