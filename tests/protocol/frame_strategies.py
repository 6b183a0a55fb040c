"""Hypothesis strategies for the board's frames, shared by the protocol tests."""

from __future__ import annotations

from hypothesis import strategies as st

from fap_console.protocol import (
    ErrorReply,
    FastRead,
    FastReadReply,
    FastWrite,
    FastWriteEcho,
    InvalidRequest,
    ReadIn,
    ReadInReply,
    ServoEcho,
    SetServo,
)

# 0xAA (the checksum byte) and the start bytes make the interesting collisions.
values = st.integers(0, 255) | st.sampled_from([0x00, 0x04, 0x05, 0x06, 0xAA, 0xFF])
triples = st.tuples(values, values, values)

replies = st.one_of(
    st.builds(ServoEcho, st.integers(1, 4), values),
    st.builds(ReadInReply, values),
    st.builds(FastWriteEcho, triples),
    st.builds(FastReadReply, triples),
    st.builds(ErrorReply, st.sampled_from([0xFF, 0xFE, 0xFD]) | values),
)
"""Every reply the board can send."""

valid_requests = st.one_of(
    st.builds(SetServo, st.integers(1, 4), values),
    st.builds(ReadIn, st.integers(0, 3)),
    st.builds(FastWrite, triples),
    st.just(FastRead()),
)
"""Every request the spec defines."""


def _invalid(first: int, value: int) -> InvalidRequest:
    return InvalidRequest(bytes([first, value, 0xAA]))


requests = valid_requests | st.one_of(
    st.builds(_invalid, st.integers(0x07, 0xFF), values),
    st.builds(_invalid, st.just(0x04), st.integers(4, 255)),
)
"""Every request a decoder can make of three or five bytes: the valid ones and invalid ones."""
