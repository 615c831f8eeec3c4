"""Mode helpers: differential mixing and the TEST manoeuvres (RC stick scaling: hal.sbus).

The jets are forward-only with fixed nozzles, so MANUAL mixes a throttle stick (negative
= idle, no reverse) and a steering stick into two jet commands: steering to starboard
(positive) speeds up the port jet and slows the starboard one.  TEST runs the paper's open-
loop identification manoeuvres (Section IV): the acceleration test (both jets at one
throttle for a duration) and the modified zig-zag (port/stbd 100/0 % swapped every 7 s).
"""
from __future__ import annotations

from dataclasses import dataclass

from autopilot.control.signals import clamp

TEST_ACCELERATION, TEST_ZIGZAG = 0, 1


def mix_differential(throttle: float, steering: float, max_cmd: float = 1.0) -> tuple[float, float]:
    """Throttle -1..1 (below 0 = idle) and steering -1..1 (+ = to starboard) -> (port, stbd).

    When one jet would exceed ``max_cmd`` both are lowered by the excess, so the turn
    (the command difference) is kept before the forward speed.
    """
    t = clamp(throttle, 0.0, 1.0) * max_cmd
    s = clamp(steering, -1.0, 1.0) * max_cmd
    port, stbd = t + s, t - s
    excess = max(port, stbd) - max_cmd
    if excess > 0.0:
        port -= excess
        stbd -= excess
    return clamp(port, 0.0, max_cmd), clamp(stbd, 0.0, max_cmd)


@dataclass(frozen=True, slots=True)
class OpenLoopManoeuvre:
    """Open-loop manoeuvre started at ``t0_s``; ``command(t)`` is None once it has finished."""

    kind: int             # TEST_ACCELERATION | TEST_ZIGZAG
    throttle: float       # jet command 0..1
    duration_s: float
    half_period_s: float  # zig-zag: time on each side
    t0_s: float

    def command(self, t_s: float) -> tuple[float, float] | None:
        elapsed = t_s - self.t0_s
        if elapsed >= self.duration_s:
            return None
        if self.kind == TEST_ACCELERATION:
            return self.throttle, self.throttle
        first_side = int(elapsed // self.half_period_s) % 2 == 0
        return (self.throttle, 0.0) if first_side else (0.0, self.throttle)
