"""The navigator: per tick in AUTO, RTL, LOITER and GUIDED-to-a-position, speed and heading
setpoints for the speed/heading controllers (so BS, ABS, DOBS and PID all navigate), plus the
navigation status; and the stores it flies from (mission, fence, rally points, home).

Positions are metres north/east in the autopilot's local frame (the EKF origin); stored items
are latitude/longitude and are converted once per mission.  The navigator never changes the
mode: the core does (fence action, mode entry), and calls ``enter`` when it selects a mode the
navigator flies.  What each mode flies:

* AUTO     the mission (``executor``); when it is complete, MIS_DONE_BEHAVE: HOLD (idle jets)
           or keep station at its last point;
* RTL      a straight leg from where RTL began to the nearest rally point or home (RTL_SPEED,
           the same guidance), then RTL_DONE_BEHAVE: keep station there or HOLD;
* LOITER   keep station at the point where the boat can stop (its position plus the coasting
           distance along its velocity, NAV_BRAKE_TC times the speed);
* GUIDED   with a position target (``go_to``): a leg to it, then keep station there.
"""
from __future__ import annotations

import math
from typing import Any, Sequence

from autopilot.navigation.executor import COMPLETE, MissionExecutor
from autopilot.navigation.fence import FenceSet, LocalFence, Circle
from autopilot.navigation.guidance import GuidanceParams, PathFollower, make_leg
from autopilot.navigation.items import MissionItem
from autopilot.navigation.loiter import LoiterParams, StationKeeper
from autopilot.navigation.mission import Mission, MissionError
from autopilot.navigation.rally import RallySet
from autopilot.params import (DONE_LOITER, FENCE_TYPE_CIRCLE, FENCE_TYPE_POLYGON, GUIDANCE_LAWS,
                              ParamRegistry)
from autopilot.status import Mode, NavStatus
from hal.geodesy import LocalFrame

NAV_MODES = frozenset({Mode.AUTO, Mode.RTL, Mode.LOITER, Mode.GUIDED})
STOPPING_MIN_M_S = 0.3        # slower than this the stopping point is where the boat is
_NAN = math.nan
MISSION_MODE_UNKNOWN, MISSION_MODE_MISSION, MISSION_MODE_SUSPENDED = 0, 1, 2


def guidance_params(p: ParamRegistry, boat_length_m: float, law: str | None = None) -> GuidanceParams:
    return GuidanceParams(
        law=law or GUIDANCE_LAWS[p.get_int("NAV_GUIDANCE")],
        lookahead_m=p.get("NAV_LOOKAHEAD") * boat_length_m,
        lookahead_min_m=boat_length_m,
        gamma_w=p.get("NAV_ADAPT_GAIN"),
        turn_rate_rad_s=math.radians(p.get("NAV_TURN_RATE")),
        turn_speed_m_s=p.get("NAV_TURN_SPEED"),
        turn_lag_s=p.get("NAV_TURN_LAG"),
        lead_s=0.5 * p.get("NAV_TURN_LAG"),
        speed_min_m_s=p.get("NAV_SPEED_MIN"),
        brake_tc_s=p.get("NAV_BRAKE_TC"))


def loiter_params(p: ParamRegistry) -> LoiterParams:
    return LoiterParams(radius_m=p.get("LOIT_RADIUS"), speed_max_m_s=p.get("LOIT_SPEED"),
                        brake_tc_s=p.get("NAV_BRAKE_TC"),
                        turn_radius_m=p.get("NAV_TURN_SPEED") / math.radians(p.get("NAV_TURN_RATE")))


class Navigator:
    """Mission, fence and rally stores, home, and the guidance of the navigation modes."""

    def __init__(self, params: ParamRegistry, boat_length_m: float, event) -> None:
        self.params = params
        self.boat_length_m = boat_length_m
        self._event = event                   # event(kind, detail)
        self.executor = MissionExecutor()
        self.fence = FenceSet()
        self.rally = RallySet()
        self.frame: LocalFrame | None = None
        self.home: tuple[float, float] | None = None      # lat, lon deg
        self.home_locked = False              # set by the operator: arming does not move it
        self.law_override: str | None = None  # trials/tests pick a law without a parameter
        self.follower = PathFollower(guidance_params(params, boat_length_m))
        self.keeper = StationKeeper(loiter_params(params))
        self._local_fence = LocalFence((), ())
        self._mission_ne: dict[int, tuple[float, float]] = {}
        self._key: object = None              # what the follower / keeper are set up for
        self._out: tuple[float, float] | None = None
        self._mode_target: tuple[float, float] | None = None   # RTL / LOITER / GUIDED point
        self._rtl_origin: tuple[float, float] | None = None
        self._arrived = False
        self.guided_target: tuple[float, float] | None = None  # lat, lon
        self.guided_speed: float | None = None
        self._state = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.02)   # t, n, e, psi, u, v, r, dt
        self._done_point: tuple[float, float] | None = None
        self._following = False               # the last setpoints came from the follower
        self._station = False                 # ... or from the station keeper (maybe idle)
        self._target_deg: tuple = (None, (_NAN, _NAN))    # cached lat/lon of the target point
        self._mission_status: tuple = (None, None)        # (executor key, mission progress)
        self._idle_status: tuple = (None, None)           # (progress, NavStatus): no leg flown
        params.on_change(self._param_changed)

    # ------------------------------------------------------------------ configuration
    def _param_changed(self, name: str, _value: float) -> None:
        if name.startswith("NAV_"):
            self.follower.p = guidance_params(self.params, self.boat_length_m, self.law_override)
        if name.startswith("LOIT_"):
            self.keeper.p = loiter_params(self.params)
        if name.startswith("FENCE_"):
            self._rebuild_fence()

    def set_law(self, law: str) -> None:
        """Fly with ``law`` (one of guidance.LAWS) whatever NAV_GUIDANCE says (trials, tests)."""
        if law not in GUIDANCE_LAWS:
            raise ValueError(f"guidance law {law!r} unknown; use one of {', '.join(GUIDANCE_LAWS)}")
        self.law_override = law
        self.follower.p = guidance_params(self.params, self.boat_length_m, law)

    def set_frame(self, frame: LocalFrame) -> None:
        self.frame = frame
        self._mission_ne = {}
        self._rebuild_fence()

    def set_home_deg(self, lat_deg: float, lon_deg: float, locked: bool) -> None:
        self.home = (lat_deg, lon_deg)
        self.home_locked = self.home_locked or locked
        self._rebuild_fence()

    def _rebuild_fence(self) -> None:
        if self.frame is None:
            return
        p = self.params
        ftype = p.get_int("FENCE_TYPE")
        local = self.fence.local(self.frame) if ftype & FENCE_TYPE_POLYGON else LocalFence((), ())
        if ftype & FENCE_TYPE_CIRCLE and self.home is not None:
            hn, he, _ = self.frame.to_ned(*self.home)
            local = LocalFence(local.polygons, local.circles + (Circle(hn, he, p.get("FENCE_RADIUS"), True),))
        self._local_fence = local

    # ------------------------------------------------------------------ stores
    def upload_mission(self, items: Sequence[MissionItem]) -> tuple[bool, str]:
        try:
            mission = Mission.from_items(items)
        except MissionError as exc:
            return False, f"{exc}; old mission kept"
        self.executor.replace(mission)
        self._mission_ne = {}
        return True, f"mission of {len(mission)} items stored" if len(mission) else "mission cleared"

    def upload_fence(self, items: Sequence[MissionItem]) -> tuple[bool, str]:
        try:
            fence = FenceSet.from_items(items)
        except MissionError as exc:
            return False, f"{exc}; old fence kept"
        self.fence = fence
        self._rebuild_fence()
        return True, f"fence of {len(fence.items)} items stored" if fence.items else "fence cleared"

    def upload_rally(self, items: Sequence[MissionItem]) -> tuple[bool, str]:
        try:
            self.rally = RallySet.from_items(items)
        except MissionError as exc:
            return False, f"{exc}; old rally points kept"
        return True, f"{len(self.rally.items)} rally points stored"

    def mission_flyable(self) -> str:
        """"" if AUTO can fly the stored mission now, else the reason."""
        if self.home is None or self.frame is None:
            return "no home position yet"
        return self.executor.mission.flyable_reason()

    # ------------------------------------------------------------------ fence
    @property
    def fence_present(self) -> bool:
        return self._local_fence.present

    def fence_clearance(self, n: float, e: float) -> tuple[float, str]:
        return self._local_fence.clearance(n, e)

    def fence_outside(self, n: float, e: float) -> str:
        return self._local_fence.outside(n, e)

    # ------------------------------------------------------------------ geometry helpers
    def to_ne(self, lat_deg: float, lon_deg: float) -> tuple[float, float]:
        n, e, _ = self.frame.to_ned(lat_deg, lon_deg)
        return n, e

    def to_deg(self, n: float, e: float) -> tuple[float, float]:
        lat, lon, _ = self.frame.to_geodetic(n, e)
        return lat, lon

    def return_point_ne(self) -> tuple[float, float]:
        """The nearest rally point, or home (RALLY_INCL_HOME), from the present position."""
        _, n, e = self._state[:3]
        candidates = [self.to_ne(item.lat_deg, item.lon_deg) for item in self.rally.items]
        if self.home is not None and (self.params.get_bool("RALLY_INCL_HOME") or not candidates):
            candidates.append(self.to_ne(*self.home))
        if not candidates:
            return n, e
        return min(candidates, key=lambda c: math.hypot(c[0] - n, c[1] - e))

    # ------------------------------------------------------------------ MissionContext
    def now(self) -> float:
        return self._state[0]

    def position_ne(self) -> tuple[float, float]:
        return self._state[1], self._state[2]

    def item_ne(self, item: MissionItem) -> tuple[float, float]:
        ne = self._mission_ne.get(item.seq)
        if ne is None:
            ne = self._mission_ne[item.seq] = self.to_ne(item.lat_deg, item.lon_deg)
        return ne

    def default_speed(self) -> float:
        p = self.params
        return p.get("WP_SPEED") or p.get("CRUISE_SPEED")

    def wp_radius(self) -> float:
        return self.params.get("WP_RADIUS")

    def fly_leg(self, origin, dest, speed_m_s, radius_m, next_dest, key) -> bool:
        """Follow the leg origin -> dest at ``speed_m_s``, at most SPEED_MAX (a leg planned
        at the speed it is flown); True when dest is reached."""
        speed_m_s = min(speed_m_s, self.params.get("SPEED_MAX"))
        t, n, e, psi, u, v, r, dt = self._state
        follower = self.follower
        if key != self._key:
            self._key = key
            follower.set_leg(make_leg(origin, dest, speed_m_s, radius_m, next_dest, follower.p,
                                      follower.drift_ne))
        elif speed_m_s != follower.leg.speed_m_s:
            follower.set_speed(speed_m_s)
        done = follower.update(n, e, psi, u, r, dt, v)
        self._out = (follower.u_d, follower.psi_d)
        self._following = True
        self._station = False
        return done

    def keep_station(self, point, key) -> None:
        t, n, e, psi, u, v, r, dt = self._state
        keeper = self.keeper
        if key != self._key:
            self._key = key
            keeper.start(point, n, e, psi, u, self.follower.drift_ne)
        keeper.update(t, n, e, psi, u, v, r, dt)
        self._out = None if keeper.idle else (keeper.u_d, keeper.psi_d)
        self._following = False
        self._station = True

    def do_servo(self, servo: int, pulse_us: int) -> tuple[bool, str]:
        return self.actions.set_servo(servo, pulse_us)

    def do_relay(self, relay: int, on: bool) -> tuple[bool, str]:
        return self.actions.set_relay(relay, on)

    def do_set_home(self, lat_deg, lon_deg) -> tuple[bool, str]:
        return self.actions.set_home(lat_deg, lon_deg)

    def event(self, kind: str, detail: str) -> None:
        self._event(kind, detail)

    actions: Any = None     # the Autopilot (set_servo, set_relay, set_home), set by the core

    # ------------------------------------------------------------------ modes
    def stopping_point(self) -> tuple[float, float]:
        """Where the boat stops with its jets idle (its position if it is barely moving: a
        drifting boat's velocity is the drift, not way on)."""
        _, n, e, psi, u, v, _, _ = self._state
        if u < STOPPING_MIN_M_S:
            return n, e
        c, s = math.cos(psi), math.sin(psi)
        vn, ve = u * c - v * s, u * s + v * c
        k = self.params.get("NAV_BRAKE_TC")       # coasting distance T_b u, along the velocity
        return n + vn * k, e + ve * k

    def enter(self, mode: Mode, state: tuple) -> None:
        """The core selected ``mode`` (one of NAV_MODES); ``state`` as in ``update``."""
        self._state = state
        self._key = None
        self._arrived = False
        self._done_point = None
        if mode == Mode.AUTO:
            self.executor.resume()
        elif mode == Mode.RTL:
            self._rtl_origin = self.position_ne()
            self._mode_target = self.return_point_ne()
        elif mode == Mode.LOITER:
            self._mode_target = self.stopping_point()
        elif mode == Mode.GUIDED and self.guided_target is not None:
            self._rtl_origin = self.position_ne()
            self._mode_target = self.to_ne(*self.guided_target)

    def leave(self, mode: Mode) -> None:
        if mode == Mode.AUTO:
            self.executor.pause()

    def set_guided_target(self, lat_deg: float | None, lon_deg: float | None,
                          speed_m_s: float | None, state: tuple | None) -> None:
        """A GUIDED position target (None: back to speed/heading setpoints)."""
        self.guided_target = None if lat_deg is None else (lat_deg, lon_deg)
        self.guided_speed = speed_m_s
        if state is not None and self.guided_target is not None:
            self.enter(Mode.GUIDED, state)

    def clear_output(self) -> None:
        """No navigation this tick (the status then shows no target)."""
        self._out = None
        self._following = self._station = False

    def update(self, mode: Mode, state: tuple) -> tuple[float, float] | None:
        """(u_d, psi_d) for this tick, or None: idle jets.  state = (t, n, e, psi, u, v, r, dt)."""
        self._state = state
        self._out = None
        self.follower.learn_drift(*state[3:])
        if mode == Mode.AUTO:
            ex = self.executor
            ex.update(self)
            if ex.state == COMPLETE:
                self._mission_done()
        elif mode == Mode.RTL:
            self._go_then_stay(self.params.get("RTL_SPEED") or self.default_speed(),
                               self.params.get_int("RTL_DONE_BEHAVE") == DONE_LOITER)
        elif mode == Mode.LOITER:
            self.keep_station(self._mode_target, "loiter")
        elif mode == Mode.GUIDED and self.guided_target is not None:
            self._go_then_stay(self.guided_speed or self.default_speed(), True)
        return self._out

    def _go_then_stay(self, speed_m_s: float, stay: bool) -> None:
        if not self._arrived:
            self._arrived = self.fly_leg(self._rtl_origin, self._mode_target, speed_m_s,
                                         self.wp_radius(), None, ("go", id(self._mode_target)))
            if self._arrived:
                self._event("mission", "reached destination")
            return
        if stay:
            self.keep_station(self._mode_target, ("stay", id(self._mode_target)))

    def _mission_done(self) -> None:
        if self.params.get_int("MIS_DONE_BEHAVE") != DONE_LOITER:
            return
        if self._done_point is None:     # the mission's end point (the stopping point if none)
            self._done_point = self.executor.last_point or self.stopping_point()
        self.keep_station(self._done_point, ("done", id(self._done_point)))

    @property
    def rtl_arrived(self) -> bool:
        return self._arrived

    # ------------------------------------------------------------------ status
    def status_parts(self, mode: Mode) -> tuple:
        """What the status of this tick is made of, taken now (cheap: the core takes it every
        tick and builds the NavStatus with ``status_of`` only when the status is read)."""
        ex = self.executor
        mission_mode = (MISSION_MODE_MISSION if mode == Mode.AUTO else
                        MISSION_MODE_SUSPENDED if ex.state in ("active", "paused") else
                        MISSION_MODE_UNKNOWN)
        # the mission's progress: the same tick after tick while the executor's state (what
        # current_seq and mission_state are made of) stays the same
        key = (ex.mission, ex.state, ex.nav_index, ex.resume_index, ex.reached_seq, mission_mode)
        if key != self._mission_status[0]:
            self._mission_status = (key, (ex.current_seq, len(ex.mission), ex.mission_state,
                                          mission_mode, ex.reached_seq))
        progress = self._mission_status[1]
        if not (self._following or self._station) or self.frame is None:
            return progress, None
        _, n, e, *_ = self._state
        if self._following:
            leg = self.follower.leg
            return progress, (leg.bn, leg.be, n, e, self.follower.y_e, self.follower.psi_d)
        tn, te = self.keeper.point
        return progress, (tn, te, n, e, self.keeper.cross_m, self.keeper.psi_d)

    def status_of(self, parts: tuple) -> NavStatus:
        """The NavStatus of ``status_parts``: with no leg followed (nor station kept), the
        target fields NaN."""
        progress, geometry = parts
        if geometry is None:                 # idle navigation: the same status tick after tick
            if self._idle_status[0] is not progress:
                self._idle_status = (progress, NavStatus(*progress, *(_NAN,) * 6))
            return self._idle_status[1]
        tn, te, n, e, xtrack, bearing_d = geometry
        if self._target_deg[0] != (tn, te):
            self._target_deg = ((tn, te), self.to_deg(tn, te))
        lat, lon = self._target_deg[1]
        dist = math.hypot(tn - n, te - e)
        target_bearing = math.atan2(te - e, tn - n) % (2.0 * math.pi)
        return NavStatus(*progress, lat, lon, dist, xtrack, bearing_d, target_bearing)
