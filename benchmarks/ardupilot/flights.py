"""ArduPilot Rover flies the navigation scenarios on our plant; the metrics are ours.

``fly(binary, name, opt, parm_files)`` serves the scenario's plant (``usv-sim physics NAME``,
the same options, moored while ardurover boots), uploads the scenario's own plan
(``trials.navigation.plan``: the very mission items our autopilot flies), flies it as the
scenario does and turns what happened into a ``trials.navigation.NavTrace`` of the plant's
truth, so that ``trials.navigation.trace_metrics`` computes the metrics with the code that
computes ours.  Time 0 is the start of the scenario's mode (AUTO, LOITER), as for ours.

How each scenario is flown (ours in brackets where it differs):

* survey, transit: AUTO from the start; the run goes on after "Mission Complete" until the
  boat has stopped there, ``SETTLE_S`` at most;
* launch: AUTO; DO_SET_SERVO on the release servo (the server maps SERVO9 >= 1900 us to the
  payload release); the mission's RETURN_TO_LAUNCH ends it, then ``HOME_WINDOW_S``;
* loiter: LOITER from the start, for the scenario's duration;
* rtl: AUTO toward a far waypoint at 045 at the scenario's speed for ``PREROLL_UNDER_WAY_S``
  (ours starts the scenario under way after the same pre-roll in GUIDED), then RTL at
  ``RTL_T_S`` of scenario time, until ``HOME_WINDOW_S`` after it says it reached home;
* speed-hold (``speed_hold``): the mass-drop-tow trial's plant and events, a straight leg at
  its speed and heading in AUTO.

The legs (``NavTrace.legs``) are the plan's: a NAV item's leg runs from the previous NAV
item's position (the first one's, and a RETURN_TO_LAUNCH's, from where the boat was when the
item began, as ours records its legs) to the item's; MISSION_CURRENT says which is active.
Loiter items have no leg (ours keeps station there, not on a leg).  ``u_d`` is ArduPilot's
own desired speed (PID_TUNING of the throttle axis, ``GCS_PID_MASK`` 2), held between
messages; within 1 mm/s of the leg's speed counts as the leg's speed (it comes as float32).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

from autopilot.navigation import items as it
from hal.geodesy import LocalFrame
from trials import navigation as nav
from trials.missions import Step, mission_items
from trials.navigation import NavTrace, Plan
from trials.physics_server import PhysicsServer, PhysicsTrace
from trials.scenarios import RunOptions
from trials.stack import PREROLL_UNDER_WAY_S

from .rover_sitl import AUTO, HOLD, LOITER, MODE_NAMES, RTL, Rover, RoverError

SIM_RATE_HZ = 100                  # ardurover's physics rate = our plant's step (RunOptions.dt_s)
PID_THROTTLE_AXIS = 4              # Rover's PID_TUNING axis of the speed controller
PID_TUNING_ID, MISSION_CURRENT_ID, PID_RATE_HZ = 194, 42, 25.0   # asked for at this rate
RTL_FAR_M = 2000.0                 # the rtl scenario's AUTO waypoint: far beyond the run
SPEED_TOLERANCE_M_S = 1e-3


@dataclass
class Flight:
    name: str
    metrics: dict
    trace: NavTrace
    plan: Plan
    events: list[dict]
    info: dict = field(default_factory=dict)


def flight_params(speed_m_s: float, rtl_speed_m_s: float) -> dict[str, float]:
    """The harness's settings for a flight: telemetry of the speed controller, the physics
    rate, the plan's speed (WP_SPEED: Rover drops a DO_CHANGE_SPEED that runs before the
    first waypoint has started) and the speed our autopilot returns at (the same task)."""
    return {"GCS_PID_MASK": 2, "SIM_RATE_HZ": SIM_RATE_HZ, "WP_SPEED": speed_m_s,
            "RTL_SPEED": rtl_speed_m_s}


def fly(binary: str, name: str, opt: RunOptions, parm_files: list[str], *, rtl_speed_m_s: float,
        plant=None, plan: Plan | None = None, sc: nav.NavScenario | None = None,
        params: dict[str, float] | None = None, speedup: float = 200.0) -> Flight:
    """Fly navigation scenario ``name`` (or, with ``plant``, ``plan`` and ``sc``, a plan of the
    caller's on the caller's plant) with ardurover; the Flight with our metrics."""
    sc = sc or nav.resolve(name, opt)[0]
    server = PhysicsServer(None if plant else name, opt, port=0, rate_hz=float(SIM_RATE_HZ),
                           moored=True, plant=plant, log=_Quiet())
    try:
        frame = LocalFrame(*server.home)
        p = plan or nav.plan(sc, opt, frame)
        if name == "rtl":
            far = (RTL_FAR_M * math.cos(math.radians(sc.start_heading_deg)),
                   RTL_FAR_M * math.sin(math.radians(sc.start_heading_deg)))
            p = Plan(mission_items(frame, [Step(it.DO_CHANGE_SPEED, param1=1, param2=sc.speed_m_s),
                                           Step(it.NAV_WAYPOINT, *far)]), waypoints_ne=[(0.0, 0.0), far])
        speed = next((i.param2 for i in p.mission if i.command == it.DO_CHANGE_SPEED), sc.speed_m_s)
        with Rover(binary, server, parm_files,
                   params={**(params or {}), **flight_params(speed, rtl_speed_m_s)},
                   speedup=speedup) as rover:
            rover.ready()
            rover.message_rate(PID_TUNING_ID, PID_RATE_HZ)
            rover.message_rate(MISSION_CURRENT_ID, PID_RATE_HZ)
            if p.mission:
                rover.upload(p.mission)
            rover.set_mode(HOLD)
            t0, end = _fly(rover, server, sc, name)
            flight = _flight(name, sc, rover, server.trace(), frame, p, t0, end)
            flight.info.update(command=" ".join(rover.cmd), frames=server.frames, resends=server.resends,
                               restarts=server.restarts, rejected=server.rejected, texts=rover.tm.texts)
            return flight
    finally:
        server.close()


class _Quiet:
    def write(self, text: str) -> None:
        pass

    def flush(self) -> None:
        pass


def _texts(rover: Rover, words: str, since: float = -math.inf) -> list[float]:
    return [t for t, text in rover.tm.texts if words in text and t >= since]


def _fly(rover: Rover, server: PhysicsServer, sc: nav.NavScenario, name: str) -> tuple[float, dict]:
    """Fly the scenario; (plant time of scenario time 0, the end dict in plant time)."""
    server.cast_off()
    end: dict = {"arrived_t": None}
    if name == "loiter":
        rover.set_mode(LOITER)
        t0 = rover.tm.modes[-1][0]
        rover.pump(clock_s=rover.clock_s + (t0 + sc.duration_s - rover.t_s))
        end["t"] = rover.t_s
        return t0, end
    rover.set_mode(AUTO)
    t_auto = rover.tm.modes[-1][0]
    if name == "rtl":
        t0 = t_auto + PREROLL_UNDER_WAY_S
        rover.pump(clock_s=rover.clock_s + (t0 + nav.RTL_T_S - rover.t_s))
        rover.set_mode(RTL)
        t_rtl = rover.tm.modes[-1][0]
        limit = t0 + sc.duration_s
        rover.pump(lambda: bool(_texts(rover, "Reached destination", t_rtl)) or rover.t_s >= limit,
                   what="RTL")
        return t0, _home_window(rover, end, _texts(rover, "Reached destination", t_rtl), limit)
    t0 = t_auto
    limit = t0 + sc.duration_s
    rover.pump(lambda: bool(_texts(rover, "Mission Complete", t0)) or rover.t_s >= limit, what="AUTO")
    done = _texts(rover, "Mission Complete", t0)
    if sc.ends_home:
        return t0, _home_window(rover, end, done, limit)
    if done:
        end["complete_t"] = done[0]
        tr = server.trace()
        rover.pump(lambda: rover.t_s >= min(limit, done[0] + nav.SETTLE_S)
                   or math.hypot(tr.u[-1], tr.v[-1]) < nav.STOPPED_M_S)
    end["t"] = rover.t_s
    return t0, end


def _home_window(rover: Rover, end: dict, arrived: list[float], limit: float) -> dict:
    if arrived:
        end["arrived_t"] = arrived[0]
        rover.pump(lambda: rover.t_s >= min(limit, arrived[0] + nav.HOME_WINDOW_S))
    end["t"] = rover.t_s
    return end


def _flight(name: str, sc: nav.NavScenario, rover: Rover, ptr: PhysicsTrace, frame: LocalFrame,
            p: Plan, t0: float, end: dict) -> Flight:
    """The run as a NavTrace in scenario time (module docstring) and its metrics."""
    tm = rover.tm
    tr = NavTrace()
    nav_items = {i.seq: i for i in p.mission[1:] if i.command <= 95} if p.mission else {}
    speeds = _item_speeds(p)
    t_rtl = next((t for t, m in tm.modes if m == RTL and t >= t0 - 1e-9), None) if name == "rtl" else None
    current = [(t, seq) for t, seq in tm.current]
    pid = [(t, d) for t, axis, d, _ in tm.pid if axis == PID_THROTTLE_AXIS]
    est = [(t, ne) for t, ne in rover_positions(rover, frame)]
    leg_of: dict[int, int] = {}
    prev_point: tuple[float, float] | None = None
    i_cur = i_pid = i_est = 0
    seq, u_d, est_ne = -1, math.nan, (math.nan, math.nan)
    t_auto = next((t for t, m in tm.modes if m == AUTO), None)
    for k, t in enumerate(ptr.t):
        if t < t0 - 1e-9:
            continue
        while i_cur < len(current) and current[i_cur][0] <= t + 1e-9:
            seq = current[i_cur][1]
            i_cur += 1
        while i_pid < len(pid) and pid[i_pid][0] <= t + 1e-9:
            u_d = pid[i_pid][1]
            i_pid += 1
        while i_est < len(est) and est[i_est][0] <= t + 1e-9:
            est_ne = est[i_est][1]
            i_est += 1
        here = (ptr.north[k], ptr.east[k])
        leg = -1
        mode = rover_mode_at(tm.modes, t)
        if name == "rtl":
            if t_rtl is not None and t >= t_rtl and (end["arrived_t"] is None or t < end["arrived_t"]):
                if not tr.legs:
                    tr.legs.append((*here, 0.0, 0.0, rover.params_given.get("RTL_SPEED") or math.nan))
                leg = 0
        elif mode == AUTO and t_auto is not None and seq in nav_items:
            item = nav_items[seq]
            if item.command in (it.NAV_WAYPOINT, it.NAV_RETURN_TO_LAUNCH):
                if seq not in leg_of:
                    start = prev_point if prev_point is not None and item.command == it.NAV_WAYPOINT else here
                    bn, be = ((0.0, 0.0) if item.command == it.NAV_RETURN_TO_LAUNCH
                              else frame.to_ned(item.lat_deg, item.lon_deg)[:2])
                    tr.legs.append((*start, bn, be, speeds.get(seq, math.nan)))
                    leg_of[seq] = len(tr.legs) - 1
                leg = leg_of[seq]
            if item.command != it.NAV_RETURN_TO_LAUNCH:
                prev_point = frame.to_ned(item.lat_deg, item.lon_deg)[:2]
        if leg >= 0 and abs(u_d - tr.legs[leg][4]) < SPEED_TOLERANCE_M_S:
            u_d = tr.legs[leg][4]
        tr.t.append(t - t0)
        tr.north.append(here[0])
        tr.east.append(here[1])
        tr.est_north.append(est_ne[0])
        tr.est_east.append(est_ne[1])
        tr.psi.append(ptr.psi[k])
        tr.u.append(ptr.u[k])
        tr.u_d.append(u_d)
        tr.leg.append(leg)
        tr.mode.append(mode)
        tr.port.append(ptr.port[k])
        tr.stbd.append(ptr.stbd[k])
    events = [{"t": round(t - t0, 3), "kind": "mission", "detail": f"reached item {s}"}
              for t, s in tm.reached if t >= t0 - 1e-9 and s in nav_items]     # it reports DO items too
    events += [{"t": round(t - t0, 3), "kind": "mission", "detail": "Mission Complete"}
               for t in _texts(rover, "Mission Complete", t0)]
    events += [{"t": round(t - t0, 3), "kind": "mode", "detail": f"-> {MODE_NAMES.get(m, m)}"}
               for t, m in tm.modes if t >= t0 - 1e-9 or m == AUTO]
    events += [{"t": round(e["t"] - t0, 3), "kind": e["kind"], "detail": e["detail"]}
               for e in ptr.events if e["kind"] in ("payload", "tow")]
    events.sort(key=lambda e: e["t"])
    end_s = {"t": end["t"] - t0, "arrived_t": None if end["arrived_t"] is None else end["arrived_t"] - t0}
    if "complete_t" in end:
        end_s["complete_t"] = end["complete_t"] - t0
    metrics = nav.trace_metrics(sc, tr, events, p, (0.0, 0.0), end_s) if name in nav.NAV_SCENARIOS else {}
    return Flight(name, metrics, tr, p, events, {"t0_plant_s": t0, "end": end_s})


def rover_mode_at(modes: list[tuple[float, int]], t: float) -> int:
    mode = -1
    for tm, m in modes:
        if tm > t + 1e-9:
            break
        mode = m
    return mode


def rover_positions(rover: Rover, frame: LocalFrame):
    """ArduPilot's estimated position (GLOBAL_POSITION_INT) in the simulator's frame."""
    for t, lat, lon in rover.tm.positions:
        yield t, frame.to_ned(lat * 1e-7, lon * 1e-7)[:2]


def _item_speeds(p: Plan) -> dict[int, float]:
    """Each NAV item's speed: the last DO_CHANGE_SPEED before it."""
    out, speed = {}, math.nan
    for i in p.mission[1:] if p.mission else []:
        if i.command == it.DO_CHANGE_SPEED:
            speed = i.param2
        elif i.command <= 95:
            out[i.seq] = speed
    return out


__all__ = ["Flight", "fly", "RoverError", "SIM_RATE_HZ"]
