"""Value <-> angle mapping over a servo's permitted range.

The spec calls a servo value "a unitless number which describes an amount of
permitted angle": value 0 is the `low` end of the range, 255 the `high` end.
A reversed servo (common in RC) has `low` above `high`: value 0 is then the
larger angle, and angles fall as values rise.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from numbers import Real


def _is_number(x: object) -> bool:
    return isinstance(x, Real) and not isinstance(x, bool) and math.isfinite(x)


@dataclass(frozen=True)
class ServoRange:
    """A servo's permitted angle in degrees (default 20-80, the spec's example).

    `low` is the angle at value 0 and `high` the angle at 255; either may be the larger.
    """

    low: float = 20.0
    high: float = 80.0

    def __post_init__(self) -> None:
        if not (_is_number(self.low) and _is_number(self.high)):
            raise ValueError(
                f"permitted angle needs two finite numbers, got {self.low!r}-{self.high!r}"
            )
        if self.low == self.high:
            raise ValueError(
                f"permitted angle needs two different ends, got {self.low}-{self.high}"
            )

    @property
    def reversed(self) -> bool:
        """Angles fall as values rise (low > high)."""
        return self.low > self.high

    @property
    def smallest(self) -> float:
        return min(self.low, self.high)

    @property
    def largest(self) -> float:
        return max(self.low, self.high)

    def angle(self, value: int) -> float:
        """Degrees for `value`: low + value * (high - low) / 255 (0x3A over 20-80 is 33.6)."""
        if not isinstance(value, int) or isinstance(value, bool) or not 0 <= value <= 255:
            raise ValueError(f"value must be an integer 0-255, got {value!r}")
        return self.low + value * (self.high - self.low) / 255

    def value(self, angle: float) -> int:
        """The nearest value for `angle`, clamped to the permitted range."""
        if not (isinstance(angle, Real) and not isinstance(angle, bool)) or math.isnan(angle):
            raise ValueError(f"angle must be a number of degrees, got {angle!r}")
        if angle <= self.smallest:
            return 255 if self.reversed else 0
        if angle >= self.largest:
            return 0 if self.reversed else 255
        return round((angle - self.low) * 255 / (self.high - self.low))
