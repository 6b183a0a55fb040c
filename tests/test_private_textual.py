"""No module but tui/textual_compat.py touches textual's private names (issue 8): an
upgrade of textual must be able to break the console in one place only, loudly."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1] / "fap_console"
COMPAT = ROOT / "tui" / "textual_compat.py"

PRIVATE_IMPORT = re.compile(r"^\s*(from|import)\s+textual(\.\w+)*\._\w*", re.M)
"""`from textual._compositor import ...`, `import textual._wait`."""
PRIVATE_ATTRIBUTE = re.compile(
    r"\.(_compositor|_line_cache|_start_line|_widest_line_width|_driver|_styles_cache"
    r"|_dirty_widgets|_dirty_regions|_repaint_regions|_layout_required|_repaint_required"
    r"|_render_cache|_deferred_renders|_size_known|_exchange_repaint_regions"
    r"|_exception|_exception_event|_timers)\b"
)
"""Private attributes of textual's App, Screen, Widget and RichLog that a view might reach."""
TEXTUAL_HOOKS = re.compile(
    r"def (bindings_changed|render_partial_update|render_segments|_handle_exception)\b"
)
"""Undocumented textual methods a subclass would override."""


def _offenders(pattern: re.Pattern[str]) -> list[str]:
    found = []
    for path in sorted(ROOT.rglob("*.py")):
        if path == COMPAT:
            continue
        for number, line in enumerate(path.read_text().splitlines(), 1):
            if pattern.search(line):
                found.append(f"{path.relative_to(ROOT.parent)}:{number}: {line.strip()}")
    return found


def test_no_private_textual_import_outside_the_compat_module() -> None:
    assert _offenders(PRIVATE_IMPORT) == []


def test_no_private_textual_attribute_outside_the_compat_module() -> None:
    assert _offenders(PRIVATE_ATTRIBUTE) == []


def test_no_textual_internal_overridden_outside_the_compat_module() -> None:
    assert _offenders(TEXTUAL_HOOKS) == []


def test_the_compat_module_is_what_the_grep_looks_for() -> None:
    # The patterns would pass vacuously if they matched nothing at all.
    text = COMPAT.read_text()
    assert PRIVATE_IMPORT.search(text) or "textual._compositor" in text
    assert PRIVATE_ATTRIBUTE.search(text)
    assert TEXTUAL_HOOKS.search(text)
