"""Checksum policies: how the last byte of every frame is computed and checked.

The spec hard-codes the checksum to 0xAA "until something better is
implemented"; a policy object keeps that decision in one place, so a real
checksum can replace it without touching framing or callers.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol


class ChecksumPolicy(Protocol):
    """Computes the checksum byte for a frame body (every byte but the last)."""

    def compute(self, body: bytes) -> int:
        """Return the checksum byte (0..255) for `body`."""
        ...


@dataclass(frozen=True)
class FixedChecksum:
    """The board's current policy: every frame ends in the same byte."""

    value: int = 0xAA

    def __post_init__(self) -> None:
        if (
            not isinstance(self.value, int)
            or isinstance(self.value, bool)
            or not 0 <= self.value <= 255
        ):
            raise ValueError(f"a checksum byte must be an integer 0-255, got {self.value!r}")

    def compute(self, body: bytes) -> int:
        return self.value


FIXED_AA = FixedChecksum()
"""The default policy: 0xAA, as the spec says."""
