"""Text safe to put on a terminal: which characters are not, how to name them, how to escape them.

A string from a config file or a capture (a servo name, a port) reaches the
screen as it is. A control character in it moves the cursor, blanks a row or
starts an escape sequence; a bidi override reorders what follows it on the
line. Such characters are refused where a person typed them (the config) and
escaped where a program wrote them (a capture), with the rules here.

Unsafe: Unicode categories Cc (C0 controls, DEL, C1 controls), Cf (format
characters: bidi overrides and isolates, zero-width characters, the BOM, the
soft hyphen), Cs (lone surrogates, as JSON's "\\ud800" gives) and Zl/Zp (the
line and paragraph separators, which some terminals take as a newline).
Pure: no I/O, usable by every layer.
"""

from __future__ import annotations

import unicodedata

UNSAFE_CATEGORIES = frozenset({"Cc", "Cf", "Cs", "Zl", "Zp"})

_CONTROL_NAMES = {
    "\0": "NUL",
    "\a": "bell",
    "\b": "backspace",
    "\t": "tab",
    "\n": "newline",
    "\v": "vertical tab",
    "\f": "form feed",
    "\r": "carriage return",
    "\x1b": "escape",
    "\x7f": "delete",
    "\x9b": "control sequence introducer",
}


def is_unsafe(char: str) -> bool:
    """True for a character that changes the terminal or the line instead of showing."""
    return unicodedata.category(char) in UNSAFE_CATEGORIES


def first_unsafe(text: str) -> int | None:
    """The index of the first unsafe character in `text`, or None if every one shows."""
    for index, char in enumerate(text):
        if is_unsafe(char):
            return index
    return None


def is_safe(text: str) -> bool:
    """True when every character of `text` shows as itself on a terminal."""
    return first_unsafe(text) is None


def describe(char: str) -> str:
    """One character as a person can read it: "U+001B (escape)", "U+202E (right-to-left
    override)"."""
    name = _CONTROL_NAMES.get(char) or unicodedata.name(char, "").lower() or "control character"
    return f"U+{ord(char):04X} ({name})"


def _escaped(char: str) -> str:
    code = ord(char)
    if code < 0x100:
        return f"\\x{code:02x}"
    if code < 0x10000:
        return f"\\u{code:04x}"
    return f"\\U{code:08x}"


def escape(text: str) -> str:
    """`text` with each unsafe character written as a Python escape (\\x1b, \\u202e).

    Safe text comes back unchanged; the result is always safe. Backslashes are
    left as they are (a Windows device path stays readable), so the escaping is
    for showing, not for reading back.
    """
    if is_safe(text):
        return text
    return "".join(_escaped(c) if is_unsafe(c) else c for c in text)


def json_escape(json_text: str) -> str:
    """JSON text (as `json.dumps(..., ensure_ascii=False)` writes it) with every unsafe
    character as a JSON escape (\\u202e; a pair beyond the BMP): the same JSON value, and
    safe to print where a person may be reading (`--json` piped to a terminal)."""
    if is_safe(json_text):
        return json_text
    out = []
    for c in json_text:
        if not is_unsafe(c):
            out.append(c)
        elif ord(c) < 0x10000:
            out.append(f"\\u{ord(c):04x}")
        else:
            high, low = divmod(ord(c) - 0x10000, 0x400)
            out.append(f"\\u{0xD800 + high:04x}\\u{0xDC00 + low:04x}")
    return "".join(out)


def problem(text: str) -> str | None:
    """Why `text` cannot be shown as it is, in words, or None if it can:
    "holds U+001B (escape), character 1"."""
    index = first_unsafe(text)
    if index is None:
        return None
    return f"holds {describe(text[index])}, character {index + 1}"
