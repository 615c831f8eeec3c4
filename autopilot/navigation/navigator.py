"""The navigation library the modes call (as ArduPilot Rover's modes call AR_WPNav).

It holds the stores the modes fly from (mission and its executor, fence, rally points, home)
and the frame they are converted into, and flies what a mode asks of it: a leg between two
points on the path-following guidance (``fly_leg``), or keeping station at a point
(``keep_station``); ``output`` is then the speed and heading setpoint of this tick (None: jets
idle).  It knows no modes: a mode decides what to fly and calls it.  The mission executor drives
it as its :class:`~autopilot.navigation.executor.MissionContext`.

Positions are metres north/east in the autopilot's local frame (the EKF origin); stored items
are latitude/longitude and are converted once per mission.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, NamedTuple, Sequence

from autopilot.navigation.breadcrumbs import Breadcrumbs
from autopilot.navigation.executor import MissionExecutor
from autopilot.navigation.fence import FENCE_TYPE_CIRCLE, FENCE_TYPE_POLYGON, Circle, FenceParameters, \
    FenceSet, LocalFence
from autopilot.navigation.guidance import LAWS, TURN_DONE_RAD, GuidanceParams, NavParameters, PathFollower, \
    make_leg, turn_end_ne
from autopilot.navigation.hull import HullTurn
from autopilot.navigation.items import MissionItem
from autopilot.navigation.loiter import DRIFT_MIN_M_S, LoiterParams, LoitParameters, StationKeeper
from autopilot.navigation.mission import Mission, MissionError
from autopilot.navigation.rally import RallyParameters, RallySet
from autopilot.params import ParamRegistry, param
from autopilot.speed_limit import SpeedParameters
from autopilot.status import NavStatus
from hal.geodesy import LocalFrame, wrap_pi

STOPPING_MIN_M_S = 0.3        # slower than this the stopping point is where the boat is
APPROACH_TURN_RADII = 2.5     # a station is approached up the drift from this many turning circles off
_NAN = math.nan
MISSION_MODE_UNKNOWN, MISSION_MODE_MISSION, MISSION_MODE_SUSPENDED = 0, 1, 2


def is_lat_lon(lat_deg: float, lon_deg: float) -> bool:
    return (math.isfinite(lat_deg) and math.isfinite(lon_deg)
            and -90.0 <= lat_deg <= 90.0 and -180.0 <= lon_deg <= 180.0)


class NavState(NamedTuple):
    """What navigation flies on this tick: the estimate (or, in trials, the truth)."""

    t_s: float
    north_m: float
    east_m: float
    psi_rad: float
    u_m_s: float
    v_m_s: float
    r_rad_s: float
    dt_s: float          # since the previous tick


@dataclass(frozen=True, slots=True)
class WpParameters:
    WP_RADIUS: float = param(2.0, 0.3, 100.0, "m", "waypoint acceptance radius")
    WP_SPEED: float = param(0.0, 0.0, 3.0, "m/s", "AUTO leg speed (0: CRUISE_SPEED)",
                            at_most="SPEED_MAX")


def guidance_params(p: NavParameters, boat_length_m: float,
                    hull: HullTurn | None = None) -> GuidanceParams:
    """``hull``: the hull's turns (``hull.hull_turn``; None: not modelled: no drift learnt in
    turns, turns rolled out at NAV_TURN_SPEED)."""
    return GuidanceParams(
        hull_sway_a_m=hull.sway_a_m if hull else 0.0,
        hull_sway_b_m2=hull.sway_b_m2 if hull else 0.0,
        turn_surge=hull.surge if hull else None,
        law=LAWS[p.NAV_GUIDANCE],
        lookahead_m=p.NAV_LOOKAHEAD * boat_length_m,
        lookahead_min_m=boat_length_m,
        gamma_w=p.NAV_ADAPT_GAIN,
        turn_rate_rad_s=math.radians(p.NAV_TURN_RATE),
        turn_speed_m_s=p.NAV_TURN_SPEED,
        turn_lag_s=p.NAV_TURN_LAG,
        lead_s=0.5 * p.NAV_TURN_LAG,
        speed_min_m_s=p.NAV_SPEED_MIN,
        brake_tc_s=p.NAV_BRAKE_TC)


def loiter_params(p: LoitParameters, nav: NavParameters) -> LoiterParams:
    return LoiterParams(radius_m=p.LOIT_RADIUS, speed_max_m_s=p.LOIT_SPEED,
                        brake_tc_s=nav.NAV_BRAKE_TC,
                        turn_radius_m=nav.NAV_TURN_SPEED / math.radians(nav.NAV_TURN_RATE))


class Navigator:
    """Mission, fence and rally stores, home, and the guidance of legs and station keeping."""

    def __init__(self, params: ParamRegistry, boat_length_m: float, event: Any,
                 actions: Any = None, hull_turn: HullTurn | None = None) -> None:
        self.boat_length_m = boat_length_m
        self.hull_turn = hull_turn            # the hull in turns (``guidance_params``)
        self.actions = actions            # the vehicle: its aux outputs and set_home (DO items)
        self._event = event                   # event(kind, detail)
        self.executor = MissionExecutor()
        self.fence = FenceSet()
        self.rally = RallySet()
        self.trail = Breadcrumbs(params, event)   # where the boat has been (Smart RTL)
        self.frame: LocalFrame | None = None
        self.home: tuple[float, float] | None = None      # lat, lon deg
        self.home_locked = False              # set by the operator: arming does not move it
        self.wp = WpParameters()
        self.speeds = SpeedParameters()
        self.nav_p = NavParameters()
        self.loit_p = LoitParameters()
        self.fence_p = FenceParameters()
        self.rally_p = RallyParameters()
        self.follower = PathFollower(guidance_params(self.nav_p, boat_length_m, hull_turn))
        self.keeper = StationKeeper(loiter_params(self.loit_p, self.nav_p))
        self._local_fence = LocalFence((), ())
        self._mission_ne: dict[int, tuple[float, float]] = {}
        self._key: object = None              # what the follower / keeper are set up for
        self.output: tuple[float, float] | None = None    # (u_d, psi_d) of this tick; None: idle
        self.state = NavState(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.02)
        self._following = False               # the last setpoints came from the follower
        self._station = False                 # ... or from the station keeper (maybe idle)
        self._target_deg: tuple = (None, (_NAN, _NAN))    # cached lat/lon of the target point
        self._mission_status: tuple = (None, None)        # (executor key, mission progress)
        self._idle_status: tuple = (None, None)           # (progress, NavStatus): no leg flown
        params.bind(WpParameters, self._set_wp)
        params.bind(SpeedParameters, self._set_speeds)
        params.bind(NavParameters, self._set_nav)
        params.bind(LoitParameters, self._set_loit)
        params.bind(FenceParameters, self._set_fence)
        params.bind(RallyParameters, self._set_rally)

    # ------------------------------------------------------------------ configuration
    def _set_wp(self, p: WpParameters) -> None:
        self.wp = p

    def _set_speeds(self, p: SpeedParameters) -> None:
        self.speeds = p

    def _set_nav(self, p: NavParameters) -> None:
        self.nav_p = p
        self.follower.p = guidance_params(p, self.boat_length_m, self.hull_turn)
        self.keeper.p = loiter_params(self.loit_p, p)

    def _set_loit(self, p: LoitParameters) -> None:
        self.loit_p = p
        self.keeper.p = loiter_params(p, self.nav_p)

    def _set_fence(self, p: FenceParameters) -> None:
        self.fence_p = p
        self._rebuild_fence()

    def _set_rally(self, p: RallyParameters) -> None:
        self.rally_p = p

    def set_frame(self, frame: LocalFrame) -> None:
        """The local frame (the EKF's origin); home starts there until arming moves it (Rover)."""
        self.frame = frame
        self._mission_ne = {}
        if self.home is None:
            self.set_home_deg(frame.lat0_deg, frame.lon0_deg, locked=False)
        self._rebuild_fence()

    def set_home_deg(self, lat_deg: float, lon_deg: float, locked: bool) -> None:
        self.home = (lat_deg, lon_deg)
        self.home_locked = self.home_locked or locked
        self._rebuild_fence()

    def _rebuild_fence(self) -> None:
        if self.frame is None:
            return
        ftype = self.fence_p.FENCE_TYPE
        local = self.fence.local(self.frame) if ftype & FENCE_TYPE_POLYGON else LocalFence((), ())
        if ftype & FENCE_TYPE_CIRCLE and self.home is not None:
            hn, he, _ = self.frame.to_ned(*self.home)
            local = LocalFence(local.polygons, local.circles + (
                Circle(hn, he, self.fence_p.FENCE_RADIUS, True),))
        self._local_fence = local

    # ------------------------------------------------------------------ stores
    def upload_mission(self, items: Sequence[MissionItem]) -> tuple[bool, str]:
        try:
            mission = Mission.from_items(items)
        except MissionError as exc:
            return self._refused("mission", "mission", f"{exc}; old mission kept")
        self.executor.replace(mission)
        self._mission_ne = {}
        return self._stored("mission", f"mission of {len(mission)} items stored" if len(mission)
                            else "mission cleared")

    def upload_fence(self, items: Sequence[MissionItem]) -> tuple[bool, str]:
        try:
            fence = FenceSet.from_items(items)
        except MissionError as exc:
            return self._refused("fence", "fence", f"{exc}; old fence kept")
        self.fence = fence
        self._rebuild_fence()
        return self._stored("fence", f"fence of {len(fence.items)} items stored" if fence.items
                            else "fence cleared")

    def upload_rally(self, items: Sequence[MissionItem]) -> tuple[bool, str]:
        try:
            self.rally = RallySet.from_items(items)
        except MissionError as exc:
            return self._refused("mission", "rally points", f"{exc}; old rally points kept")
        return self._stored("mission", f"{len(self.rally.items)} rally points stored")

    def _stored(self, kind: str, what: str) -> tuple[bool, str]:
        self._event(kind, what)
        return True, what

    def _refused(self, kind: str, what: str, why: str) -> tuple[bool, str]:
        self._event(kind, f"{what} refused: {why}")
        return False, why

    def mission_flyable(self) -> str:
        """"" if the stored mission can be flown now, else the reason."""
        if self.home is None or self.frame is None:
            return "no home position yet"
        return self.executor.mission.flyable_reason()

    # ------------------------------------------------------------------ fence
    @property
    def fence_present(self) -> bool:
        return self._local_fence.present

    def kept_inside(self, point: tuple[float, float]) -> tuple[float, float]:
        """``point``, or, when a fence is enabled and stored and the point is not that far inside
        it, the nearest point FENCE_MARGIN plus a loiter radius inside: where a boat that must
        stay inside keeps station (a breach then clears once it is there)."""
        if not (self.fence_p.FENCE_ENABLE and self.fence_present):
            return point
        return self._local_fence.inside_point(*point, self.fence_p.FENCE_MARGIN + self.loit_p.LOIT_RADIUS)

    def fence_clearance(self, n: float, e: float) -> tuple[float, str]:
        return self._local_fence.clearance(n, e)

    def fence_outside(self, n: float, e: float) -> str:
        return self._local_fence.outside(n, e)

    def target_problem(self, lat_deg: float, lon_deg: float) -> str:
        """Why a position target is refused ("" if it is not): not a position, no frame yet,
        outside the fence or within FENCE_MARGIN of it."""
        if not is_lat_lon(lat_deg, lon_deg):
            return f"target ({lat_deg!r}, {lon_deg!r}) is not a latitude/longitude"
        if self.frame is None:
            return "no position yet"
        if self.fence_p.FENCE_ENABLE and self.fence_present:
            clearance, which = self.fence_clearance(*self.to_ne(lat_deg, lon_deg))
            if clearance < self.fence_p.FENCE_MARGIN:
                return f"target outside the fence or within FENCE_MARGIN of it ({which})"
        return ""

    def armed_at(self, state: NavState | None) -> None:
        """The vehicle armed at ``state``: home is there unless the operator set it (Rover); a new
        Smart RTL trail starts."""
        self.trail.restart()
        if not self.home_locked and state is not None:
            self.set_home_deg(*self.to_deg(state.north_m, state.east_m), locked=False)

    def set_home_command(self, lat_deg: float | None, lon_deg: float | None,
                         state: NavState | None) -> tuple[bool, str]:
        """MAV_CMD_DO_SET_HOME (None, None: the position of ``state``).  Arming no longer moves it."""
        if lat_deg is None or lon_deg is None:
            if state is None:
                return False, "no position yet"
            lat_deg, lon_deg = self.to_deg(state.north_m, state.east_m)
        elif not is_lat_lon(lat_deg, lon_deg):
            return False, f"home ({lat_deg!r}, {lon_deg!r}) is not a latitude/longitude"
        self.set_home_deg(lat_deg, lon_deg, locked=True)
        self._event("mission", f"home set to {lat_deg:.7f}, {lon_deg:.7f}")
        return True, "home set"

    # ------------------------------------------------------------------ geometry helpers
    def to_ne(self, lat_deg: float, lon_deg: float) -> tuple[float, float]:
        assert self.frame is not None
        n, e, _ = self.frame.to_ned(lat_deg, lon_deg)
        return n, e

    def to_deg(self, n: float, e: float) -> tuple[float, float]:
        assert self.frame is not None
        lat, lon, _ = self.frame.to_geodetic(n, e)
        return lat, lon

    def return_point_ne(self) -> tuple[float, float]:
        """The nearest rally point, or home (RALLY_INCL_HOME), from the present position."""
        n, e = self.state.north_m, self.state.east_m
        candidates = [self.to_ne(item.lat_deg, item.lon_deg) for item in self.rally.items]
        if self.home is not None and (self.rally_p.RALLY_INCL_HOME or not candidates):
            candidates.append(self.to_ne(*self.home))
        if not candidates:
            return n, e
        return min(candidates, key=lambda c: math.hypot(c[0] - n, c[1] - e))

    def stopping_point(self) -> tuple[float, float]:
        """Where the boat stops with its jets idle (its position if it is barely moving: a
        drifting boat's velocity is the drift, not way on)."""
        _, n, e, psi, u, v, _, _ = self.state
        if u < STOPPING_MIN_M_S:
            return n, e
        c, s = math.cos(psi), math.sin(psi)
        vn, ve = u * c - v * s, u * s + v * c
        k = self.nav_p.NAV_BRAKE_TC       # coasting distance T_b u, along the velocity
        return n + vn * k, e + ve * k

    def approach_point(self, target: tuple[float, float]) -> tuple[float, float] | None:
        """Where to fly the last part to ``target`` from, to arrive there heading up the drift
        (``GoThenStay``): APPROACH_TURN_RADII turning circles downstream of it, in the drift the
        guidance has measured -- None while that estimate has not settled
        (``PathFollower.drift_settled``), if it is weaker than the station keeper's least drift,
        or if the boat is nearer the target than twice that distance (``approach_too_near``)."""
        cn, ce = self.follower.drift_ne
        c = math.hypot(cn, ce)
        if not self.follower.drift_settled or c < DRIFT_MIN_M_S or self.approach_too_near(target):
            return None
        length = APPROACH_TURN_RADII * self.keeper.p.turn_radius_m
        return target[0] + length * cn / c, target[1] + length * ce / c

    def approach_too_near(self, target: tuple[float, float]) -> bool:
        """The boat is too near ``target`` for an approach up the drift to be planned now."""
        length = APPROACH_TURN_RADII * self.keeper.p.turn_radius_m
        n, e = self.position_ne()
        return math.hypot(target[0] - n, target[1] - e) < 2.0 * length

    # ------------------------------------------------------------------ flying
    def track(self, state: NavState) -> None:
        """The state this tick's legs and station keeping fly on; the drift estimate learns
        from it (a mode that navigates calls this first, every tick)."""
        self.state = state
        self.follower.learn_drift(state.psi_rad, state.u_m_s, state.v_m_s, state.r_rad_s,
                                  state.dt_s)

    def restart(self, state: NavState) -> None:
        """A mode starts navigating from ``state``: the next leg or station is set up anew."""
        self.state = state
        self._key = None

    def clear_output(self) -> None:
        """No navigation this tick (the status then shows no target)."""
        self.output = None
        self._following = self._station = False

    def fly_leg(self, origin: tuple[float, float] | None, dest: tuple[float, float] | None,
                speed_m_s: float, radius_m: float, next_dest: tuple[float, float] | None,
                key: object, join: bool = False) -> bool:
        """Follow the leg origin -> dest at ``speed_m_s``, at most SPEED_MAX (a leg planned
        at the speed it is flown); True when dest is reached.  ``join``: only dest is the
        operator's (RTL, GUIDED), so the leg begins where the turn onto it ends
        (``join_point``) -- the boat is not entering it at a planned wheel-over point."""
        assert origin is not None and dest is not None
        speed_m_s = min(speed_m_s, self.speeds.SPEED_MAX)
        t, n, e, psi, u, v, r, dt = self.state
        follower = self.follower
        if key != self._key:
            self._key = key
            if join:
                origin = self.join_point(origin, dest, speed_m_s)
            follower.set_leg(make_leg(origin, dest, speed_m_s, radius_m, next_dest, follower.p,
                                      follower.drift_ne))
        elif follower.leg is not None and speed_m_s != follower.leg.speed_m_s:
            follower.set_speed(speed_m_s)
        done = follower.update(n, e, psi, u, r, dt, v)
        self.output = (follower.u_d, follower.psi_d)
        self._following = True
        self._station = False
        return done

    def join_point(self, origin: tuple[float, float], dest: tuple[float, float],
                   speed_m_s: float) -> tuple[float, float]:
        """Where a leg to ``dest`` that the boat joins from its present state begins: where the
        turn onto it ends (``turn_end_ne``: the turn rollout, the drift estimate added), so
        the line runs from where the boat can first hold it.  A forward-only jet boat cannot
        pivot: a line from where it stands, pointing away, is one it swings a turning
        diameter off and then converges onto, overshooting it.  ``origin`` is kept when the
        boat already points along the leg (within TURN_DONE_RAD), or when what would be left of
        the leg after the turn is shorter than twice the turn's own displacement (too near
        ``dest`` for a line to be planned from the turn's end).
        The leg's heading and the turn depend on each other: two fixed-point steps."""
        _, n, e, psi, u, _, r, _ = self.state
        follower = self.follower
        pi_leg = math.atan2(dest[1] - e, dest[0] - n)
        if abs(wrap_pi(pi_leg - psi)) <= TURN_DONE_RAD:
            return origin
        jn, je = n, e
        for _ in range(2):
            dn, de = turn_end_ne(psi, r, u, pi_leg, follower.drift_ne, speed_m_s,
                                 follower.p.turn_speed_m_s, follower.p)
            jn, je = n + dn, e + de
            pi_leg = math.atan2(dest[1] - je, dest[0] - jn)
        if math.hypot(dest[0] - jn, dest[1] - je) < 2.0 * math.hypot(jn - n, je - e):
            return origin
        return jn, je

    def keep_station(self, point: tuple[float, float] | None, key: object) -> None:
        assert point is not None
        t, n, e, psi, u, v, r, dt = self.state
        keeper = self.keeper
        if key != self._key:
            self._key = key
            keeper.start(point, n, e, psi, u, self.follower.drift_ne)
        keeper.update(t, n, e, psi, u, v, r, dt)
        self.output = None if keeper.idle else (keeper.u_d, keeper.psi_d)
        self._following = False
        self._station = True

    # ------------------------------------------------------------------ MissionContext
    def now(self) -> float:
        return self.state.t_s

    def position_ne(self) -> tuple[float, float]:
        return self.state.north_m, self.state.east_m

    def item_ne(self, item: MissionItem) -> tuple[float, float]:
        ne = self._mission_ne.get(item.seq)
        if ne is None:
            ne = self._mission_ne[item.seq] = self.to_ne(item.lat_deg, item.lon_deg)
        return ne

    def default_speed(self) -> float:
        return self.wp.WP_SPEED or self.speeds.CRUISE_SPEED

    def wp_radius(self) -> float:
        return self.wp.WP_RADIUS

    def do_servo(self, servo: int, pulse_us: int) -> tuple[bool, str]:
        return self.actions.aux.set_servo(servo, pulse_us)

    def do_relay(self, relay: int, on: bool) -> tuple[bool, str]:
        return self.actions.aux.set_relay(relay, on)

    def do_set_home(self, lat_deg: float | None, lon_deg: float | None) -> tuple[bool, str]:
        return self.actions.set_home(lat_deg, lon_deg)

    def event(self, kind: str, detail: str) -> None:
        self._event(kind, detail)

    # ------------------------------------------------------------------ status
    def status_parts(self, flying_mission: bool) -> tuple:
        """What the status of this tick is made of, taken now (cheap: the core takes it every
        tick and builds the NavStatus with ``status_of`` only when the status is read)."""
        ex = self.executor
        mission_mode = (MISSION_MODE_MISSION if flying_mission else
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
        n, e = self.state.north_m, self.state.east_m
        if self._following:
            leg = self.follower.leg
            assert leg is not None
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


class GoThenStay:
    """A leg from where it begins to a point, then (``stay``) station keeping there: the way
    RTL goes home and GUIDED goes to its target.  ``arrived`` once the point is reached.

    A boat that will keep station in a drift it has measured (``Navigator.approach_point``)
    flies the last part up the drift, from a point downstream: holding station takes the bow
    into the drift, and a forward-only jet boat cannot turn on the spot -- the jet a turn takes
    pushes it on (the yaw and surge accelerations of one jet are in the ratio (B/2) m / I_z),
    so the turn is flown under way on the way in (the approach leg's wheel-over onto the last
    part), not at the point."""

    def __init__(self, origin: tuple[float, float], target: tuple[float, float]) -> None:
        self.origin = origin
        self.target = target
        self.arrived = False
        self.approach: tuple[float, float] | None = None   # the point the last part is flown from
        self._planned = False             # the approach decided (a point, or none)
        self._at_approach = False

    def fly(self, nav: Navigator, speed_m_s: float, stay: bool) -> None:
        if not self.arrived:
            if stay and not self._planned:
                # planned as soon as the drift estimate has settled (the guidance learns it on
                # the way), and no later than the boat is too near: then the leg is kept
                self.approach = nav.approach_point(self.target)
                self._planned = self.approach is not None or nav.approach_too_near(self.target)
                if self.approach is not None:
                    self.origin = nav.position_ne()
            if self.approach is not None and not self._at_approach:
                self._at_approach = nav.fly_leg(self.origin, self.approach, speed_m_s, nav.wp_radius(),
                                                self.target, ("approach", self), join=True)
                return
            # (identities: no id() reused); from the approach point the turn onto the last
            # part is the approach leg's wheel-over, not a join
            self.arrived = nav.fly_leg(self.approach or self.origin, self.target, speed_m_s,
                                       nav.wp_radius(), None, ("go", self), join=self.approach is None)
            if self.arrived:
                nav.event("mission", "reached destination")
            return
        if stay:
            nav.keep_station(self.target, ("stay", self))
