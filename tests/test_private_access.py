"""No module reaches into another's private names (issue 17): `x._name` only where `x` is
`self` or `cls`, so each part is used through the small public interface it offers
(textual's privates have their one home, tui/textual_compat.py: test_private_textual.py)."""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1] / "fap_console"
COMPAT = ROOT / "tui" / "textual_compat.py"

PUBLIC_BY_CONVENTION = frozenset({"_replace", "_asdict", "_fields", "_make"})
"""NamedTuple's public API, underscored so as not to clash with field names."""
STDLIB = frozenset({("os", "_exit")})
"""Names the standard library documents as public, with an underscore."""


def reach_ins(source: str) -> list[tuple[int, str]]:
    """(line, `x._name`) for every attribute access to a private name of something that
    is not `self`, `cls` or `super()`."""
    found = []
    for node in ast.walk(ast.parse(source)):
        if not isinstance(node, ast.Attribute):
            continue
        name = node.attr
        if not name.startswith("_") or name.startswith("__") or name in PUBLIC_BY_CONVENTION:
            continue
        owner = node.value
        if isinstance(owner, ast.Name) and (
            owner.id in ("self", "cls") or (owner.id, name) in STDLIB
        ):
            continue
        if isinstance(owner, ast.Call) and getattr(owner.func, "id", None) == "super":
            continue
        found.append((node.lineno, f"{ast.unparse(owner)}.{name}"))
    return sorted(found)


def test_no_module_reaches_into_another_s_privates() -> None:
    offenders = [
        f"{path.relative_to(ROOT.parent)}:{line}: {what}"
        for path in sorted(ROOT.rglob("*.py"))
        if path != COMPAT
        for line, what in reach_ins(path.read_text())
    ]
    assert offenders == [], "private names used across a module line:\n" + "\n".join(offenders)


def test_the_check_finds_a_reach_in() -> None:
    # What the core's replay once did (issue 17), and what stays allowed.
    source = (
        "core._expire(t, t)\n"
        "c._lock.acquire()\n"
        "self._client._core.seq\n"
        "self._core.link_up()\n"
        "super()._setup()\n"
        "os._exit(0)\n"
        "row._replace(t=1)\n"
    )
    assert reach_ins(source) == [(1, "core._expire"), (2, "c._lock"), (3, "self._client._core")]
