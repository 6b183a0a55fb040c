"""Hypothesis properties of both decoders: round trips, recovery from garbage, accounting.

What "garbage that cannot form a valid frame" means differs by direction:

- Replies: only 0x00-0x06 and 0xFF start a frame, so garbage drawn from 0x07-0xFE
  is skipped byte by byte whatever surrounds it.
- Requests: every byte starts a candidate. A garbage byte other than 0x05/0x06
  starts a 3-byte candidate whose checksum position is two bytes on. Drawn from
  every byte but 0x05, 0x06 and 0xAA, a run's candidates are all false while that
  position is inside the run; the last two bytes of a run reach into the next
  frame's first two bytes, so a run may only precede a frame with no 0xAA there.
  (A 0x05/0x06 garbage byte would reach four bytes on, deep into the next frame.)
"""

from __future__ import annotations

from itertools import pairwise

from frame_strategies import replies, requests
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from fap_console.protocol import (
    FIXED_AA,
    MAX_RUN,
    Event,
    FastRead,
    InvalidRequest,
    ReplyDecoder,
    RequestDecoder,
    Skipped,
)

relaxed = settings(deadline=None, suppress_health_check=[HealthCheck.too_slow])

reply_garbage = st.binary(max_size=12).map(lambda b: bytes(0x07 + x % 0xF8 for x in b))
request_garbage = st.lists(
    st.integers(0, 255).filter(lambda x: x not in (0x05, 0x06, 0xAA)), max_size=12
).map(bytes)


class SumChecksum:
    """A stand-in for a future real checksum: the low byte of the body's sum."""

    def compute(self, body: bytes) -> int:
        return sum(body) & 0xFF


def split(data: bytes, cuts: list[int]) -> list[bytes]:
    points = sorted({0, len(data), *(c % (len(data) + 1) for c in cuts)})
    return [data[a:b] for a, b in pairwise(points)]


def decode(decoder: ReplyDecoder | RequestDecoder, chunks: list[bytes]) -> list[Event]:
    events = [e for chunk in chunks for e in decoder.feed(chunk)]
    return events + decoder.flush()


def accounts_for(data: bytes, events: list[Event], pending: int) -> bool:
    """Events and pending bytes tile `data` exactly, in order."""
    at = 0
    for e in events:
        if isinstance(e, Skipped):
            part = e.data
            ok = 0 < len(part) <= MAX_RUN and data[at : at + len(part)] == part
        else:
            part = e.encode()
            got = data[at : at + len(part)]
            if isinstance(e, FastRead):  # the board ignores the middle bytes
                ok = len(got) == 5 and got[0] == part[0] and got[4] == part[4]
            else:
                ok = got == part
        if not ok:
            return False
        at += len(part)
    return at + pending == len(data)


# --- round trips -------------------------------------------------------------------


@relaxed
@given(replies, st.sampled_from([FIXED_AA, SumChecksum()]))
def test_reply_round_trip(frame, policy) -> None:
    assert ReplyDecoder(policy).feed(frame.encode(policy)) == [frame]


@relaxed
@given(requests)
def test_request_round_trip(frame) -> None:
    assert RequestDecoder().feed(frame.encode()) == [frame]


@relaxed
@given(requests.filter(lambda f: not isinstance(f, InvalidRequest)))
def test_request_round_trip_with_another_checksum(frame) -> None:
    policy = SumChecksum()
    assert RequestDecoder(policy).feed(frame.encode(policy)) == [frame]


# --- recovery from garbage ----------------------------------------------------------


def _expected(pieces: list[tuple[bytes, Event]], tail: bytes) -> tuple[bytes, list[Event]]:
    data = b"".join(g + f.encode() for g, f in pieces) + tail
    events: list[Event] = []
    for g, f in pieces:
        events += [Skipped(g)] if g else []
        events.append(f)
    events += [Skipped(tail)] if tail else []
    return data, events


@relaxed
@given(st.lists(st.tuples(reply_garbage, replies)), reply_garbage, st.lists(st.integers()))
def test_replies_between_garbage_are_recovered_exactly(pieces, tail, cuts) -> None:
    data, expected = _expected(pieces, tail)
    assert decode(ReplyDecoder(), split(data, cuts)) == expected


def _safe(garbage: bytes, frame: Event) -> bytes:
    head = frame.encode()[:2]
    return b"" if 0xAA in head else garbage


@relaxed
@given(st.lists(st.tuples(request_garbage, requests)), request_garbage, st.lists(st.integers()))
def test_requests_between_garbage_are_recovered_exactly(pieces, tail, cuts) -> None:
    pieces = [(_safe(g, f), f) for g, f in pieces]
    data, expected = _expected(pieces, tail)
    assert decode(RequestDecoder(), split(data, cuts)) == expected


start_bytes = st.sampled_from([0x00, 0x01, 0x02, 0x03, 0x04, 0x05, 0x06, 0xFF])


@relaxed
@given(start_bytes, replies, replies)
def test_false_start_hiding_a_reply_loses_nothing(start, frame, after) -> None:
    data = bytes([start]) + frame.encode() + after.encode()
    claimed = data[: 5 if start in (0x05, 0x06) else 3]
    assume(claimed[-1] != 0xAA)  # else the start byte really begins a frame here
    events = decode(ReplyDecoder(), [data])
    assert events[0] == Skipped(bytes([start]))
    assert events[1] == frame


@relaxed
@given(st.integers(0, 255), requests, requests)
def test_false_start_hiding_a_request_loses_nothing(start, frame, after) -> None:
    data = bytes([start]) + frame.encode() + after.encode()
    claimed = data[: 5 if start in (0x05, 0x06) else 3]
    assume(claimed[-1] != 0xAA)
    events = decode(RequestDecoder(), [data])
    assert events[0] == Skipped(bytes([start]))
    assert events[1] == frame


# --- arbitrary bytes ----------------------------------------------------------------

noise = st.binary(max_size=600) | st.lists(
    st.sampled_from([0x00, 0x01, 0x04, 0x05, 0x06, 0xAA, 0xFF, 0xFD]), max_size=200
).map(bytes)


@relaxed
@given(noise, st.lists(st.integers()), st.sampled_from([ReplyDecoder, RequestDecoder]))
def test_any_bytes_in_any_chunks_never_raise_and_every_byte_is_accounted_for(
    data, cuts, cls
) -> None:
    decoder = cls()
    events: list[Event] = []
    fed = b""
    for chunk in split(data, cuts):
        events += decoder.feed(chunk)
        fed += chunk
        assert accounts_for(fed, events, decoder.pending)
    events += decoder.flush()
    assert decoder.pending == 0
    assert accounts_for(data, events, 0)


@relaxed
@given(noise, st.lists(st.integers()), st.sampled_from([ReplyDecoder, RequestDecoder]))
def test_chunking_does_not_change_the_events(data, cuts, cls) -> None:
    # Runs end only at a frame, MAX_RUN or flush(), so even the cut of the
    # skipped runs is the same: a stronger claim than "same frames, same bytes".
    whole = decode(cls(), [data])
    assert decode(cls(), split(data, cuts)) == whole
    assert decode(cls(), [bytes([b]) for b in data]) == whole


frames_in_noise = st.lists(
    replies.map(lambda f: f.encode()) | requests.map(lambda f: f.encode()) | st.binary(max_size=3)
).map(b"".join)


@relaxed
@given(
    noise | frames_in_noise,
    st.lists(st.integers()),
    st.sampled_from([ReplyDecoder, RequestDecoder]),
)
def test_bytes_held_back_until_the_decoder_wants_them_make_the_same_events_then(
    data, cuts, cls
) -> None:
    # `decode` holds received bytes back while there are fewer than `wanted`: each event
    # must still come with the chunk that completed it, as when every chunk is fed.
    for chunks in (split(data, cuts), [bytes([b]) for b in data]):
        fed, holding = cls(), cls()
        held = b""
        for chunk in chunks:
            now = fed.feed(chunk)
            held += chunk
            assert holding.wanted >= 1
            if len(held) >= holding.wanted:
                later, held = holding.feed(held), b""
            else:
                later = []
            assert later == now
        assert holding.feed(held) == []  # fewer than it wants: nothing
        assert holding.flush() == fed.flush()
