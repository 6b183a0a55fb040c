"""Value <-> angle mapping over a servo's permitted range.

The spec calls a servo value "a unitless number which describes an amount of
permitted angle": value 0 is the low end of the range, 255 the high end.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class ServoRange:
    """A servo's permitted angle in degrees (default 20-80, the spec's example)."""

    low: float = 20.0
    high: float = 80.0

    def __post_init__(self) -> None:
        if not self.low < self.high:
            raise ValueError(f"permitted angle needs low < high, got {self.low}-{self.high}")

    def angle(self, value: int) -> float:
        """Degrees for `value`: low + value * (high - low) / 255 (0x3A over 20-80 is 33.6)."""
        if not 0 <= value <= 255:
            raise ValueError(f"value must be 0-255, got {value!r}")
        return self.low + value * (self.high - self.low) / 255

    def value(self, angle: float) -> int:
        """The nearest value for `angle`, clamped to the permitted range."""
        span = self.high - self.low
        return max(0, min(255, round((angle - self.low) * 255 / span)))
