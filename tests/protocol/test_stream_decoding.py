"""Both decoders, frame by frame: fed whole, one byte at a time, with trailing bytes; resync."""

from __future__ import annotations

import pytest

from fap_console.protocol import (
    MAX_RUN,
    ErrorReply,
    Event,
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

Decoder = ReplyDecoder | RequestDecoder

REPLIES = [
    ("01 80 AA", ServoEcho(2, 0x80)),
    ("00 00 AA", ServoEcho(1, 0x00)),
    ("02 AA AA", ServoEcho(3, 0xAA)),
    ("03 FF AA", ServoEcho(4, 0xFF)),
    ("04 5C AA", ReadInReply(0x5C)),
    ("05 10 80 00 AA", FastWriteEcho((0x10, 0x80, 0x00))),
    ("06 7F 80 00 AA", FastReadReply((0x7F, 0x80, 0x00))),
    ("FF FF AA", ErrorReply(0xFF)),
    ("FF FE AA", ErrorReply(0xFE)),
    ("FF FD AA", ErrorReply(0xFD)),
    ("FF 42 AA", ErrorReply(0x42)),
]

REQUESTS = [
    ("00 3A AA", SetServo(1, 0x3A)),
    ("01 80 AA", SetServo(2, 0x80)),
    ("02 AA AA", SetServo(3, 0xAA)),
    ("03 FF AA", SetServo(4, 0xFF)),
    ("04 00 AA", ReadIn(0)),
    ("04 03 AA", ReadIn(3)),
    ("05 10 80 00 AA", FastWrite((0x10, 0x80, 0x00))),
    ("06 00 00 00 AA", FastRead()),
    ("04 04 AA", InvalidRequest(bytes.fromhex("04 04 AA"))),
    ("07 00 AA", InvalidRequest(bytes.fromhex("07 00 AA"))),
    ("FF FF AA", InvalidRequest(bytes.fromhex("FF FF AA"))),
]

CASES = [(ReplyDecoder, w, f) for w, f in REPLIES] + [(RequestDecoder, w, f) for w, f in REQUESTS]
IDS = [f"{cls.__name__}:{w}" for cls, w, _ in CASES]
NEXT = bytes.fromhex("06 01 02 03 AA")
"""A frame both directions decode, used as the trailing partial."""
NEXT_FRAME = {ReplyDecoder: FastReadReply((1, 2, 3)), RequestDecoder: FastRead()}


def bytewise(decoder: Decoder, data: bytes) -> list[Event]:
    events: list[Event] = []
    for b in data:
        events += decoder.feed(bytes([b]))
    return events


@pytest.mark.parametrize(("cls", "wire", "frame"), CASES, ids=IDS)
def test_frame_fed_whole(cls: type[Decoder], wire: str, frame: Event) -> None:
    decoder = cls()
    assert decoder.feed(bytes.fromhex(wire)) == [frame]
    assert decoder.pending == 0


@pytest.mark.parametrize(("cls", "wire", "frame"), CASES, ids=IDS)
def test_frame_fed_one_byte_at_a_time(cls: type[Decoder], wire: str, frame: Event) -> None:
    decoder = cls()
    data = bytes.fromhex(wire)
    for i, b in enumerate(data[:-1], start=1):
        assert decoder.feed(bytes([b])) == []
        assert decoder.pending == i
    assert decoder.feed(data[-1:]) == [frame]
    assert decoder.pending == 0


@pytest.mark.parametrize("cut", range(1, len(NEXT)))
@pytest.mark.parametrize(("cls", "wire", "frame"), CASES, ids=IDS)
def test_frame_with_trailing_bytes(cls: type[Decoder], wire: str, frame: Event, cut: int) -> None:
    decoder = cls()
    assert decoder.feed(bytes.fromhex(wire) + NEXT[:cut]) == [frame]
    assert decoder.pending == cut
    assert decoder.feed(NEXT[cut:]) == [NEXT_FRAME[cls]]
    assert decoder.pending == 0


def test_frames_back_to_back_in_one_chunk() -> None:
    data = b"".join(bytes.fromhex(w) for w, _ in REPLIES)
    assert ReplyDecoder().feed(data) == [f for _, f in REPLIES]
    assert bytewise(ReplyDecoder(), data) == [f for _, f in REPLIES]
    data = b"".join(bytes.fromhex(w) for w, _ in REQUESTS)
    assert RequestDecoder().feed(data) == [f for _, f in REQUESTS]


# --- resync ---------------------------------------------------------------------


def test_garbage_then_a_frame() -> None:
    data = bytes.fromhex("3C 99 AA 01 80 AA")
    expected = [Skipped(bytes.fromhex("3C 99 AA")), ServoEcho(2, 0x80)]
    assert ReplyDecoder().feed(data) == expected
    assert bytewise(ReplyDecoder(), data) == expected


HIDDEN = [
    # A 5-byte false start whose claimed frame would swallow two real ones.
    (ReplyDecoder, "05 01 80 AA FF FD AA", "05", [ServoEcho(2, 0x80), ErrorReply(0xFD)]),
    (ReplyDecoder, "FF 04 5C AA", "FF", [ReadInReply(0x5C)]),
    (ReplyDecoder, "06 06 7F 80 00 AA", "06", [FastReadReply((0x7F, 0x80, 0x00))]),
    (RequestDecoder, "00 05 01 02 03 AA", "00", [FastWrite((1, 2, 3))]),
    (RequestDecoder, "06 00 3A AA 00 00", "06", [SetServo(1, 0x3A)]),
]


@pytest.mark.parametrize(("cls", "wire", "skipped", "frames"), HIDDEN, ids=[h[1] for h in HIDDEN])
def test_false_start_is_skipped_one_byte_so_a_frame_inside_it_survives(
    cls: type[Decoder], wire: str, skipped: str, frames: list[Event]
) -> None:
    data = bytes.fromhex(wire)
    for events in (cls().feed(data), bytewise(cls(), data)):
        assert events[0] == Skipped(bytes.fromhex(skipped))
        assert [e for e in events if not isinstance(e, Skipped)] == frames


def test_a_run_is_reported_once_however_it_arrives() -> None:
    data = bytes.fromhex("3C 05 3C 3C 01 80 AA 99 FF 99 00 00 AA")
    expected = [
        Skipped(bytes.fromhex("3C 05 3C 3C")),
        ServoEcho(2, 0x80),
        Skipped(bytes.fromhex("99 FF 99")),
        ServoEcho(1, 0),
    ]
    assert ReplyDecoder().feed(data) == expected
    assert bytewise(ReplyDecoder(), data) == expected


def test_a_run_stays_pending_until_it_ends() -> None:
    decoder = ReplyDecoder()
    assert decoder.feed(bytes.fromhex("3C 99")) == []
    assert decoder.pending == 2
    assert decoder.feed(bytes.fromhex("77 04 10 AA")) == [
        Skipped(bytes.fromhex("3C 99 77")),
        ReadInReply(0x10),
    ]


def test_one_bad_request_is_one_run_so_the_board_answers_once() -> None:
    decoder = RequestDecoder()
    assert bytewise(decoder, bytes.fromhex("00 3A 00 01 80 AA")) == [
        Skipped(bytes.fromhex("00 3A 00")),
        SetServo(2, 0x80),
    ]
    # Alone and followed by silence, the run ends at flush().
    assert decoder.feed(bytes.fromhex("00 3A 00")) == []
    assert decoder.pending == 3
    assert decoder.flush() == [Skipped(bytes.fromhex("00 3A 00"))]


@pytest.mark.parametrize("chunk", [1, 7, 4096])
def test_long_garbage_is_reported_in_max_run_pieces(chunk: int) -> None:
    garbage = bytes([0x3C]) * (2 * MAX_RUN + 10)
    decoder = ReplyDecoder()
    events = [
        e for i in range(0, len(garbage), chunk) for e in decoder.feed(garbage[i : i + chunk])
    ]
    assert events == [Skipped(garbage[:MAX_RUN])] * 2
    assert decoder.pending == 10
    assert decoder.feed(bytes.fromhex("01 80 AA")) == [Skipped(garbage[:10]), ServoEcho(2, 0x80)]


def test_flush_gives_up_the_partial_frame_and_starts_clean() -> None:
    decoder = ReplyDecoder()
    assert decoder.feed(bytes.fromhex("3C 06 7F 80")) == []
    assert decoder.pending == 4
    assert decoder.flush() == [Skipped(bytes.fromhex("3C 06 7F 80"))]
    assert decoder.pending == 0
    assert decoder.flush() == []
    # The rest of the abandoned frame is garbage now, and the next frame decodes.
    assert decoder.feed(bytes.fromhex("00 AA 04 20 AA")) == [
        Skipped(bytes.fromhex("00 AA")),
        ReadInReply(0x20),
    ]


def test_flush_cuts_a_long_pending_run_at_max_run() -> None:
    decoder = RequestDecoder()
    decoder.feed(bytes([0x11]) * (MAX_RUN - 1) + bytes.fromhex("05 01 02"))
    assert decoder.pending == MAX_RUN + 2
    assert [len(e.data) for e in decoder.flush()] == [MAX_RUN, 2]  # type: ignore[union-attr]


def test_bytes_that_cannot_start_a_reply_are_skipped() -> None:
    # 0x07-0xFE never start a reply, even followed by a perfect frame tail: every one of them.
    wrong = []
    for first in range(0x07, 0xFF):
        decoder = ReplyDecoder()
        raw = bytes([first, 0x00, 0xAA])
        if (decoder.feed(raw), decoder.flush()) != ([], [Skipped(raw)]):
            wrong.append(f"{first:02X}")
    assert wrong == [], "started a reply: " + " ".join(wrong)


# --- the board's side -------------------------------------------------------------


def test_unknown_command_is_an_invalid_request() -> None:
    # Every first byte 0x07-0xFF.
    raws = [bytes([first, 0x12, 0xAA]) for first in range(0x07, 0x100)]
    wrong = [raw.hex(" ") for raw in raws if RequestDecoder().feed(raw) != [InvalidRequest(raw)]]
    assert wrong == [], "not one invalid request: " + ", ".join(wrong)


def test_read_index_above_3_is_an_invalid_request() -> None:
    # Every index byte 0x04-0xFF (0-3 are the four read-ins).
    raws = [bytes([0x04, index, 0xAA]) for index in range(4, 256)]
    wrong = [raw.hex(" ") for raw in raws if RequestDecoder().feed(raw) != [InvalidRequest(raw)]]
    assert wrong == [], "not one invalid request: " + ", ".join(wrong)


def test_fast_read_ignores_its_middle_bytes() -> None:
    assert RequestDecoder().feed(bytes.fromhex("06 12 34 56 AA")) == [FastRead()]
    assert RequestDecoder().feed(bytes.fromhex("06 FF FF FF AA")) == [FastRead()]
