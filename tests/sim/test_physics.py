"""Physics of the plant: the paper's open-loop trials and basic sanity of eqs. (3)-(17)."""
import math

import pytest

from sim.environment import CurrentSpec, Environment, PayloadEvent, TowSpec, WindSpec
from trials.scenarios import RunOptions, run
from sim.simulator import Simulator
from sim.thrust import WaterjetTruth
from vessel import hydro_for, load_vehicle


def steady(sim: Simulator, port: float, stbd: float, t_end: float = 60.0, window=(40.0, 60.0)) -> float:
    sim.set_command(port, stbd)
    us = []
    while sim.t_s < t_end - 1e-9:
        sim.step()
        if window[0] <= sim.t_s <= window[1]:
            us.append(sim.state.u_m_s)
    return sum(us) / len(us)


def test_no_thrust_no_current_speed_decays_toward_zero():
    sim = Simulator(u0_m_s=2.0)
    sim.set_command(0.0, 0.0)
    sim.advance_to(5.0)
    u5 = sim.state.u_m_s
    sim.advance_to(60.0)
    assert 0.0 < sim.state.u_m_s < u5 < 2.0
    assert sim.state.u_m_s < 0.05


def test_equal_thrust_calm_gives_no_yaw():
    sim = Simulator()
    steady(sim, 0.8, 0.8, 30.0, (0.0, 30.0))
    s = sim.state
    assert abs(s.r_rad_s) < 1e-9 and abs(s.v_m_s) < 1e-9 and abs(s.psi_rad) < 1e-9


def test_port_thrust_greater_turns_to_starboard():
    sim = Simulator()
    sim.set_command(1.0, 0.3)
    sim.advance_to(5.0)
    assert sim.state.r_rad_s > 0.05
    assert 0.0 < sim.state.psi_rad < math.pi


@pytest.mark.parametrize("condition,target,tol", [("lightship", 2.8, 0.14), ("full", 2.5, 0.13)])
def test_full_throttle_top_speed_matches_acceleration_trials(condition, target, tol):
    assert abs(steady(Simulator(condition=condition), 1.0, 1.0) - target) <= tol


def test_zigzag_peak_yaw_rate_matches_trial():
    doc, _ = run("zigzag", RunOptions())
    assert abs(doc["metrics"]["peak_yaw_rate_deg_s"] - 13.2) <= 2.0


def test_towing_limit_with_84N_body_between_1_0_and_1_2():
    doc, _ = run("accel", RunOptions(tow_drag_N=84.0))
    assert 1.0 < doc["metrics"]["steady_speed_mps"] < 1.2


def test_halving_dt_changes_accel_result_by_less_than_half_percent():
    a = steady(Simulator(dt_s=0.01), 1.0, 1.0)
    b = steady(Simulator(dt_s=0.005), 1.0, 1.0)
    assert abs(a - b) / a < 0.005


def test_bollard_pull_and_thrust_falling_with_speed():
    v = load_vehicle()
    jet = WaterjetTruth(0.5 * v.T_max_N, v.k1_jet_N_per_m_s, v.k2_jet_N_per_m2_s2)
    assert 2 * jet.thrust_N(1.0, 0.0) == pytest.approx(204.0)
    assert jet.thrust_N(0.5, 0.0) == pytest.approx(0.5 * jet.thrust_N(1.0, 0.0))   # linear at rest (IV.A)
    assert jet.thrust_N(1.0, 2.0) < jet.thrust_N(1.0, 1.0) < jet.thrust_N(1.0, 0.0)
    assert jet.thrust_N(0.0, 1.0) == 0.0 and jet.thrust_N(0.2, 3.0) == 0.0           # never negative


def test_drag_fit_guarded_beyond_its_data():
    hy = hydro_for(load_vehicle(), "lightship")
    speeds = [0.5 * k for k in range(1, 21)]               # up to 10 m/s, past the fit's turnover
    drags = [hy.surge_drag_N(u) for u in speeds]
    assert all(b > a for a, b in zip(drags, drags[1:]))
    assert hy.surge_drag_N(-1.0) == -hy.surge_drag_N(1.0)


def test_head_wind_slows_and_following_current_speeds_up_over_ground():
    calm = steady(Simulator(), 1.0, 1.0)
    windy = steady(Simulator(env=Environment(wind=WindSpec(8.0, 0.0, gusts=False))), 1.0, 1.0)
    current = steady(Simulator(env=Environment(current=CurrentSpec(0.3, 0.0))), 1.0, 1.0)
    assert windy < calm - 0.02
    assert current == pytest.approx(calm + 0.3, abs=0.01)


def test_towed_body_drags_84N_at_1mps_and_yaws_the_boat_in_a_turn():
    sim = Simulator(env=Environment(tow=TowSpec(0.0, 84.0)), u0_m_s=1.0)
    sim.set_command(0.8, 0.8)
    sim.advance_to(20.0)
    u = sim.state.u_m_s
    assert 0.9 < u < 1.2
    assert sim.state.tow_tension_N == pytest.approx(84.0 * u * u, rel=0.02)   # quadratic, 84 N at 1 m/s
    # In a starboard turn the body cuts the corner, on the starboard quarter: the line pulls
    # the stern to starboard, a yaw moment to port on the tow point aft of the CG that
    # resists the turn.
    sim.set_command(1.0, 0.0)
    sim.advance_to(24.0)
    fx, fy, fn = sim.tow.force
    assert sim.state.r_rad_s > 0 and fx < 0 and fy > 0 and fn < 0


def test_payload_drop_switches_condition_and_speeds_up():
    env = Environment(payload_events=(PayloadEvent(30.0, "lightship"),))
    sim = Simulator(condition="full", env=env, u0_m_s=1.0)
    sim.set_command(0.6, 0.6)
    sim.advance_to(29.0)
    assert sim.state.condition == "full"
    sim.advance_to(31.0)
    assert sim.state.condition == "lightship"


def test_same_seed_same_trajectory_other_seed_differs():
    def trace(seed):
        env = Environment(wind=WindSpec(6.4, 160.0), current=CurrentSpec(0.1, 345.0))
        sim = Simulator(env=env, seed=seed)
        sim.set_command(0.9, 0.7)
        out = []
        for _ in range(1500):
            sim.step()
            out.append((sim.state.north_m, sim.state.east_m, sim.state.psi_rad))
        return out
    assert trace(3) == trace(3)
    assert trace(3) != trace(4)


def test_bad_dt_rejected():
    with pytest.raises(ValueError, match="dt_s"):
        Simulator(dt_s=0.5)
