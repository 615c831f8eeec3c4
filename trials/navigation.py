"""The navigation scenarios of docs/scenarios.md: survey, transit, launch, loiter, rtl, fence,
and the field scenario smartrtl.

Each scenario is an operator's session with the whole autopilot (``trials.stack.StackPilot``):
it sets the parameters the operator would, uploads its mission (and fence) through the MAVLink
mission protocol (``trials.uplink``: MISSION_COUNT / MISSION_ITEM_INT to the link's
MissionServer, in process), arms, selects the mode (AUTO for missions) and lets the autopilot
fly until it reports the mission complete -- or, where the plan ends at home (RTL, a
RETURN_TO_LAUNCH item), until ``HOME_WINDOW_S`` after it reports arrival there -- or the
duration ends.  Geometry is in the local north-east frame of home (the simulator's origin).

Metrics, all from the simulator's true state (``nav_`` fields from the autopilot's estimate):

* legs are the ones the autopilot flies (its active leg at each sample: mission legs, the RTL
  leg from where RTL began, a GUIDED leg), compared with the planned line through their end
  points.  A sample belongs to its leg's *turn* while its along-track position is less than
  ``TURN_REGION_M`` (15 m) from the leg's start, to the leg otherwise.
* ``xtrack_rms_m`` / ``xtrack_max_m``: distance from the leg's line, legs outside their turn;
  ``nav_xtrack_rms_m`` the same for the estimated position (the path following alone).
* ``turn_xtrack_max_m``: the overshoot of turns -- the largest distance beyond the new leg's
  line on the outside of the turn (the side away from the previous leg) within the turn
  region; on a first leg (no turn before it) either side.  ``turn_cut_max_m``: the largest
  distance on the inside (how much the turn anticipation cuts the corner).
* ``yaw_change_deg``: total absolute heading change over the run (to "Mission Complete" where
  the mission completes); ``turn_angle_total_deg``: what the planned legs need (the sum of the
  path-angle changes, from the start heading); ``heading_change_needed_deg``: the same for the
  headings the boat holds on each leg (the path angle less the crab the drift asks for, the
  median heading over the leg outside its turn): a boat that holds the lines in a cross-
  current must turn at least this much.  ``net_rotation_deg``: the heading at the end less
  the heading at the start, unwrapped (a boat that spins shows whole turns of 360 deg).
* ``leg_speed_error_mps``: mean |u - u_d| on the legs outside their turns while the commanded
  speed is the leg's cruise speed (not braking for a turn or a stop).
* ``final_wp_error_m``: the closest approach to the last waypoint, the run going on after
  "Mission Complete" until the boat has stopped there (MIS_DONE_BEHAVE loiter), 30 s at most.
* ``home_error_m`` / ``home_error_max_m``: from the first tick at which the autopilot reports
  arrival at home (RTL's ``arrived``; a mission ending in RETURN_TO_LAUNCH: "Mission
  Complete") over the next ``HOME_WINDOW_S``, the mean / largest distance of the true position
  from home; the run ends when that window is complete (a boat holding station against a
  current never stops, so the end is not "stopped").  ``home_arrived``: arrival was reported;
  ``home_window_s``: how much of the window the duration left (``HOME_WINDOW_S`` but for a
  late arrival).
* ``fence_margin_min_m`` (smartrtl): the smallest signed distance of the true position inside
  every fence polygon of the plan over the run (negative: the boat crossed one), from the
  plan's fence geometry (``fence_margin_min_m``).
* the others as docs/scenarios.md lists them; fields that do not apply are null.

smartrtl: the boat at rest at home at the mouth of a dog-leg channel (``CHANNEL_LEG_M`` north,
then as far east, or ``--leg-length``; ``CHANNEL_WIDTH_M`` wide, closed at its far end), the land either side
uploaded as exclusion fences (FENCE_ACTION Smart RTL), flies a mission up the channel to its
far end; at "Mission Complete" the mode becomes SMART_RTL (``run``'s ``return_mode``: RTL
instead shows the straight way home crossing the land).  The run ends ``HOME_WINDOW_S`` after
the return mode reports arrival.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace

from apps.sitl_main import power_spec
from autopilot.battery import BattParameters
from autopilot.control import DEFAULT_CONTROLLER
from autopilot.modes import ModeNumber
from autopilot.navigation import items as it
from autopilot.navigation.fence import FENCE_ACTION_RTL, FENCE_ACTION_SMART_RTL, FenceSet, LocalFence
from autopilot.navigation.guidance import LAWS
from autopilot.navigation.items import MissionItem
from hal.geodesy import LocalFrame, wrap_pi
from sim.battery import PowerSpec, pod_power_w
from sim.environment import TRIALS_CURRENT, TRIALS_WIND, CurrentSpec, Environment
from sim.simulator import Simulator
from trials.missions import Step, dog_leg_channel, exclusion_fence, lawnmower, mission_items, polygon_fence
from trials.scenarios import RunOptions
from trials.stack import StackPilot, preroll_s, shifted_environment
from trials.uplink import upload

TURN_REGION_M = 15.0
LOITER_WINDOW_FROM_S = 30.0
STOPPED_M_S = 0.15                # survey/transit: stopped at the last waypoint below this
SETTLE_S = 30.0                   # after "Mission Complete": until stopped, at most this long
HOME_WINDOW_S = 30.0              # home_error_m: measured over this long after arrival
RTL_T_S = 60.0                    # the rtl scenario's mode change
FENCE_HALF_M = 60.0               # the fence scenario's 120 m x 120 m inclusion square
LAUNCH_SITE = (150.0, 0.0)        # north, east m: 150 m north of home
RELEASE_SERVO, RELEASE_PULSE_US = 9, 1900
CHANNEL_LEG_M, CHANNEL_WIDTH_M = 150.0, 30.0     # the smartrtl scenario's dog-leg channel


@dataclass(frozen=True, slots=True)
class NavScenario:
    name: str
    summary: str
    duration_s: float
    current: CurrentSpec
    condition: str = "lightship"
    speed_m_s: float = 1.5
    start_heading_deg: float = 0.0
    under_way: bool = False
    ends_home: bool = False           # runs until HOME_WINDOW_S after arriving home


NAV_SCENARIOS: dict[str, NavScenario] = {s.name: s for s in (
    NavScenario("survey", "lawnmower survey: --legs 4 legs of --leg-length 100 m north/south, "
                "--spacing 20 m, 1.5 m/s, 0.3 m/s cross-current", 900.0, CurrentSpec(0.3, 90.0)),
    NavScenario("transit", "300 m toward 045 at 2.0 m/s, then 150 m toward 315, 0.3 m/s current "
                "toward 000", 600.0, CurrentSpec(0.3, 0.0), speed_m_s=2.0),
    NavScenario("launch", "full displacement: 150 m to the site at 1.5 m/s, DO_SET_SERVO releases "
                "the AUV, 30 s loiter, RTL", 600.0, TRIALS_CURRENT, condition="full", ends_home=True),
    NavScenario("loiter", "LOITER at home from t = 0 for 240 s, 0.2 m/s current toward 345",
                240.0, CurrentSpec(0.2, 345.0)),
    NavScenario("rtl", "under way at 1.5 m/s toward 045, RTL at t = 60 s", 400.0, TRIALS_CURRENT,
                start_heading_deg=45.0, under_way=True, ends_home=True),
    NavScenario("fence", "120 m x 120 m inclusion fence about home (FENCE_ACTION RTL), a mission "
                "leg that leaves it", 600.0, TRIALS_CURRENT, ends_home=True),
    NavScenario("smartrtl", "up a dog-leg channel 30 m wide (2 x 150 m, land as exclusion fences) at "
                "1.5 m/s, then SMART_RTL home; 0.2 m/s current along the first leg", 900.0,
                CurrentSpec(0.2, 0.0), ends_home=True),
    NavScenario("battery", "the survey plan repeated, the packs charged to cross BATT_LOW_VOLT about "
                "half way through it; the low-battery action (RTL) brings the boat home", 1800.0,
                CurrentSpec(0.3, 90.0), ends_home=True),
)}


@dataclass(frozen=True, slots=True)
class Plan:
    """What the scenario uploads, in the frame of home; ``waypoints_ne`` for the plot."""

    mission: list[MissionItem]
    fence: list[MissionItem] = field(default_factory=list)
    waypoints_ne: list[tuple[float, float]] = field(default_factory=list)
    fence_ne: list[tuple[float, float]] = field(default_factory=list)
    land_ne: list[list[tuple[float, float]]] = field(default_factory=list)   # exclusion polygons


def plan(sc: NavScenario, opt: RunOptions, frame: LocalFrame) -> Plan:
    """The scenario's own plan (or the ``--mission`` file's)."""
    speed = opt.speed_m_s if opt.speed_m_s is not None else sc.speed_m_s
    if opt.mission_file is not None:
        from ground.mission_file import load
        loaded = load(opt.mission_file)
        points = [frame.to_ned(i.lat_deg, i.lon_deg)[:2] for i in loaded.mission[1:]
                  if i.command in (it.NAV_WAYPOINT, it.NAV_LOITER_TIME, it.NAV_LOITER_UNLIM)]
        return Plan(list(loaded.mission), list(loaded.fence), [(0.0, 0.0), *points])
    if sc.name == "survey":
        points = lawnmower(opt.legs or 4, opt.leg_length_m or 100.0, opt.spacing_m or 20.0)
        steps = [Step(it.DO_CHANGE_SPEED, param1=1, param2=speed)]
        steps += [Step(it.NAV_WAYPOINT, n, e) for n, e in points]
        return Plan(mission_items(frame, steps), waypoints_ne=[(0.0, 0.0), *points])
    if sc.name == "transit":
        a = (300.0 * math.cos(math.radians(45.0)), 300.0 * math.sin(math.radians(45.0)))
        b = (a[0] + 150.0 * math.cos(math.radians(315.0)), a[1] + 150.0 * math.sin(math.radians(315.0)))
        steps = [Step(it.DO_CHANGE_SPEED, param1=1, param2=speed), Step(it.NAV_WAYPOINT, *a),
                 Step(it.NAV_WAYPOINT, *b)]
        return Plan(mission_items(frame, steps), waypoints_ne=[(0.0, 0.0), a, b])
    if sc.name == "launch":
        # ArduPilot semantics: a DO item runs when the NAV item before it starts, so the
        # release follows the loiter at the site and runs on arriving there.
        steps = [Step(it.DO_CHANGE_SPEED, param1=1, param2=speed), Step(it.NAV_WAYPOINT, *LAUNCH_SITE),
                 Step(it.NAV_LOITER_TIME, *LAUNCH_SITE, param1=30.0),
                 Step(it.DO_SET_SERVO, param1=RELEASE_SERVO, param2=RELEASE_PULSE_US),
                 Step(it.NAV_RETURN_TO_LAUNCH)]
        return Plan(mission_items(frame, steps), waypoints_ne=[(0.0, 0.0), LAUNCH_SITE, (0.0, 0.0)])
    if sc.name == "battery":
        return battery_plan(opt, frame, speed)
    if sc.name == "fence":
        h = FENCE_HALF_M
        square = [(-h, -h), (h, -h), (h, h), (-h, h)]
        steps = [Step(it.DO_CHANGE_SPEED, param1=1, param2=speed), Step(it.NAV_WAYPOINT, 100.0, 0.0)]
        return Plan(mission_items(frame, steps), polygon_fence(frame, square),
                    [(0.0, 0.0), (100.0, 0.0)], square)
    if sc.name == "smartrtl":
        return channel_plan(frame, speed, opt.leg_length_m or CHANNEL_LEG_M)
    return Plan([])


def channel_plan(frame: LocalFrame, speed_m_s: float, leg_m: float) -> Plan:
    """Up the dog-leg channel (legs of ``leg_m``) to its far end; its land as exclusion fences."""
    if leg_m < 2.0 * CHANNEL_WIDTH_M:
        raise ValueError(f"--leg-length {leg_m:g}: the channel's legs must be at least twice its "
                         f"width ({2.0 * CHANNEL_WIDTH_M:g} m)")
    points, land = dog_leg_channel(leg_m, CHANNEL_WIDTH_M)
    steps = [Step(it.DO_CHANGE_SPEED, param1=1, param2=speed_m_s)] + [Step(it.NAV_WAYPOINT, n, e)
                                                                       for n, e in points]
    return Plan(mission_items(frame, steps), exclusion_fence(frame, land), [(0.0, 0.0), *points],
                land_ne=land)


# ----------------------------------------------------------------------------- the run
@dataclass
class NavTrace:
    """Samples at the control rate (true state, estimate and the autopilot's leg)."""

    t: list[float] = field(default_factory=list)
    north: list[float] = field(default_factory=list)
    east: list[float] = field(default_factory=list)
    est_north: list[float] = field(default_factory=list)
    est_east: list[float] = field(default_factory=list)
    psi: list[float] = field(default_factory=list)
    u: list[float] = field(default_factory=list)
    u_d: list[float] = field(default_factory=list)
    leg: list[int] = field(default_factory=list)          # index into legs, -1: none
    legs: list[tuple] = field(default_factory=list)       # (an, ae, bn, be, speed) sim frame
    mode: list[int] = field(default_factory=list)
    port: list[float] = field(default_factory=list)       # the plant's applied jet commands, 0..1
    stbd: list[float] = field(default_factory=list)


class _Recorder:
    """Samples the stack after every tick; converts the autopilot's legs to the sim frame."""

    def __init__(self, pilot: StackPilot) -> None:
        self.pilot, self.ap, self.sitl = pilot, pilot.ap, pilot.sitl
        self.tr = NavTrace()
        self._leg_obj = None
        self._leg_index = -1
        self.station_point: tuple[float, float] | None = None

    def _to_sim(self, n: float, e: float) -> tuple[float, float]:
        lat, lon = self.ap.nav.to_deg(n, e)
        sn, se, _ = self.sitl.frame.to_ned(lat, lon)
        return sn, se

    def sample(self) -> None:
        ap, tr, sim = self.ap, self.tr, self.pilot.sim
        north, east, psi, u, _, _ = sim.x               # the true state (sitl.truth's fields)
        st = ap.status
        nav = ap.nav
        leg = nav.follower.leg if nav._following else None
        if leg is not None and leg is not self._leg_obj:
            ends = (leg.an, leg.ae, leg.bn, leg.be)
            if self._leg_obj is None or ends != (self._leg_obj.an, self._leg_obj.ae, self._leg_obj.bn,
                                                 self._leg_obj.be) or self._leg_index < 0:
                tr.legs.append((*self._to_sim(leg.an, leg.ae), *self._to_sim(leg.bn, leg.be),
                                leg.speed_m_s))
                self._leg_index = len(tr.legs) - 1
            else:                          # the same leg at a new speed (DO_CHANGE_SPEED)
                tr.legs[self._leg_index] = tr.legs[self._leg_index][:4] + (leg.speed_m_s,)
            self._leg_obj = leg
        if nav._station:
            self.station_point = self._to_sim(*nav.keeper.point)
        est = st.estimate
        en, ee = (self.sitl.frame.to_ned(*est.lat_lon_deg)[:2] if est is not None
                  else (math.nan, math.nan))
        tr.t.append(sim.t_s - self.pilot.offset_s)
        tr.north.append(north)
        tr.east.append(east)
        tr.est_north.append(en)
        tr.est_east.append(ee)
        tr.psi.append(psi)
        tr.u.append(u)
        tr.u_d.append(st.u_d_m_s)
        tr.leg.append(self._leg_index if leg is not None else -1)
        tr.mode.append(int(st.mode))
        tr.port.append(sim.applied[0])
        tr.stbd.append(sim.applied[1])


def resolve(name: str, opt: RunOptions) -> tuple[NavScenario, Environment]:
    sc = NAV_SCENARIOS[name]
    sc = replace(sc, condition=opt.condition or sc.condition)
    wind = None if opt.calm else (opt.wind or TRIALS_WIND)
    current = None if opt.calm else (opt.current or sc.current)
    return sc, Environment(wind=wind, current=current)


def plant_for(sc: NavScenario, env: Environment, opt: RunOptions) -> tuple[Simulator, float]:
    """The simulator a (resolved) navigation scenario flies, its events shifted by the
    pre-roll, and the pre-roll (s); ``usv-sim physics`` serves it."""
    offset = preroll_s(sc.under_way)
    return Simulator(condition=sc.condition, env=shifted_environment(env, offset), seed=opt.seed,
                     dt_s=opt.dt_s, psi0_rad=math.radians(sc.start_heading_deg), plant=opt.plant,
                     power=battery_power(sc, opt)), offset


def run(name: str, opt: RunOptions, return_mode: int = ModeNumber.SMART_RTL,
        plant: tuple[Simulator, float] | None = None) -> tuple[dict, NavTrace, Plan]:
    """Fly one navigation scenario; returns the JSON document, the trace and the plan
    (``return_mode``: the mode the smartrtl scenario selects at the end of its mission;
    ``plant``: (simulator, pre-roll s) flown instead of the scenario's own, the peer
    benchmark's speed hold: a mission on the mass-drop-tow trial's plant)."""
    wall0 = time.perf_counter()
    sc, env = resolve(name, opt)
    controller = opt.controller or DEFAULT_CONTROLLER
    built, offset = (plant if plant is not None else (None, preroll_s(sc.under_way)) if opt.physics
                     else plant_for(sc, env, opt))
    checks: dict[str, object] = {}
    the_plan: list[Plan] = []

    def before_arm(pilot: StackPilot) -> None:
        battery_setup(pilot, opt)
        the_plan.append(plan(sc, opt, pilot.sitl.frame))
        if sc.name == "fence":      # arming must be refused while outside the inclusion fence
            pilot.ap.params.set_many({"FENCE_ENABLE": 1, "FENCE_ACTION": FENCE_ACTION_RTL})
            far = polygon_fence(pilot.sitl.frame, [(200.0, 200.0), (300.0, 200.0), (300.0, 300.0),
                                                   (200.0, 300.0)])
            upload(pilot.ap, far, it.MISSION_TYPE_FENCE)
            while pilot.ap.prearm_failure() == "EKF not converged" and pilot.ap.status.t_s < 0.7:
                pilot.stack.loop.run(pilot.ap.status.t_s + 0.1)
            pilot.stack.loop.run(pilot.ap.status.t_s + 0.02)      # one fence check
            ok, reason = pilot.ap.arm()
            checks["arming_refused_outside_fence"] = not ok
            checks["arming_refusal"] = reason
        p = the_plan[0]
        if p.fence:                          # the plan's fence is meant to act (RTL on a breach)
            pilot.ap.params.set_many({"FENCE_ENABLE": 1, "FENCE_ACTION": FENCE_ACTION_SMART_RTL
                                      if sc.name == "smartrtl" and return_mode == ModeNumber.SMART_RTL
                                      else FENCE_ACTION_RTL})
        upload(pilot.ap, p.fence, it.MISSION_TYPE_FENCE)
        if p.mission:
            upload(pilot.ap, p.mission, it.MISSION_TYPE_MISSION)

    pilot = StackPilot(built, offset, controller=controller, gains=opt.gains, feedback=opt.feedback,
                       faults=opt.faults, seed=opt.seed, under_way=sc.under_way,
                       rate_hz=opt.control_rate_hz, before_arm=before_arm,
                       setpoint=(sc.speed_m_s, math.radians(sc.start_heading_deg))
                       if sc.under_way else None, physics=opt.physics)
    ap = pilot.ap
    if opt.guidance:
        ap.params.set("NAV_GUIDANCE", LAWS.index(opt.guidance))
    p = the_plan[0]
    home_true = (pilot.sitl.truth.north_m, pilot.sitl.truth.east_m) if not sc.under_way else (0.0, 0.0)
    rec = _Recorder(pilot)
    batt = BatteryRecorder(pilot) if pilot.sim.power is not None else None
    if sc.name == "loiter":
        _select(ap, ModeNumber.LOITER)
    elif not sc.under_way:
        _select(ap, ModeNumber.AUTO)
    n = int(round(sc.duration_s * opt.control_rate_hz))
    Ts = 1.0 / opt.control_rate_hz
    end: dict = {"t": sc.duration_s, "arrived_t": None}
    rtl_started = False
    for k in range(n + 1):
        rec.sample()
        if batt is not None:
            batt.sample()
        t = k * Ts
        if sc.name == "rtl" and not rtl_started and t >= RTL_T_S - 1e-9:
            pilot.closed_loop = False
            _select(ap, ModeNumber.RTL)
            rtl_started = True
        if sc.name == "smartrtl" and not rtl_started and ap.nav.executor.state == "complete":
            _select(ap, ModeNumber(return_mode))     # at the far end: home
            rtl_started = True
        if _finished(sc, ap, pilot, end, t):
            break
        if k < n:
            pilot.advance((k + 1) * Ts, *((sc.speed_m_s, math.radians(sc.start_heading_deg))
                                          if pilot.closed_loop else ()))
    estimation, events = pilot.finish()
    events.sort(key=lambda e: e["t"])
    metrics = trace_metrics(sc, rec.tr, events, p, home_true, end, rec.sitl.frame)
    metrics.update({k: v for k, v in checks.items() if k == "arming_refused_outside_fence"})
    if batt is not None:
        metrics.update(battery_metrics(rec.tr, batt, events))
    doc = {
        "scenario": name, "controller": controller, "guidance": ap.nav.follower.p.law, "seed": opt.seed,
        "duration_s": round(end["t"], 2), "wall_time_s": round(time.perf_counter() - wall0, 3),
        "metrics": {k: (round(v, 4) if isinstance(v, float) else v) for k, v in metrics.items()},
        "events": events, "condition": sc.condition, "feedback": opt.feedback,
        "environment": {"wind": [env.wind.speed_m_s, env.wind.from_deg] if env.wind else None,
                        "current": [env.current.speed_m_s, env.current.toward_deg] if env.current else None},
        "plant": opt.plant.options(),
        "plan": {"waypoints_ne": [[round(a, 2), round(b, 2)] for a, b in p.waypoints_ne],
                 "fence_ne": [list(v) for v in p.fence_ne] or None,
                 "mission_items": len(p.mission)},
    }
    if p.land_ne:
        doc["plan"]["land_ne"] = [[list(v) for v in polygon] for polygon in p.land_ne]
    if "arming_refusal" in checks:
        doc["arming_refusal"] = checks["arming_refusal"]
    if batt is not None:
        doc["battery"] = batt.summary(opt)
    if opt.feedback == "estimate":
        doc["estimation"] = estimation
    return doc, rec.tr, p


def _select(ap, mode: ModeNumber) -> None:
    ok, reason = ap.set_mode(mode, "scenario")
    if not ok:
        raise ValueError(f"the autopilot refused {mode.name}: {reason}")


def _finished(sc: NavScenario, ap, pilot: StackPilot, end: dict, t: float) -> bool:
    ex = ap.nav.executor
    if sc.ends_home:
        returning = ap.mode in (ModeNumber.RTL, ModeNumber.SMART_RTL) and getattr(ap.active, "arrived", False)
        if end["arrived_t"] is None and (returning or (sc.name != "smartrtl" and ap.mode == ModeNumber.AUTO
                                                       and ex.state == "complete")):
            end["arrived_t"] = t
        if end["arrived_t"] is not None and t - end["arrived_t"] >= HOME_WINDOW_S - 1e-9:
            end["t"] = t
            return True
        return False
    if sc.name in ("survey", "transit") and ex.state == "complete":
        # complete; the run goes on until the boat has stopped there (30 s at most), so that
        # the closest approach to the last waypoint is measured, not the acceptance radius
        end.setdefault("complete_t", t)
        s = pilot.sitl.truth
        if math.hypot(s.u_m_s, s.v_m_s) < STOPPED_M_S or t - end["complete_t"] >= SETTLE_S:
            end["t"] = t
            return True
    return False


# ----------------------------------------------------------------------------- metrics
def _line_errors(n: float, e: float, leg: tuple) -> tuple[float, float]:
    """(along-track from the leg's start, signed cross-track, + to starboard)."""
    an, ae, bn, be = leg[:4]
    length = math.hypot(bn - an, be - ae)
    if length < 1e-6:
        return 0.0, math.hypot(n - bn, e - be)
    c, s = (bn - an) / length, (be - ae) / length
    dn, de = n - an, e - ae
    return dn * c + de * s, -dn * s + de * c


def _inside_sign(legs: list[tuple], k: int) -> float:
    """+1 / -1: the side of leg k's line the previous leg comes from (0: no previous leg)."""
    if k == 0:
        return 0.0
    prev = legs[k - 1]
    _, y = _line_errors(prev[0], prev[1], legs[k])
    return math.copysign(1.0, y) if abs(y) > 1e-6 else 0.0


def trace_metrics(sc: NavScenario, tr: NavTrace, events: list[dict], p: Plan,
                  home: tuple[float, float], end: dict, frame: LocalFrame | None = None) -> dict:
    """The metrics of the module docstring from a run's truth (any autopilot's: the peer
    benchmark feeds ArduPilot's runs through it too).

    ``tr``: the true state in the simulator's frame at scenario time ``t``, with the leg the
    autopilot flew at each sample (``leg``, an index into ``legs``, -1 for none) and its
    commanded speed ``u_d``; ``events``: ``{"t", "kind", "detail"}`` with the mission's
    ``"reached item N"`` and ``"Mission Complete"``, the mode change ``"... -> AUTO"`` and
    ``"payload"``; ``p``: the plan flown; ``home``: the true home; ``end``: ``t`` (the run's
    end), ``arrived_t`` (arrival at home, or None) and, where the mission completed,
    ``complete_t``; ``frame``: the plan's local frame (the smartrtl fence margin needs it)."""
    legs = tr.legs
    xt, xt_est, overshoot, cut, speed_err = [], [], [0.0], [0.0], []
    inside = [_inside_sign(legs, k) for k in range(len(legs))]
    for i, k in enumerate(tr.leg):
        if k < 0:
            continue
        s, y = _line_errors(tr.north[i], tr.east[i], legs[k])
        if s >= TURN_REGION_M:
            xt.append(y)
            _, y_est = _line_errors(tr.est_north[i], tr.est_east[i], legs[k])
            if math.isfinite(y_est):
                xt_est.append(y_est)
            if abs(tr.u_d[i] - legs[k][4]) < 1e-6:
                speed_err.append(abs(tr.u[i] - tr.u_d[i]))
        elif s > -TURN_REGION_M:
            side = inside[k]
            if side == 0.0:
                overshoot.append(abs(y))
            else:
                overshoot.append(max(0.0, -side * y))
                cut.append(max(0.0, side * y))
    reached = [e for e in events if e["kind"] == "mission" and e["detail"].startswith("reached item")]
    complete = [e for e in events if e["kind"] == "mission" and e["detail"] == "Mission Complete"]
    auto_t0 = next((e["t"] for e in events if e["kind"] == "mode" and "-> AUTO" in e["detail"]), None)
    nav_items = [i for i in p.mission[1:] if i.command <= 95] if p.mission else []
    m = {
        "xtrack_rms_m": _rms(xt), "xtrack_max_m": max(map(abs, xt), default=None),
        "nav_xtrack_rms_m": _rms(xt_est),
        "turn_xtrack_max_m": max(overshoot) if legs else None,
        "turn_cut_max_m": max(cut) if legs else None,
        "waypoints_reached": len({e["detail"] for e in reached}) if p.mission else None,
        "waypoints_total": len(nav_items) if p.mission else None,
        "mission_complete": bool(complete) if p.mission else None,
        "mission_time_s": (complete[0]["t"] - (auto_t0 or 0.0)) if complete else None,
        "final_wp_error_m": _closest(tr, p.waypoints_ne[-1]) if sc.name in ("survey", "transit")
        else None,
        "yaw_change_deg": _yaw_change(tr, end.get("complete_t")),
        "net_rotation_deg": _net_rotation(tr),
        "turn_angle_total_deg": _turn_angle_total(legs, tr.psi[0] if tr.psi else 0.0),
        "heading_change_needed_deg": _heading_change_needed(tr),
        "leg_speed_error_mps": sum(speed_err) / len(speed_err) if speed_err else None,
        "loiter_p95_m": None, "loiter_mean_m": None,
        "home_error_m": None, "home_error_max_m": None, "fence_action_delay_s": None,
    }
    if sc.name == "loiter":
        dist = sorted(math.hypot(n - home[0], e - home[1])
                      for t, n, e in zip(tr.t, tr.north, tr.east) if t >= LOITER_WINDOW_FROM_S)
        m["loiter_p95_m"] = dist[max(0, int(math.ceil(0.95 * len(dist))) - 1)] if dist else None
        m["loiter_mean_m"] = sum(dist) / len(dist) if dist else None
    if sc.name == "fence":
        m["fence_action_delay_s"] = _fence_delay(tr, events)
    if sc.name == "launch":
        m.update(_launch_metrics(tr, events))
    if sc.name == "smartrtl" and frame is not None:
        m["fence_margin_min_m"] = fence_margin_min_m(tr.north, tr.east,
                                                     FenceSet.from_items(p.fence).local(frame))
    if sc.ends_home:
        m.update(_home_metrics(tr, home, end["arrived_t"]))
    return m


def _home_metrics(tr: NavTrace, home: tuple[float, float], arrived_t: float | None) -> dict:
    """Distance of the true position from home over HOME_WINDOW_S from the arrival."""
    if arrived_t is None:
        return {"home_arrived": False, "home_window_s": None}
    window = [(t, math.hypot(n - home[0], e - home[1])) for t, n, e in zip(tr.t, tr.north, tr.east)
              if arrived_t - 1e-9 <= t <= arrived_t + HOME_WINDOW_S + 1e-9]
    dist = [d for _, d in window]
    return {"home_error_m": sum(dist) / len(dist), "home_error_max_m": max(dist),
            "home_arrived": True, "home_window_s": window[-1][0] - arrived_t}


def fence_margin_min_m(north: list[float], east: list[float], fence: LocalFence) -> float | None:
    """The smallest signed distance of a track (the true positions, in the frame of ``fence``)
    inside every fence, m: negative if it crossed one; None without a fence."""
    if not fence.present:
        return None
    return min((fence.clearance(n, e)[0] for n, e in zip(north, east)), default=None)


def _yaw_change(tr: NavTrace, until_t: float | None) -> float:
    """Total absolute heading change, to "Mission Complete" where there is one."""
    last = len(tr.t) if until_t is None else next((i for i, t in enumerate(tr.t) if t > until_t), len(tr.t))
    psi = tr.psi[:last]
    return math.degrees(sum(abs(wrap_pi(b - a)) for a, b in zip(psi, psi[1:])))


def _net_rotation(tr: NavTrace) -> float:
    """Heading at the end minus at the start, unwrapped: a boat that spins shows turns of 360."""
    return math.degrees(sum(wrap_pi(b - a) for a, b in zip(tr.psi, tr.psi[1:])))


def _rms(values: list[float]) -> float | None:
    return math.sqrt(sum(v * v for v in values) / len(values)) if values else None


def _closest(tr: NavTrace, point: tuple[float, float]) -> float | None:
    return min((math.hypot(n - point[0], e - point[1]) for n, e in zip(tr.north, tr.east)),
               default=None)


def _turn_angle_total(legs: list[tuple], psi0: float) -> float:
    angles = [math.atan2(l[3] - l[1], l[2] - l[0]) for l in legs
              if math.hypot(l[2] - l[0], l[3] - l[1]) > 1e-6]
    total, prev = 0.0, psi0
    for a in angles:
        total += abs(wrap_pi(a - prev))
        prev = a
    return math.degrees(total)


def _heading_change_needed(tr: NavTrace) -> float | None:
    """Sum of the changes between the median headings held on each leg outside its turn."""
    held: dict[int, list[float]] = {}
    for i, k in enumerate(tr.leg):
        if k >= 0 and _line_errors(tr.north[i], tr.east[i], tr.legs[k])[0] >= TURN_REGION_M:
            held.setdefault(k, []).append(tr.psi[i])
    if not held or not tr.psi:
        return None
    headings = []
    for k, leg in enumerate(tr.legs):
        if k in held:
            ref = held[k][0]
            offsets = sorted(wrap_pi(p - ref) for p in held[k])
            headings.append(ref + offsets[len(offsets) // 2])
        elif math.hypot(leg[2] - leg[0], leg[3] - leg[1]) > 1e-6:   # all turn: its path angle
            headings.append(math.atan2(leg[3] - leg[1], leg[2] - leg[0]))
    total, prev = 0.0, tr.psi[0]
    for h in headings:
        total += abs(wrap_pi(h - prev))
        prev = h
    return math.degrees(total)


def _fence_delay(tr: NavTrace, events: list[dict]) -> float | None:
    h = FENCE_HALF_M
    cross = next((t for t, n, e in zip(tr.t, tr.north, tr.east) if abs(n) > h or abs(e) > h), None)
    action = next((e["t"] for e in events if e["kind"] == "mode" and "(fence breach)" in e["detail"]), None)
    if cross is None or action is None:
        return None
    return action - cross


def _launch_metrics(tr: NavTrace, events: list[dict]) -> dict:
    release = next((e["t"] for e in events if e["kind"] == "payload"), None)
    out = {"release_error_m": None, "xtrack_max_after_release_m": None}
    if release is None:
        return out
    i = next(i for i, t in enumerate(tr.t) if t >= release)
    out["release_error_m"] = math.hypot(tr.north[i] - LAUNCH_SITE[0], tr.east[i] - LAUNCH_SITE[1])
    after = []
    for j in range(i, len(tr.t)):
        k = tr.leg[j]
        if k >= 0:
            s, y = _line_errors(tr.north[j], tr.east[j], tr.legs[k])
            if s >= TURN_REGION_M:
                after.append(abs(y))
    out["xtrack_max_after_release_m"] = max(after, default=None)
    return out


# ----------------------------------------------------------------------------- compare
COMPARED = ("xtrack_rms_m", "xtrack_max_m", "nav_xtrack_rms_m", "turn_xtrack_max_m", "yaw_change_deg",
            "mission_time_s")


def compare(name: str, guidances: list[str], seeds: int, opt: RunOptions) -> tuple[dict, dict]:
    """Each guidance law over seeds 0..K-1; metrics averaged."""
    wall0 = time.perf_counter()
    results, traces = {}, {}
    for law in guidances:
        docs = []
        for seed in range(seeds):
            doc, tr, p = run(name, replace(opt, guidance=law, seed=seed))
            docs.append(doc)
            if seed == 0:
                traces[law] = (tr, p, doc)
        avg = {}
        for key, value in docs[0]["metrics"].items():
            vals = [d["metrics"][key] for d in docs if isinstance(d["metrics"][key], (int, float))
                    and not isinstance(d["metrics"][key], bool)]
            avg[key] = round(sum(vals) / len(vals), 4) if vals and not isinstance(value, bool) else value
        results[law] = avg
    base = guidances[-1]
    reduction = {f"{g}_vs_{base}": _reduction(results[g]["xtrack_rms_m"], results[base]["xtrack_rms_m"])
                 for g in guidances[:-1]}
    return {"scenario": name, "seeds": seeds, "feedback": opt.feedback, "results": results,
            "xtrack_rms_reduction_percent": reduction,
            "wall_time_s": round(time.perf_counter() - wall0, 3)}, traces


def _reduction(a: float | None, b: float | None) -> float | None:
    if a is None or b is None or b == 0.0:
        return None
    return round((b - a) / b * 100.0, 1)


# ----------------------------------------------------------------------------- battery
def battery_power(sc: NavScenario, opt: RunOptions) -> PowerSpec | None:
    """The packs a navigation scenario models: the battery scenario's (charged by
    ``half_way_soc`` unless ``--battery-soc``), or any scenario's given ``--battery-capacity``
    or ``--battery-soc``; None for the others (the packs not modelled)."""
    if sc.name != "battery" and opt.battery_capacity_Ah is None and opt.battery_soc is None:
        return None
    spec = power_spec(opt.battery_capacity_Ah, None)
    soc = opt.battery_soc if opt.battery_soc is not None else (
        half_way_soc(spec, sc, opt) if sc.name == "battery" else 1.0)
    return replace(spec, soc0=(soc, soc))


def battery_lap_m(opt: RunOptions) -> float:
    """The length of one lap of the battery scenario's plan (the survey and back home)."""
    points = [(0.0, 0.0), *lawnmower(opt.legs or 4, opt.leg_length_m or 100.0, opt.spacing_m or 20.0),
              (0.0, 0.0)]
    return sum(math.hypot(b[0] - a[0], b[1] - a[1]) for a, b in zip(points, points[1:]))


def half_way_soc(spec: PowerSpec, sc: NavScenario, opt: RunOptions) -> float:
    """The start charge at which a bank reaches BATT_LOW_VOLT (under the cruise load) after half
    a lap: the charge at which its loaded voltage is BATT_LOW_VOLT, plus what half a lap at the
    cruise speed draws.  The cruise load is the pods' power for the calm-water trim thrust at
    that speed (``sim.battery.pod_power_w`` at the reference voltage: the same shaft power gives
    the same thrust at any voltage), so the cross-current, the wind and the turns make the real
    crossing come somewhat earlier."""
    speed = opt.speed_m_s if opt.speed_m_s is not None else sc.speed_m_s
    low_v = BattParameters().BATT_LOW_VOLT
    c_trim = Simulator(condition=sc.condition).trim_command(speed)
    plant = Simulator(condition=sc.condition, power=spec).power
    assert plant is not None
    current_a = spec.standby_current_a + pod_power_w(c_trim, spec.reference_v, spec.reference_v,
                                                     plant.max_power_w) / low_v
    lo, hi = 0.0, 1.0                              # the charge whose loaded voltage is low_v
    for _ in range(50):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if spec.ocv_v(mid) - spec.resistance_ohm * current_a < low_v else (lo, mid)
    half_lap_Ah = current_a * 0.5 * battery_lap_m(opt) / speed / 3600.0
    return min(1.0, hi + half_lap_Ah / spec.capacity_Ah)


def battery_plan(opt: RunOptions, frame: LocalFrame, speed: float) -> Plan:
    """The survey's lines, back to home, and a DO_JUMP to the first line for ever."""
    points = lawnmower(opt.legs or 4, opt.leg_length_m or 100.0, opt.spacing_m or 20.0) + [(0.0, 0.0)]
    steps = [Step(it.DO_CHANGE_SPEED, param1=1, param2=speed)]
    steps += [Step(it.NAV_WAYPOINT, n, e) for n, e in points]
    steps.append(Step(it.DO_JUMP, param1=2, param2=-1))        # item 2: the first waypoint
    return Plan(mission_items(frame, steps), waypoints_ne=[(0.0, 0.0), *points])


def battery_setup(pilot: StackPilot, opt: RunOptions) -> None:
    """``--no-voltage-scaling``: MOT_BAT_VOLT_MAX 0 (the thrust scaling off)."""
    if pilot.sim.power is not None and opt.no_voltage_scaling:
        pilot.ap.params.set("MOT_BAT_VOLT_MAX", 0.0)


class BatteryRecorder:
    """The banks' true terminal voltages at every sample (beside the NavTrace)."""

    def __init__(self, pilot: StackPilot) -> None:
        self.pilot = pilot
        self.t: list[float] = []
        self.volts: list[tuple[float, ...]] = []
        self.low_v = pilot.ap.params.view(BattParameters).BATT_LOW_VOLT

    def sample(self) -> None:
        power = self.pilot.sim.power
        assert power is not None
        self.t.append(self.pilot.sim.t_s - self.pilot.offset_s)
        self.volts.append(tuple(b.voltage_v for b in power.state()))

    def summary(self, opt: RunOptions) -> dict:
        power = self.pilot.sim.power
        assert power is not None
        return {"capacity_Ah": power.spec.capacity_Ah, "soc0": list(power.spec.soc0),
                "soc_end": [round(b.soc, 5) for b in power.state()],
                "consumed_Ah": [round(b.consumed_Ah, 4) for b in power.state()],
                "low_volt": self.low_v, "voltage_scaling": not opt.no_voltage_scaling}


def battery_metrics(tr: NavTrace, batt: BatteryRecorder, events: list[dict]) -> dict:
    """``battery_failsafe_s``: from the first true pack voltage below BATT_LOW_VOLT to the mode
    the battery failsafe entered; ``battery_min_v``: the lowest true pack voltage;
    ``speed_error_mps``: mean |u - u_d| on the survey's legs (AUTO) outside their turns, at the
    legs' cruise speed."""
    crossed = next((t for t, v in zip(batt.t, batt.volts) if min(v) < batt.low_v), None)
    acted = next((e["t"] for e in events if e["kind"] == "mode"
                  and e["detail"].endswith("(battery failsafe)")), None)
    errors = []
    for i, k in enumerate(tr.leg):
        if k >= 0 and tr.mode[i] == ModeNumber.AUTO and abs(tr.u_d[i] - tr.legs[k][4]) < 1e-6 \
                and _line_errors(tr.north[i], tr.east[i], tr.legs[k])[0] >= TURN_REGION_M:
            errors.append(abs(tr.u[i] - tr.u_d[i]))
    return {"battery_failsafe_s": acted - crossed if crossed is not None and acted is not None else None,
            "battery_min_v": min(min(v) for v in batt.volts) if batt.volts else None,
            "speed_error_mps": sum(errors) / len(errors) if errors else None,
            "fence_margin_min_m": None}
