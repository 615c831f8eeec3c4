"""SMART_RTL (Rover mode 12): home the way the boat came, along its breadcrumb trail.

The navigation library records the trail in every mode (``autopilot.navigation.breadcrumbs``:
where the vehicle armed, then a point every SRTL_ACCURACY, simplified, loops pruned).  On
entry the trail is cleaned up and its recording paused; the mode flies it backwards, leg by
leg on the same guidance as the mission's legs (each leg planned with the next, as a
mission's), at RTL_SPEED (0: the waypoint speed), each point dropped from the trail once
reached.  The first leg is joined as RTL's and GUIDED's are (``Navigator.join_point``): the
boat enters the mode wherever it is, often pointing away from the trail's last point, so that
leg begins where the turn onto it ends, not where the boat stood.  At the trail's first point
it does what RTL does at home: RTL_DONE_BEHAVE, keep
station there or HOLD (jets idle).  Left before home, the trail keeps the points not yet
reached and recording goes on from there.

Without a usable trail (none since disarming, the buffer overflowed, the position lost too
long, SRTL_POINTS 0) the mode is entered and hands over to RTL in its first tick, the reason
in the event log (Rover: "SmartRTL deactivated"); should RTL be refused, to HOLD.  Like RTL it
is the way home: only the navigation failsafes refuse it.
"""
from __future__ import annotations

from typing import ClassVar

from autopilot.modes.base import DONE_LOITER, NAVIGATION_NEEDS, STANDARD_RETURN, Demand, Mode, \
    ModeContext, Setpoint
from autopilot.modes.hold import Hold
from autopilot.modes.rtl import Rtl, RtlParameters
from autopilot.navigation.navigator import NavState
from autopilot.params import ParamRegistry


class SmartRtl(Mode):
    number: ClassVar[int] = 12
    name: ClassVar[str] = "SMART_RTL"
    standard: ClassVar[str] = STANDARD_RETURN
    requires_estimate: ClassVar[bool] = True
    requires_position: ClassVar[bool] = True
    blocked_by: ClassVar[tuple[str, ...]] = NAVIGATION_NEEDS
    follows_plan: ClassVar[bool] = True

    def __init__(self, params: ParamRegistry) -> None:
        self.p = RtlParameters()
        params.bind(RtlParameters, self._configure)
        self.unusable = ""                  # why the trail cannot be flown ("": it is flown)
        self.arrived = False
        self._handed_over = False           # RTL was asked for
        self._origin = (0.0, 0.0)           # where the present leg starts
        self._leg = 0                       # counts the legs flown (the navigator's leg key)
        self._entry_leg = 0                 # the leg flown first after entry (joined)
        self._plan = ""                     # what the trail is, at entry

    def _configure(self, p: RtlParameters) -> None:
        self.p = p

    def enter(self, ctx: ModeContext) -> tuple[bool, str]:
        nav = ctx.nav
        if nav.home is None:
            return False, "SMART_RTL refused: no home position yet"
        state = ctx.nav_state()
        assert state is not None                  # requires_position
        nav.restart(state)
        self.arrived = self._handed_over = False
        trail = nav.trail
        self.unusable = trail.problem
        if not self.unusable:
            trail.begin_retrace()
            self._origin = nav.position_ne()
            self._leg += 1
            self._entry_leg = self._leg
            self._plan = f"home along the trail: {len(trail.points)} points, {trail.length_m():.0f} m"
        return True, ""

    def exit(self, ctx: ModeContext) -> None:
        ctx.nav.trail.end_retrace()

    def describe(self) -> str:
        return f"SmartRTL deactivated: {self.unusable}; RTL instead" if self.unusable else self._plan

    def update(self, ctx: ModeContext, state: NavState | None) -> Demand:
        assert state is not None
        nav = ctx.nav
        trail = nav.trail
        if not trail.points and not self.unusable:    # cleared under it (disarmed, SRTL_POINTS 0)
            self.unusable = trail.problem or "no trail"
        if self.unusable:                         # RTL; HOLD if RTL was refused
            ctx.request_mode(Hold.number if self._handed_over else Rtl.number,
                             "RTL refused" if self._handed_over else f"SmartRTL unusable: {self.unusable}")
            self._handed_over = True
            return None
        nav.track(state)
        if not self.arrived:
            points = trail.points
            target = points[-1]
            reached = nav.fly_leg(self._origin, target, self.p.RTL_SPEED or nav.default_speed(),
                                  nav.wp_radius(), points[-2] if len(points) > 1 else None,
                                  ("smart_rtl", id(self), self._leg), join=self._leg == self._entry_leg)
            if reached and len(points) > 1:       # on to the next point back
                trail.pop()
                self._origin = target
                self._leg += 1
            elif reached:
                self.arrived = True
                ctx.event("mission", "reached destination")
        elif self.p.RTL_DONE_BEHAVE == DONE_LOITER:
            nav.keep_station(trail.points[0], ("smart_rtl home", id(self), self._leg))
        return None if nav.output is None else Setpoint(*nav.output)
