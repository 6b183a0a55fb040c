"""docs/safety.md stays true: every test its table names exists."""

from __future__ import annotations

import ast
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TABLE = (ROOT / "docs" / "safety.md").read_text(encoding="utf-8")


def _named_tests() -> list[tuple[str, str]]:
    """(file, Class::test or test) for every `tests/...py::name` and following `::name`."""
    named: list[tuple[str, str]] = []
    current = ""
    for ref in re.findall(r"`((?:tests/\S+?\.py)?::[\w:]+)`", TABLE):
        path, _, name = ref.partition("::")
        current = path or current
        named.append((current, name))
    return named


def _defined(path: str) -> set[str]:
    tree = ast.parse((ROOT / path).read_text(encoding="utf-8"))
    names = set()
    for node in tree.body:
        if isinstance(node, ast.FunctionDef):
            names.add(node.name)
        elif isinstance(node, ast.ClassDef):
            names |= {f"{node.name}::{f.name}" for f in node.body if isinstance(f, ast.FunctionDef)}
    return names


def test_every_test_the_safety_table_names_exists() -> None:
    named = _named_tests()
    assert len(named) > 20
    missing = [f"{p}::{n}" for p, n in named if n not in _defined(p)]
    assert missing == []


def test_every_row_names_its_test() -> None:
    rows = [line for line in TABLE.splitlines() if line.startswith("| ") and ":-" not in line]
    body = [row for row in rows if not row.startswith("| Failure")]
    assert len(body) >= 12
    unnamed = [row[:60] for row in body if "tests/" not in row.rsplit("|", 2)[-2]]
    assert unnamed == []
    assert "(pending)" not in TABLE
