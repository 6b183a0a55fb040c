"""The README's screenshot is the console as it is: docs/screenshot.py renders it again, the same
way every time, and a difference means the committed file is stale."""

from __future__ import annotations

import asyncio
import importlib.util
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
SCRIPT = ROOT / "docs" / "screenshot.py"


def test_the_readme_screenshot_is_what_the_console_shows_now() -> None:
    spec = importlib.util.spec_from_file_location("docs_screenshot", SCRIPT)
    assert spec is not None and spec.loader is not None
    screenshot = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(screenshot)
    fresh = asyncio.run(screenshot.render())  # TZ is UTC here (tests/tui/conftest.py)
    committed = (ROOT / "docs" / "screenshot.svg").read_text(encoding="utf-8")
    assert fresh == committed, (
        "docs/screenshot.svg is stale: run `python docs/screenshot.py`, look at it "
        "(rsvg-convert -o /tmp/x.png docs/screenshot.svg) and commit it"
    )
