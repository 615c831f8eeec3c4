"""GUIDED (Rover mode 15): the ground station's setpoints, or a position to go to.

Speed and heading setpoints (DO_CHANGE_SPEED, CONDITION_YAW, SET_ATTITUDE_TARGET ...) are flown
as they are; entering GUIDED holds the present heading at zero speed.  A position target
(``go_to``: DO_REPOSITION, SET_POSITION_TARGET_GLOBAL_INT, LOITER_UNLIM at a position) is
reached on the path-following guidance, then held by station keeping; a heading setpoint
replaces it.  A target streamed again (the same position) only updates the speed.
"""
from __future__ import annotations

import math
from typing import ClassVar

from autopilot.modes.base import NAVIGATION_NEEDS, PILOT_NEEDS, Demand, Mode, ModeContext, Setpoint
from autopilot.navigation.navigator import GoThenStay, NavState
from autopilot.params import ParamRegistry


class Guided(Mode):
    number: ClassVar[int] = 15
    name: ClassVar[str] = "GUIDED"
    requires_estimate: ClassVar[bool] = True
    blocked_by: ClassVar[tuple[str, ...]] = NAVIGATION_NEEDS + PILOT_NEEDS
    takes_targets: ClassVar[bool] = True

    def __init__(self, params: ParamRegistry) -> None:
        self.held = Setpoint(0.0, 0.0)                       # the ground station's speed, heading
        self.target: tuple[float, float] | None = None      # lat, lon deg
        self.target_speed_m_s: float | None = None           # None: the waypoint speed
        self.leg: GoThenStay | None = None

    def enter(self, ctx: ModeContext) -> tuple[bool, str]:
        self.target = self.target_speed_m_s = self.leg = None
        self.held = Setpoint(0.0, ctx.heading_rad())
        return True, ""

    def held_setpoint(self) -> Setpoint | None:
        return self.held if self.leg is None else None

    def set_speed(self, ctx: ModeContext, u_d_m_s: float) -> tuple[bool, str]:
        if self.target is not None:
            self.target_speed_m_s = u_d_m_s if u_d_m_s > 0.0 else None
        else:
            self.held = Setpoint(u_d_m_s, self.held.psi_d_rad)
        return True, f"speed {u_d_m_s:.2f} m/s"

    def set_heading(self, ctx: ModeContext, psi_d_rad: float) -> tuple[bool, str]:
        psi = psi_d_rad % (2.0 * math.pi)
        u_d_m_s = self.held.u_d_m_s
        if self.target is not None:                # a heading setpoint replaces the target
            self.target = self.target_speed_m_s = self.leg = None
            u_d_m_s = 0.0
        self.held = Setpoint(u_d_m_s, psi)
        return True, f"heading {math.degrees(psi):.1f} deg"

    def go_to(self, ctx: ModeContext, lat_deg: float, lon_deg: float,
              speed_m_s: float | None) -> tuple[bool, str]:
        reply = True, f"going to {lat_deg:.7f}, {lon_deg:.7f}"
        if self.target == (lat_deg, lon_deg):      # streamed: no restart
            self.target_speed_m_s = speed_m_s or self.target_speed_m_s
            return reply
        nav = ctx.nav
        self.target, self.target_speed_m_s = (lat_deg, lon_deg), speed_m_s or None
        nav.restart(ctx.nav_state() or nav.state)
        self.leg = GoThenStay(nav.position_ne(), nav.to_ne(lat_deg, lon_deg))
        return reply

    def update(self, ctx: ModeContext, state: NavState | None) -> Demand:
        if self.leg is None:
            return self.held
        assert state is not None
        nav = ctx.nav
        nav.track(state)
        self.leg.fly(nav, self.target_speed_m_s or nav.default_speed(), True)
        return None if nav.output is None else Setpoint(*nav.output)

    def clamp_speeds(self, ctx: ModeContext, limit_m_s: float) -> list[str]:
        notes = []
        if self.held.u_d_m_s > limit_m_s:
            notes.append(f"GUIDED {self.held.u_d_m_s:.2f} -> {limit_m_s:.2f}")
            self.held = Setpoint(limit_m_s, self.held.psi_d_rad)
        if self.target_speed_m_s is not None and self.target_speed_m_s > limit_m_s:
            notes.append(f"go-to {self.target_speed_m_s:.2f} -> {limit_m_s:.2f}")
            self.target_speed_m_s = limit_m_s
        return notes
