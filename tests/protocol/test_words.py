"""Frames in words: one wording per frame type, hex as the spec writes it, no class names."""

from __future__ import annotations

import inspect

import pytest
from frame_strategies import replies, valid_requests
from hypothesis import given
from hypothesis import strategies as st

import fap_console.protocol as protocol
from fap_console.protocol import (
    ErrorReply,
    FastRead,
    FastReadReply,
    FastWrite,
    FastWriteEcho,
    InvalidRequest,
    ReadIn,
    ReadInReply,
    ReplyDecoder,
    RequestDecoder,
    ServoEcho,
    SetServo,
    Skipped,
)
from fap_console.protocol.words import (
    frame_hex,
    frame_words,
    mismatch_words,
    reply_text,
    reply_words,
    request_text,
    request_words,
    with_hex,
)

CLASS_NAMES = sorted(
    name for name, obj in vars(protocol).items() if inspect.isclass(obj) and name[0].isupper()
)

WORDS = [
    (SetServo(1, 128), "servo 1 = 128", "servo 1 = 128 (00 80 AA)"),
    (ReadIn(1), "read servo 2", "read servo 2 (04 01 AA)"),
    (FastWrite((1, 2, 3)), "fast write 1, 2, 3", "fast write 1, 2, 3 (05 01 02 03 AA)"),
    (FastRead(), "fast read", "fast read (06 00 00 00 AA)"),
    (InvalidRequest(b"\x07\x00\xaa"), "invalid request", "invalid request (07 00 AA)"),
    (ServoEcho(1, 40), "echo of servo 1 = 40", "echo of servo 1 = 40 (00 28 AA)"),
    (ReadInReply(51), "read reply 51", "read reply 51 (04 33 AA)"),
    (
        FastWriteEcho((1, 2, 3)),
        "fast write echo 1, 2, 3",
        "fast write echo 1, 2, 3 (05 01 02 03 AA)",
    ),
    (
        FastReadReply((1, 2, 3)),
        "fast read reply 1, 2, 3",
        "fast read reply 1, 2, 3 (06 01 02 03 AA)",
    ),
    # An error's label names its code, the one byte that varies: no hex after it.
    (ErrorReply(0xFE), "safety pilot (0xFE)", "safety pilot (0xFE)"),
    (ErrorReply(0xFD), "checksum (0xFD)", "checksum (0xFD)"),
    (ErrorReply(0xFF), "general error (0xFF)", "general error (0xFF)"),
    (ErrorReply(0x12), "unknown error (0x12)", "unknown error (0x12)"),
    (Skipped(b"\x12"), "skipped 1 byte", "skipped 1 byte (12)"),
    (Skipped(b"\x3c\x99\xaa"), "skipped 3 bytes", "skipped 3 bytes (3C 99 AA)"),
]


@pytest.mark.parametrize(("frame", "words", "text"), WORDS, ids=[w for _, w, _ in WORDS])
def test_every_frame_type_has_its_words(frame: object, words: str, text: str) -> None:
    assert frame_words(frame) == words
    assert with_hex(frame_words(frame), frame) == text


def test_requests_and_replies_each_have_their_own_words() -> None:
    # A servo echo is byte for byte its request: the words say which one it is.
    assert request_text(SetServo(1, 40)) == "servo 1 = 40 (00 28 AA)"
    assert reply_text(ServoEcho(1, 40)) == "echo of servo 1 = 40 (00 28 AA)"
    assert request_words(ServoEcho(1, 40)) == reply_words(SetServo(1, 40)) == "an unexpected frame"


def test_a_wrong_echo_says_what_was_sent_and_what_came() -> None:
    assert mismatch_words(SetServo(2, 9), ServoEcho(1, 40)) == (
        "sent servo 2 = 9 (01 09 AA), got echo of servo 1 = 40 (00 28 AA)"
    )


def test_anything_else_is_an_unexpected_frame_not_a_crash() -> None:
    for thing in (None, 3, "00 28 AA", b"\x00\x28\xaa"):
        assert frame_words(thing) == "an unexpected frame"
        assert reply_text(thing) == "an unexpected frame"


frames = valid_requests | replies


def _decoded(data: bytes) -> list[object]:
    """Every event both decoders make of `data`: frames, invalid requests, skipped runs."""
    events: list[object] = []
    for decoder in (ReplyDecoder(), RequestDecoder()):
        events += decoder.feed(data)
        events += decoder.flush()
    return events


def _no_class_name(text: str) -> None:
    assert text, "no words at all"
    for name in CLASS_NAMES:
        assert name not in text


@given(frames)
def test_a_frames_words_never_name_a_class_and_its_hex_is_its_bytes(frame: object) -> None:
    words = frame_words(frame)
    _no_class_name(words)
    text = with_hex(words, frame)
    _no_class_name(text)
    if isinstance(frame, ErrorReply):
        assert text == words == frame.label
    else:
        hex_part = text.removeprefix(words + " (").removesuffix(")")
        assert hex_part == frame_hex(frame.encode())
        assert bytes.fromhex(hex_part) == frame.encode()


@given(st.binary(max_size=40))
def test_words_for_anything_decoded_never_raise_or_name_a_class(data: bytes) -> None:
    for event in _decoded(data):
        _no_class_name(frame_words(event))
        _no_class_name(with_hex(frame_words(event), event))


@given(st.binary(max_size=64))
def test_frame_hex_is_the_bytes_in_upper_case_pairs(data: bytes) -> None:
    text = frame_hex(data)
    assert bytes.fromhex(text) == data
    assert text == text.upper() and len(text) == max(0, 3 * len(data) - 1)
