"""Console configuration: servo names, permitted angles, failsafe values, rates, port.

A plain frozen dataclass with defaults; `load_config` (TOML) lives here too so a
bad file is reported in one place, naming the file, the line and the key.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from .protocol import SERVO_COUNT, ServoRange


@dataclass(frozen=True)
class ServoConfig:
    """One servo output as the user knows it."""

    name: str
    range: ServoRange = field(default_factory=ServoRange)
    failsafe: int = 128
    """Value sent on arming, on STOP and before the port closes while armed."""


DEFAULT_SERVOS: tuple[ServoConfig, ...] = (
    ServoConfig("rudder"),
    ServoConfig("elevator"),
    ServoConfig("throttle", failsafe=0),
    ServoConfig("aux"),
)


@dataclass(frozen=True)
class ConsoleConfig:
    """Everything the client and the console need to know before they start."""

    servos: tuple[ServoConfig, ...] = DEFAULT_SERVOS
    port: str | None = None
    """Default port (device path or pyserial URL); None = the built-in emulator."""
    baud: int = 9600
    poll_hz: float = 10.0
    """Read-back polling rate (0x06 for servos 1-3 plus 0x04 for servo 4)."""
    window: int = 1
    """Requests in flight at once; 1 = stop-and-wait."""
    probe_hz: float = 2.0
    """Upper bound on mode probes while armed."""

    def __post_init__(self) -> None:
        if len(self.servos) != SERVO_COUNT:
            raise ValueError(f"need {SERVO_COUNT} servos, got {len(self.servos)}")
        if self.baud < 0:
            raise ValueError(f"baud must be >= 0, got {self.baud}")
        if self.window < 1:
            raise ValueError(f"window must be >= 1, got {self.window}")

    @property
    def failsafe(self) -> tuple[int, ...]:
        return tuple(s.failsafe for s in self.servos)
