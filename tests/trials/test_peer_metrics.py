"""The peer benchmark's metrics come from one function for both autopilots
(``trials.navigation.trace_metrics``): the same truth and the same legs give the same figures
whether they come from our recorder (a NavTrace) or from an ArduPilot run (the physics
server's truth and its telemetry, turned into a NavTrace by benchmarks/ardupilot/flights.py).
No binary needed: the runs are made up, with known answers."""
from __future__ import annotations

import math
import sys
from pathlib import Path
from types import SimpleNamespace

import pytest

from autopilot.navigation import items as it
from hal.geodesy import LocalFrame
from hal.sitl import ORIGIN_DANIA_BEACH
from trials import navigation as nav
from trials.missions import Step, mission_items
from trials.physics_server import PhysicsTrace

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))
from ardupilot import flights  # noqa: E402
from ardupilot.rover_sitl import AUTO, HOLD, Telemetry  # noqa: E402

DT = 0.1
SPEED = 1.5
CORNER = (100.0, 0.0)
END = (100.0, 50.0)
OFFSET_M = 1.0          # the boat runs this far to starboard of the first line
OVERSHOOT_M = 2.0       # and this far beyond the second line after the corner


def path() -> list[tuple[float, float, float, float, int]]:
    """(t, north, east, u, leg): from home north along the first line, 1 m to starboard of it
    beyond its first 15 m (the turn region), then east along the second 2 m beyond it, at
    1.5 m/s (u 1.6 on the second line: 0.1 m/s too fast)."""
    out, t = [], 0.0
    while t * SPEED < CORNER[0]:
        n = t * SPEED
        out.append((t, n, OFFSET_M * min(1.0, n / nav.TURN_REGION_M), SPEED, 0))
        t += DT
    t1 = t
    while (t - t1) * SPEED < END[1]:
        out.append((t, CORNER[0] + OVERSHOOT_M, (t - t1) * SPEED, SPEED + 0.1, 1))
        t += DT
    return out


def corner_t(samples) -> float:
    return next(t for t, _, _, _, leg in samples if leg == 1)


def plan():
    frame = LocalFrame(*ORIGIN_DANIA_BEACH)
    steps = [Step(it.DO_CHANGE_SPEED, param1=1, param2=SPEED), Step(it.NAV_WAYPOINT, *CORNER),
             Step(it.NAV_WAYPOINT, *END)]
    return frame, nav.Plan(mission_items(frame, steps), waypoints_ne=[(0.0, 0.0), CORNER, END])


def expected_metrics(m: dict, samples) -> None:
    n0 = sum(1 for _, n, _, _, leg in samples if leg == 0 and n >= nav.TURN_REGION_M)
    n1 = sum(1 for _, _, e, _, leg in samples if leg == 1 and e >= nav.TURN_REGION_M)
    assert m["xtrack_rms_m"] == pytest.approx(math.sqrt((OFFSET_M ** 2 * n0 + OVERSHOOT_M ** 2 * n1)
                                                        / (n0 + n1)), abs=0.01)
    assert m["xtrack_max_m"] == pytest.approx(OVERSHOOT_M, abs=0.01)      # (the items: 1e-7 deg, ~1 cm)
    assert m["turn_xtrack_max_m"] == pytest.approx(OVERSHOOT_M, abs=0.01)   # beyond the new line
    assert m["turn_cut_max_m"] == pytest.approx(0.0, abs=0.01)
    assert m["waypoints_reached"] == 2 and m["waypoints_total"] == 2 and m["mission_complete"]
    assert m["leg_speed_error_mps"] == pytest.approx(0.1 * n1 / (n0 + n1), rel=0.01)
    assert m["final_wp_error_m"] == pytest.approx(OVERSHOOT_M, abs=0.1)


def ours_trace(samples) -> nav.NavTrace:
    tr = nav.NavTrace()
    tr.legs = [(0.0, 0.0, *CORNER, SPEED), (*CORNER, *END, SPEED)]
    for t, n, e, u, leg in samples:
        for column, value in ((tr.t, t), (tr.north, n), (tr.east, e), (tr.est_north, n), (tr.est_east, e),
                              (tr.psi, 0.0 if leg == 0 else math.pi / 2), (tr.u, u), (tr.u_d, SPEED),
                              (tr.leg, leg), (tr.mode, 10)):
            column.append(value)
    return tr


def test_trace_metrics_of_a_known_run():
    samples = path()
    _, p = plan()
    t_end = samples[-1][0]
    events = [{"t": 0.0, "kind": "mode", "detail": "HOLD -> AUTO"},
              {"t": corner_t(samples), "kind": "mission", "detail": "reached item 2"},
              {"t": t_end, "kind": "mission", "detail": "reached item 3"},
              {"t": t_end, "kind": "mission", "detail": "Mission Complete"}]
    m = nav.trace_metrics(nav.NAV_SCENARIOS["survey"], ours_trace(samples), events, p, (0.0, 0.0),
                          {"t": t_end, "arrived_t": None, "complete_t": t_end})
    expected_metrics(m, samples)
    assert m["mission_time_s"] == pytest.approx(t_end)


def test_an_ardupilot_run_gives_the_same_figures_through_the_same_function():
    """The server's truth (plant time, AUTO 12 s after the cast-off) and ArduPilot's telemetry
    (modes, MISSION_CURRENT, MISSION_ITEM_REACHED, "Mission Complete", its desired speed)."""
    samples = path()
    frame, p = plan()
    t0 = 12.0
    ptr = PhysicsTrace()
    for k in range(int(t0 / DT)):                       # before AUTO: at the start, not in the metrics
        for column, value in ((ptr.t, k * DT), (ptr.north, 0.0), (ptr.east, 0.0), (ptr.psi, 0.0),
                              (ptr.u, 0.0), (ptr.v, 0.0), (ptr.r, 0.0), (ptr.port, 0.0), (ptr.stbd, 0.0)):
            column.append(value)
    for t, n, e, u, leg in samples:
        for column, value in ((ptr.t, t + t0), (ptr.north, n), (ptr.east, e),
                              (ptr.psi, 0.0 if leg == 0 else math.pi / 2), (ptr.u, u), (ptr.v, 0.0),
                              (ptr.r, 0.0), (ptr.port, 0.5), (ptr.stbd, 0.5)):
            column.append(value)
    t_corner, t_end = corner_t(samples) + t0, samples[-1][0] + t0
    tm = Telemetry(texts=[(t_end, "Mission Complete")], reached=[(t0, 1), (t_corner, 2), (t_end, 3)],
                   current=[(0.0, 0), (t0, 2), (t_corner, 3)], modes=[(0.0, HOLD), (t0, AUTO)],
                   pid=[(t0 + k * DT, flights.PID_THROTTLE_AXIS, SPEED, SPEED) for k in range(len(samples))])
    rover = SimpleNamespace(tm=tm, params_given={})
    f = flights._flight("survey", nav.NAV_SCENARIOS["survey"], rover, ptr, frame, p, t0,
                        {"t": t_end, "arrived_t": None, "complete_t": t_end})
    assert f.trace.legs[0][:2] == (0.0, 0.0)           # the first leg from where AUTO began
    assert f.trace.legs[1][:4] == pytest.approx((*CORNER, *END), abs=0.01)   # the items: 1e-7 deg
    assert f.trace.t[0] == pytest.approx(0.0) and len(f.trace.t) == len(samples)
    expected_metrics(f.metrics, samples)
    assert f.metrics["mission_time_s"] == pytest.approx(t_end - t0)
    ours = nav.trace_metrics(nav.NAV_SCENARIOS["survey"], ours_trace(samples), f.events, p, (0.0, 0.0),
                             {"t": t_end - t0, "arrived_t": None, "complete_t": t_end - t0})
    for key in ("xtrack_rms_m", "xtrack_max_m", "turn_xtrack_max_m", "leg_speed_error_mps", "final_wp_error_m"):
        assert f.metrics[key] == pytest.approx(ours[key], abs=0.01), key


def test_the_speed_hold_metric_is_one_function_of_the_trace():
    sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))
    import peer
    trial = SimpleNamespace(before=(50.0, 85.0), after=(105.0, 160.0))
    t = [k * 0.5 for k in range(400)]
    # towed from 87 s: the port jet runs into its limit from 120 s (the window after: 105-160 s)
    tr = SimpleNamespace(t=t, u=[1.0 if x < 87.0 else 0.8 for x in t], port=[1.0 if x >= 120.0 else 0.9 for x in t],
                         stbd=[0.5] * len(t))
    m = peer.speed_hold_metrics(tr, 0.0, trial, 1.0)
    after = [x for x in t if 105.0 <= x <= 160.0]
    assert m == {"speed_error_before_mps": 0.0, "speed_error_after_mps": pytest.approx(0.2),
                 "jet_at_limit_after_fraction": round(sum(x >= 120.0 for x in after) / len(after), 4)}
    tr.stbd = [peer.JET_LIMIT] * len(t)                               # either jet counts
    assert peer.speed_hold_metrics(tr, 0.0, trial, 1.0)["jet_at_limit_after_fraction"] == 1.0
    shifted = SimpleNamespace(t=[x - 10.0 for x in t], u=tr.u, port=tr.port, stbd=tr.stbd)   # 10 s behind
    assert peer.speed_hold_metrics(shifted, 10.0, trial, 1.0) == peer.speed_hold_metrics(tr, 0.0, trial, 1.0)
