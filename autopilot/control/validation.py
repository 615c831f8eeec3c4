"""Checks of controller gain dataclasses (raise ParameterError naming the gain)."""
from __future__ import annotations

import math

from autopilot.errors import ParameterError


def check_gains(gains, positive: tuple[str, ...] = (), non_negative: tuple[str, ...] = (),
                choices: dict[str, tuple] | None = None) -> None:
    """Raise ParameterError if a named gain is not finite / positive / one of its choices."""
    label = type(gains).__name__
    for name in positive + non_negative:
        value = getattr(gains, name)
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise ParameterError(f"{label}.{name} must be a finite number, got {value!r}")
        if name in positive and value <= 0.0:
            raise ParameterError(f"{label}.{name} must be > 0, got {value!r}")
        if name in non_negative and value < 0.0:
            raise ParameterError(f"{label}.{name} must be >= 0, got {value!r}")
    for name, allowed in (choices or {}).items():
        value = getattr(gains, name)
        if value not in allowed:
            raise ParameterError(f"{label}.{name} must be one of {allowed}, got {value!r}")
