"""Mode helpers: differential mixing and the TEST manoeuvres (RC stick scaling: hal.sbus).

The jets are forward-only with fixed nozzles, so MANUAL mixes a throttle stick (negative
= idle, no reverse) and a steering stick into two jet commands: steering to starboard
(positive) speeds up the port jet and slows the starboard one.  TEST runs the paper's open-
loop identification manoeuvres (Section IV): the acceleration test (both jets at one
throttle for a duration) and the modified zig-zag (port/stbd 100/0 % swapped every 7 s), and
two more for system identification (``usv-sysid``): the coast-down (both jets at one throttle
up to speed, then off: drag alone decelerates the boat) and the turning test (one jet at a
throttle, the other off: a steady turn).
"""
from __future__ import annotations

from dataclasses import dataclass

from autopilot.control.signals import clamp

TEST_ACCELERATION, TEST_ZIGZAG, TEST_COAST, TEST_TURN = 0, 1, 2, 3
TEST_NAMES = {TEST_ACCELERATION: "accel", TEST_ZIGZAG: "zigzag", TEST_COAST: "coast", TEST_TURN: "turn"}
# What `usv-gcs` "test NAME [THROTTLE] [DURATION_S]" sets besides TEST_TYPE (the throttle and the
# duration given on the command line replace TEST_THR and TEST_DURATION).  For identification
# 30 s at a throttle reaches the steady speed (t90 is 8-12 s) and more runs beat longer ones.
TEST_DEFAULTS = {
    "accel": {"TEST_THR": 1.0, "TEST_DURATION": 30.0},
    "coast": {"TEST_THR": 1.0, "TEST_DURATION": 30.0, "TEST_COAST": 30.0},
    "zigzag": {"TEST_THR": 1.0, "TEST_DURATION": 70.0, "TEST_ZZ_HALF": 7.0},
    "turn": {"TEST_THR": 1.0, "TEST_DURATION": 60.0},
}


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
    """Open-loop manoeuvre started at ``t0_s``; ``command(t)`` is None once it has finished.

    accel: both jets at ``throttle`` for ``duration_s``.  zigzag: one jet at ``throttle``, the
    other off, swapped every ``half_period_s`` (port first), for ``duration_s``.  coast: both
    jets at ``throttle`` for ``duration_s`` (the run-up), then both off for ``coast_s``.  turn:
    one jet at ``throttle`` for ``duration_s``, the other off (``turn_dir`` +1: the port jet,
    turning to starboard; -1: the starboard jet).
    """

    kind: int             # TEST_ACCELERATION | TEST_ZIGZAG | TEST_COAST | TEST_TURN
    throttle: float       # jet command 0..1
    duration_s: float
    half_period_s: float  # zig-zag: time on each side
    t0_s: float
    coast_s: float = 0.0  # coast: motors-off time after the run-up
    turn_dir: int = 1     # turn: +1 to starboard, -1 to port

    @property
    def total_s(self) -> float:
        return self.duration_s + (self.coast_s if self.kind == TEST_COAST else 0.0)

    def command(self, t_s: float) -> tuple[float, float] | None:
        elapsed = t_s - self.t0_s
        if elapsed >= self.total_s:
            return None
        if self.kind == TEST_ACCELERATION:
            return self.throttle, self.throttle
        if self.kind == TEST_COAST:
            return (self.throttle, self.throttle) if elapsed < self.duration_s else (0.0, 0.0)
        if self.kind == TEST_TURN:
            return (self.throttle, 0.0) if self.turn_dir > 0 else (0.0, self.throttle)
        first_side = int(elapsed // self.half_period_s) % 2 == 0
        return (self.throttle, 0.0) if first_side else (0.0, self.throttle)

    def describe(self) -> str:
        """One line for the event log (``usv-sysid`` reads the manoeuvre back from it)."""
        thr, d = self.throttle, self.duration_s
        if self.kind == TEST_ACCELERATION:
            return f"accel: both jets {thr:.3f} for {d:g} s"
        if self.kind == TEST_COAST:
            return f"coast: both jets {thr:.3f} for {d:g} s, then off for {self.coast_s:g} s"
        if self.kind == TEST_TURN:
            side = "port jet" if self.turn_dir > 0 else "starboard jet"
            return f"turn: {side} {thr:.3f} for {d:g} s"
        return f"zigzag: jets {thr:.3f} swapped every {self.half_period_s:g} s for {d:g} s"
