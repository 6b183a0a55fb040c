"""display_text: what may reach a terminal as it is, and how the rest is shown."""

from __future__ import annotations

import json
import unicodedata

import pytest
from hypothesis import given
from hypothesis import strategies as st

from fap_console import display_text
from fap_console.display_text import describe, escape, first_unsafe, is_safe, is_unsafe, problem

C0 = [chr(c) for c in range(0x20)]
C1 = [chr(c) for c in range(0x80, 0xA0)]
BIDI = [
    "\u200e",
    "\u200f",
    "\u061c",
    *map(chr, range(0x202A, 0x202F)),
    *map(chr, range(0x2066, 0x206A)),
]


@pytest.mark.parametrize("char", [*C0, "\x7f", *C1, *BIDI, "\ufeff", "\u2028", "\u2029", "\ud800"])
def test_every_control_delete_bidi_and_separator_character_is_unsafe(char: str) -> None:
    assert is_unsafe(char)
    assert escape(char).startswith("\\") and is_safe(escape(char))
    assert is_safe(describe(char)) and describe(char).startswith(f"U+{ord(char):04X} (")


@pytest.mark.parametrize("text", ["rudder", "Höhe ruder", "昇降舵 ✈", "C:\\dev\\x", "a b", "°", ""])
def test_printable_text_of_any_script_is_safe_and_kept_as_it_is(text: str) -> None:
    assert is_safe(text)
    assert escape(text) == text
    assert problem(text) is None


def test_the_problem_names_the_first_unsafe_character_and_where_it_is() -> None:
    assert problem("ab\x1b[31m") == "holds U+001B (escape), character 3"
    assert problem("x\u202ey") == "holds U+202E (right-to-left override), character 2"
    assert escape("a\nb\u202ec\U000e0001") == "a\\x0ab\\u202ec\\U000e0001"


@given(st.text())
def test_escaping_any_text_gives_safe_text_and_changes_only_unsafe_text(text: str) -> None:
    shown = escape(text)
    assert is_safe(shown)
    assert (shown == text) == is_safe(text)


@given(st.text(), st.text())
def test_escaping_goes_character_by_character_and_names_the_code_point(a: str, b: str) -> None:
    assert escape(a + b) == escape(a) + escape(b)
    for char in a:
        shown = escape(char)
        assert shown == char if not is_unsafe(char) else int(shown[2:], 16) == ord(char)


@given(st.text())
def test_first_unsafe_is_the_first_character_outside_the_safe_categories(text: str) -> None:
    index = first_unsafe(text)
    safe = [unicodedata.category(c) not in {"Cc", "Cf", "Cs", "Zl", "Zp"} for c in text]
    assert index == (safe.index(False) if False in safe else None)


@given(st.recursive(st.text(), lambda inner: st.lists(inner) | st.dictionaries(st.text(), inner)))
def test_json_escape_keeps_the_value_and_shows_nothing_unsafe(value: object) -> None:
    """`--json` lines: the same JSON value, with no character that changes the terminal."""
    text = display_text.json_escape(json.dumps(value, ensure_ascii=False))
    assert json.loads(text) == value
    assert display_text.is_safe(text)
