"""The drift estimate in turns: the hull's own sway from the vessel model, a gain per direction;
and the wheel-over point in a drift: the rollout's, bounded by the drift while the boat closes the line."""
import math

import pytest

import vessel
from autopilot.config import AutopilotConfig
from autopilot.core import vessel_hull_turn
from autopilot.navigation.guidance import (GuidanceParams, PathFollower, drift_across_bow, drift_update,
                                           hull_sway_m_s, make_leg, wheel_over_m)
from autopilot.navigation.hull import turn_surge_coefficients, turn_sway_coefficients
from autopilot.navigation.navigator import Navigator
from autopilot.parameters import default_registry
from sim.vessel import VesselDynamics
from tests.navigation.test_guidance import rollout_point

HYDRO = vessel.hydro_for(vessel.load_vehicle(), "lightship")
A_M, B_M2 = turn_sway_coefficients(HYDRO)
MODELLED = GuidanceParams(hull_sway_a_m=A_M, hull_sway_b_m2=B_M2)


def steady_sway(u, r):
    """The sway at which the manoeuvring model's sway row balances in a steady turn (bisection)."""
    dyn = VesselDynamics(HYDRO)

    def row(v):
        return dyn.coriolis(u, v, r)[1] + dyn.damping(u, v, r)[0]
    lo, hi = -1.0, 1.0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if row(lo) * row(mid) <= 0.0 else (mid, hi)
    return lo


@pytest.mark.parametrize("u, r_deg", [(0.4, 8.0), (0.6, 8.0), (1.0, 6.0), (1.5, 2.0), (2.0, 1.0)])
def test_the_hull_sway_is_the_vessel_models_steady_turn(u, r_deg):
    r = math.radians(r_deg)
    v = hull_sway_m_s(u, r, A_M, B_M2)
    assert v < 0.0 and v == pytest.approx(steady_sway(u, r), rel=0.02)    # outward of a starboard turn
    assert hull_sway_m_s(u, -r, A_M, B_M2) == -v
    assert hull_sway_m_s(u, 0.0, A_M, B_M2) == 0.0


def test_a_turn_in_still_water_measures_no_drift_when_the_hull_sway_is_known():
    u, r = 0.8, math.radians(8.0)
    v = steady_sway(u, r)                     # what a turning boat sways over ground in still water
    assert abs(v) > 0.08                      # (as much as a fair current)
    assert drift_across_bow(0.0, 0.0, 1.0, u, v, r, MODELLED) == pytest.approx(0.0, abs=0.003)
    assert drift_across_bow(0.0, 0.0, 1.0, u, v, r, GuidanceParams()) is None      # not modelled: nothing


def fly_north_then_turn_east(p, current_ne, straight_s=60.0, dt=0.02):
    """A boat through the water north at 1.5 m/s, then a 90 deg turn to starboard at 8 deg/s at
    0.8 m/s, its sway over ground its hull's in the turn plus the current across its bow."""
    f = PathFollower(p)
    cn, ce = current_ne

    def tick(psi, u_r, r):
        v = hull_sway_m_s(u_r, r, A_M, B_M2) - cn * math.sin(psi) + ce * math.cos(psi)
        f.learn_drift(psi, u_r + cn * math.cos(psi) + ce * math.sin(psi), v, r, dt)
    for _ in range(int(straight_s / dt)):
        tick(0.0, 1.5, 0.0)
    along_before = f.drift_ne[0]
    psi, r = 0.0, math.radians(8.0)
    while psi < math.pi / 2:
        tick(psi, 0.8, r)
        psi += r * dt
    return along_before, f.drift_ne


def test_the_turn_that_ends_a_line_teaches_the_drift_along_it():
    current = (-0.5, 0.1)                     # 0.5 m/s against the line north, 0.1 across it
    along_before, (cn, ce) = fly_north_then_turn_east(MODELLED, current)
    assert along_before == pytest.approx(0.0, abs=1e-9)      # in no sway while the bow is north
    assert -0.5 < cn < -0.3 and ce == pytest.approx(0.1, abs=0.02)   # most of it by the turn's end
    # without the hull's sway modelled the turn teaches nothing
    _, (cn, ce) = fly_north_then_turn_east(GuidanceParams(), current)
    assert cn == pytest.approx(0.0, abs=1e-9) and ce == pytest.approx(0.1, abs=0.01)


def test_each_direction_has_its_own_gain():
    k = 0.05
    settled_east = (2.0, 0.0, 1.0 / k)        # a long run north: the east drift settled, north unknown
    (cn, ce), info = drift_update((0.0, 0.1), settled_east, math.pi / 2, 0.4, 0.5, k)   # heading east
    assert cn == pytest.approx(-0.4 * 0.5 / 2.0) and ce == 0.1      # the new component at the start gain
    assert info == (pytest.approx(2.5), pytest.approx(0.0, abs=1e-12), 1.0 / k)
    (cn, ce), info = drift_update((0.0, 0.1), settled_east, math.pi, 0.3, 0.5, k)       # heading south
    assert cn == pytest.approx(0.0, abs=1e-12) and ce == pytest.approx(0.1 + k * 0.5 * (-0.3 - 0.1))
    assert info == pytest.approx(settled_east)             # (the settled one at k, no more learnt)


def test_the_wheel_over_point_counts_the_drift_while_the_boat_closes_the_line():
    # north, then east; 0.3 m/s toward the north carries the boat on across the next line in
    # the turn: the heading is stepped earlier than in still water, by what the drift adds
    # while the boat closes the line -- not over the whole turn (the braking plan's point)
    drift = (0.3, 0.0)
    p = GuidanceParams()
    leg = make_leg((0.0, 0.0), (100.0, 0.0), 1.5, 2.0, (100.0, 40.0), p, drift)
    u = leg.end_speed_m_s
    closing = wheel_over_m(leg.turn_rad, u, leg.drift_out_m_s, p, drift_whole_turn=False)
    assert wheel_over_m(leg.turn_rad, u, 0.0, p) < rollout_point(leg, u, drift) < closing
    assert leg.wheel_over_m == wheel_over_m(leg.turn_rad, u, leg.drift_out_m_s, p) > closing + 1.0
    f = PathFollower(p)
    f.set_leg(leg)
    f.drift_ne = drift
    assert not f.update(100.0 - leg.wheel_over_m + 0.5, 0.0, 0.0, u, 0.0, 0.02)
    assert not f.update(100.0 - closing - 0.1, 0.0, 0.0, u, 0.0, 0.02)
    assert f.update(100.0 - closing + 0.1, 0.0, 0.0, u, 0.0, 0.02)


def test_the_autopilot_knows_its_hull_sway_from_the_vessel_file():
    hull = vessel_hull_turn(AutopilotConfig())
    a, b = hull.sway_a_m, hull.sway_b_m2
    assert (a, b) == (A_M, B_M2) and a > 0.0 and b > 0.0
    assert hull.surge == turn_surge_coefficients(HYDRO)     # and the surge of its one-jet turns
    nav = Navigator(default_registry(), 4.29, lambda kind, detail: None, hull_turn=hull)
    assert (nav.follower.p.hull_sway_a_m, nav.follower.p.hull_sway_b_m2) == (a, b)
    assert nav.follower.p.turn_surge == hull.surge
    reg = default_registry()
    nav = Navigator(reg, 4.29, lambda kind, detail: None, hull_turn=hull)
    reg.set_many({"NAV_TURN_SPEED": 0.7})     # the guidance rebuilt from new parameters keeps it
    assert nav.follower.p.turn_speed_m_s == 0.7 and nav.follower.p.hull_sway_a_m == a
    assert nav.follower.p.turn_surge == hull.surge
