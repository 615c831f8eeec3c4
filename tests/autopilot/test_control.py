"""Speed/heading controllers: hand-computed laws, bounds, wrap-around, robustness, closed loop."""
import math
import statistics

import pytest
from hypothesis import given, settings, strategies as st

from autopilot.control import CONTROLLERS, DEFAULT_CONTROLLER, ControlInput, make_controller
from autopilot.control.model import ControlModel
from autopilot.control.signals import heading_error_rad
from autopilot.errors import ConfigError, ParameterError

# A round-number nominal model, so the expected values below can be worked by hand.
H_KG, M_SWAY_KG, I_KGM2, UV_KG, NR_PER_U = 215.0, 350.0, 700.0, -120.0, -10.0
B_M, T_JET_N = 1.8, 100.0


def drag(u):   # Table II form, drag-magnitude convention: 50 u - 5 u|u|  (odd in u)
    return math.copysign(50.0 * abs(u) - 5.0 * u * u, u)


MODEL = ControlModel(m_kg=200.0, h_kg=H_KG, m_sway_kg=M_SWAY_KG, I_yaw_kgm2=I_KGM2, uv_coeff_kg=UV_KG,
                     N_r_per_speed=NR_PER_U, X_u=50.0, X_uu=-5.0, surge_drag=drag, B_m=B_M,
                     T_jet_max_N=T_JET_N)


def inp(u=1.0, v=0.0, r=0.0, psi=0.0, u_d=1.0, psi_d=0.0, dt=0.02, t=0.0):
    return ControlInput(t, dt, u, v, r, psi, u_d, psi_d)


def test_heading_error_wraps():
    assert math.degrees(heading_error_rad(math.radians(350.0), math.radians(10.0))) == pytest.approx(-20.0)
    assert math.degrees(heading_error_rad(math.radians(10.0), math.radians(350.0))) == pytest.approx(20.0)
    assert math.degrees(heading_error_rad(math.radians(-179.0), math.radians(179.0))) == pytest.approx(2.0)


def test_bs_laws_hand_computed():
    u, v, r, psi, u_d = 1.2, 0.1, 0.02, 0.05, 1.5
    out = make_controller("bs", MODEL).update(inp(u, v, r, psi, u_d))
    # (22): radians in the exponent, u_d,yaw = 0.5
    u_ref = min(0.5 + (1.5 - 0.5) * math.exp(-5.73 * 0.05), 1.5)
    # (21) with u_dot_a,max = 0.5, k_a,max = 1.2 ; (20) with k_u = 8 against u_d,ref
    u_dot_d = 0.5 * math.tanh(1.2 * (u_ref - u) / 0.5)
    xi_u = u_dot_d - 8.0 * (u - u_ref)
    # (19) with physical drag sign, times 0.5
    tau_x = 0.5 * (H_KG * xi_u - M_SWAY_KG * v * r + (50.0 * u - 5.0 * u * u))
    # (26) in degrees (e_psi, r), N_r = -10 U, times 0.05
    e_deg, r_deg = math.degrees(psi), math.degrees(r)
    N_r = NR_PER_U * math.hypot(u, v)
    tau_z = 0.05 * (I_KGM2 * (-0.1 * e_deg - 1.0 * r_deg) - UV_KG * u * v - N_r * r_deg)
    assert out.tau_x_N == pytest.approx(tau_x, rel=1e-12)
    assert out.tau_z_Nm == pytest.approx(tau_z, rel=1e-12)
    # (16) + (1), clipped
    port = min(max((tau_x / 2 + tau_z / B_M) / T_JET_N, 0.0), 1.0)
    stbd = min(max((tau_x / 2 - tau_z / B_M) / T_JET_N, 0.0), 1.0)
    assert (out.port, out.stbd) == (pytest.approx(port), pytest.approx(stbd))


def test_heading_units_reading():
    deg = make_controller("bs", MODEL).update(inp(u=1.0, psi=0.2, r=0.01))
    rad = make_controller("bs", MODEL, heading_units="rad").update(inp(u=1.0, psi=0.2, r=0.01))
    assert deg.tau_z_Nm == pytest.approx(math.degrees(1.0) * rad.tau_z_Nm)   # v = 0: no SI-only term


def test_abs_law_and_adaptation_hand_computed():
    ctrl = make_controller("abs", MODEL)
    u, v, r, u_d, dt = 1.2, 0.1, 0.02, 1.5, 0.02
    out = ctrl.update(inp(u, v, r, 0.0, u_d, dt=dt))
    # initial estimates: lightship model + reference-model terms, a_m = b_m = 1.2
    Xu, Xuu, ad = 50.0 - H_KG * 1.2, -5.0, H_KG * 1.2
    tau_x = 0.5 * (-M_SWAY_KG * v * r + Xu * u + Xuu * u * abs(u) + ad * u_d)          # (30) * 0.5
    assert out.tau_x_N == pytest.approx(tau_x, rel=1e-12)
    # reference model (32) started at u; e_m = 0 on the first step, so the estimates hold
    u_m = u + dt * (-1.2 * u + 1.2 * u_d)
    assert out.diagnostics["X_u_hat"] == pytest.approx(Xu)
    u2 = 1.1
    out2 = ctrl.update(inp(u2, v, r, 0.0, u_d, dt=dt))
    e_m = u2 - u_m
    gamma_si = 0.05 * H_KG                      # mass-normalised reading of gamma
    assert out2.diagnostics["X_u_hat"] == pytest.approx(Xu - gamma_si * e_m * u2 * dt)          # (34)
    assert out2.diagnostics["X_uu_hat"] == pytest.approx(Xuu - gamma_si * e_m * u2 * abs(u2) * dt)
    assert out2.diagnostics["a_d_hat"] == pytest.approx(ad - gamma_si * e_m * u_d * dt)
    assert out2.diagnostics["u_m_m_s"] == pytest.approx(u_m + dt * (-1.2 * u_m + 1.2 * u_d))


def test_abs_estimates_stay_within_bounds_when_saturated():
    """Jets saturated for 20 min (speed stuck far below u_d): the projection holds every estimate."""
    ctrl = make_controller("abs", MODEL)
    init = (50.0 - H_KG * 1.2, -5.0, H_KG * 1.2)
    bands = (300.0, 150.0, 300.0)
    hit = set()
    for k in range(60000):
        out = ctrl.update(inp(u=0.3 + 0.05 * math.sin(k * 0.01), u_d=2.5, dt=0.02))
        assert out.saturated or k < 10
        for i, key in enumerate(("X_u_hat", "X_uu_hat", "a_d_hat")):
            value = out.diagnostics[key]
            assert init[i] - bands[i] - 1e-9 <= value <= init[i] + bands[i] + 1e-9
            if abs(abs(value - init[i]) - bands[i]) < 1e-9:
                hit.add(key)
    assert hit   # the run really pushed them to the bounds


def test_dobs_surge_law_hand_computed():
    out = make_controller("dobs", MODEL).update(inp(u=1.0, u_d=1.5, psi=0.3, psi_d=0.3, dt=0.02))
    u_r_dot = 0.3 * math.tanh(1.0 * (1.5 - 1.0) / 0.3)      # eq. (21) shape on the reference state
    u_r = 1.0 + 0.02 * u_r_dot
    tau_x = H_KG * (u_r_dot - 1.0 * (1.0 - u_r)) + 45.0      # d_x_hat = 0 at the start, D(1) = 45 N
    assert out.tau_x_N == pytest.approx(tau_x, rel=1e-12)
    assert out.tau_z_Nm == pytest.approx(0.0, abs=1e-12)
    assert out.port == pytest.approx(tau_x / 2 / T_JET_N) and out.stbd == pytest.approx(out.port)


def test_dobs_heading_law_hand_computed():
    """Two steps: the law (k1 = 2, k_r = 3 + 3U, k_i = 0.3), then the lead and the rate observer."""
    ctrl = make_controller("dobs", MODEL)
    I, dt, arm = I_KGM2, 0.02, B_M / 2
    out = ctrl.update(inp(u=1.0, r=0.01, psi=0.3, psi_d=0.8, dt=dt))
    # heading reference starts at psi, r; critically damped (omega 0.3), inside its 3 deg/s^2 limit
    accel = 0.3 ** 2 * 0.5 - 2 * 0.3 * 0.01
    r_r = 0.01 + dt * accel
    psi_r = 0.3 + dt * r_r
    e = 0.3 - psi_r
    k_r = 3.0 + 3.0 * 1.0                                    # U = 1 m/s
    tau_z = I * (accel - 2.0 * e - k_r * (0.01 - r_r)) - NR_PER_U * 1.0 * 0.01   # r_hat = r at the start
    assert out.tau_z_Nm == pytest.approx(tau_z, rel=1e-9)
    assert out.diagnostics["tau_z_cmd_Nm"] == pytest.approx(tau_z, rel=1e-9)   # no lead on the first step
    assert (out.port - out.stbd) * T_JET_N * arm == pytest.approx(tau_z, rel=1e-9)
    # modelled delivered jets = these commands; the observer integrates their moment
    r_hat_pred = 0.01 + dt * tau_z / I
    d_z = I * 0.3 * e * dt
    out2 = ctrl.update(inp(u=1.0, r=0.012, psi=0.3002, psi_d=0.8, dt=dt))
    r_hat = r_hat_pred + min(1.0, 30.0 * dt) * (0.012 - r_hat_pred)
    assert out2.diagnostics["r_hat_rad_s"] == pytest.approx(r_hat, rel=1e-12)
    accel2 = 0.3 ** 2 * (0.8 - psi_r) - 2 * 0.3 * r_r
    r_r2 = r_r + dt * accel2
    e2 = 0.3002 - (psi_r + dt * r_r2)
    tau_z2 = I * (accel2 - 2.0 * e2 - k_r * (r_hat - r_r2)) - NR_PER_U * r_hat - d_z
    assert out2.tau_z_Nm == pytest.approx(tau_z2, rel=1e-9)
    # lead: delivered moment tau_z (step 1) + (T_m / T_c = 0.5 / 0.1, the start belief) * (tau_z2 - tau_z)
    tau_cmd = tau_z + 5.0 * (tau_z2 - tau_z)
    assert out2.diagnostics["tau_z_cmd_Nm"] == pytest.approx(tau_cmd, rel=1e-9)
    assert (out2.port - out2.stbd) * T_JET_N * arm == pytest.approx(tau_cmd, rel=1e-9)


def test_dobs_estimates_bounded_and_no_windup_when_saturated():
    """Speed stuck, a heading 143 deg away: one jet full, the other off, for 10 min."""
    ctrl = make_controller("dobs", MODEL)
    for k in range(30000):
        out = ctrl.update(inp(u=0.2, u_d=3.0, psi=0.0, psi_d=2.5, r=0.0, dt=0.02))
        assert abs(out.diagnostics["d_x_hat_N"]) <= 250.0 + 1e-9
        assert abs(out.diagnostics["d_z_hat_Nm"]) <= 100.0 + 1e-9
    assert (out.port, out.stbd) == (1.0, 0.0)
    # the surge observer is fed the force really delivered (100 N), so it settles at the
    # force the model cannot explain, -(100 N - D(0.2 m/s)), instead of winding up
    assert out.diagnostics["d_x_hat_N"] == pytest.approx(-(T_JET_N - drag(0.2)), abs=1e-6)
    # the heading integral is held while the moment it would grow cannot be delivered
    assert abs(out.diagnostics["d_z_hat_Nm"]) < 1.0


def test_pid_hand_computed():
    out = make_controller("pid", MODEL).update(inp(u=1.0, u_d=1.5, psi=0.1, psi_d=0.0, r=0.01, dt=0.02))
    cruise_throttle = drag(1.5) / (2 * T_JET_N)            # from the nominal model
    u_target = 1.0 + 0.5 * 0.02                             # ATC_ACCEL_MAX 0.5 m/s^2
    throttle = cruise_throttle * u_target / 1.5 + 0.2 * (u_target - 1.0)
    r_d = -1.0 * 0.1                                        # ATC_STR_ANG_P = 1, inside the 10 deg/s limit
    steering = 2.0 * r_d + 2.0 * (r_d - 0.01)              # FF + P (I = 0 at the start)
    assert out.diagnostics["throttle"] == pytest.approx(throttle)
    assert out.diagnostics["steering"] == pytest.approx(steering)
    # port would go negative: the mixer keeps the steering and raises the throttle
    assert out.saturated and out.port == pytest.approx(0.0) and out.stbd == pytest.approx(-2 * steering)


finite = st.floats(allow_nan=False, allow_infinity=False)
inputs = st.builds(ControlInput, finite, finite, finite, finite, finite, finite, finite, finite)


@pytest.mark.parametrize("name", sorted(CONTROLLERS))
@settings(max_examples=150, deadline=None)
@given(xs=st.lists(inputs, min_size=1, max_size=6))
def test_any_finite_input_gives_commands_in_unit_interval(name, xs):
    ctrl = make_controller(name, MODEL)
    for x in xs:
        out = ctrl.update(x)
        assert 0.0 <= out.port <= 1.0 and 0.0 <= out.stbd <= 1.0
        assert math.isfinite(out.tau_x_N) and math.isfinite(out.tau_z_Nm)
        assert all(math.isfinite(v) for v in out.diagnostics.values())


@pytest.mark.parametrize("name", sorted(CONTROLLERS))
def test_non_finite_input_idles_the_jets(name):
    ctrl = make_controller(name, MODEL)
    out = ctrl.update(inp(u=math.nan))
    assert (out.port, out.stbd) == (0.0, 0.0)
    out = ctrl.update(inp(psi_d=math.inf))
    assert (out.port, out.stbd) == (0.0, 0.0)


def test_factory_errors_name_the_problem():
    with pytest.raises(ConfigError, match="unknown controller 'lqr'"):
        make_controller("lqr", MODEL)
    with pytest.raises(ConfigError, match="unknown gain.*k9"):
        make_controller("bs", MODEL, k9=1.0)
    with pytest.raises(ParameterError, match="k1 must be > 0"):
        make_controller("abs", MODEL, k1=-0.1)
    with pytest.raises(ParameterError, match="heading_units"):
        make_controller("bs", MODEL, heading_units="grad")
    assert DEFAULT_CONTROLLER in CONTROLLERS


def test_default_model_is_lightship_with_eq1_thrust():
    model = ControlModel.from_vessel()
    assert model.m_kg == 220.0
    assert model.h_kg == pytest.approx(220.0 * 1.075)          # Table III X_udot = -0.075 m
    assert model.T_jet_max_N == pytest.approx(102.0)           # 204 N bollard pull over two jets
    assert model.surge_drag(1.0) == pytest.approx(55.771 - 6.9627)
    assert model.surge_drag(-1.0) == pytest.approx(-(55.771 - 6.9627))


# ---------------------------------------------------------------- closed loop on the simulator
def fly(scenario, controller, **options):
    from trials.scenarios import RunOptions, run
    return run(scenario, RunOptions(feedback="truth", controller=controller, **options))[0]["metrics"]


def test_abs_holds_speed_better_than_bs_on_the_setpoint_trial():
    bs, abs_ = fly("setpoint", "bs"), fly("setpoint", "abs")
    for window in ("before", "after"):
        key = f"speed_error_{window}_mps"
        assert (bs[key] - abs_[key]) / max(bs[key], abs_[key]) >= 0.4      # lambda >= 40 %


def test_default_controller_has_no_heading_limit_cycle_on_the_full_displacement_boat():
    """Full displacement is yaw-unstable at small sway speed (dobs docstring 3): the old law
    limit-cycled there (+-1.5 deg, 2.5 s, speed 0.13 m/s high); the default must hold both."""
    full = fly("mass-drop", DEFAULT_CONTROLLER)
    assert full["speed_error_before_mps"] < 0.02 and full["heading_error_before_deg"] < 0.3
    turn = fly("setpoint", DEFAULT_CONTROLLER, calm=True, condition="full")   # 1.5 m/s, the worst case
    assert turn["speed_error_after_mps"] < 0.01 and turn["heading_error_after_deg"] < 0.1


def test_default_controller_tows_at_1_m_s_and_reports_running_out_of_thrust_at_1_2():
    held = fly("tow", DEFAULT_CONTROLLER, calm=True)
    assert held["speed_error_after_mps"] < 0.01 and held["heading_error_after_deg"] < 0.5
    short = fly("tow", DEFAULT_CONTROLLER, speed_m_s=1.2)
    assert short["speed_error_after_mps"] > 0.1
    assert short["saturated_after_fraction"] > 0.9
    assert short["heading_error_after_deg"] < 1.0          # yaw priority: heading kept, surge given up


def test_default_controller_gives_less_surge_to_moment_noise_through_the_tow():
    """mass-drop-tow on the EKF (gyro noise in the rate loop): at full thrust into the wind a
    per-tick yaw priority gives up a steady part of the speed to zero-mean moment noise (the
    bound below fails on it, seeds 0 and 2); feeding the allocation's mean surge loss forward
    (dobs docstring 4) makes that part up, and the heading is held."""
    from trials.scenarios import RunOptions, SCENARIOS, resolve, run
    for seed in (0, 2):
        opt = RunOptions(seed=seed)
        doc, tr = run("mass-drop-tow", opt)
        a, b = resolve(SCENARIOS["mass-drop-tow"], opt)[0].after
        shortfall = 1.0 - statistics.fmean(u for t, u in zip(tr.t, tr.u) if a <= t <= b)
        assert shortfall < 0.018
        assert doc["metrics"]["heading_error_after_deg"] < 0.12


def _fly_dobs_open_loop(u_m_s, u_d_m_s, rate_noise_rad_s, ticks=2000, zero_loss=False):
    """DOBS fed a steady state with a noisy yaw rate; per tick (law's tau_x, delivered surge
    force, the fed-forward allocation loss)."""
    import random
    c = make_controller("dobs")
    rng, T = random.Random(3), c.model.T_jet_max_N
    rows = []
    for k in range(ticks):
        if zero_loss:
            c.surge_loss_N = 0.0
        o = c.update(ControlInput(0.02 * k, 0.02, u_m_s, 0.0, rng.gauss(0.0, rate_noise_rad_s), 0.3,
                                  u_d_m_s, 0.3, 0.0))
        rows.append((o.tau_x_N, T * (o.port + o.stbd), o.diagnostics["surge_loss_N"]))
    return c, rows


def test_dobs_feeds_forward_the_surge_the_allocation_takes_at_full_thrust_only():
    c, calm = _fly_dobs_open_loop(1.0, 1.0, 0.0)
    assert all(loss == 0.0 for _, _, loss in calm)             # nothing clipped: nothing added
    c, noisy = _fly_dobs_open_loop(1.3, 1.4, math.radians(0.5))
    T = c.model.T_jet_max_N
    assert all(0.0 <= loss <= max(0.0, 2.0 * T - tau_x) + 1e-9 for tau_x, _, loss in noisy)
    assert statistics.fmean(loss for _, _, loss in noisy[500:]) > 10.0
    _, without = _fly_dobs_open_loop(1.3, 1.4, math.radians(0.5), zero_loss=True)
    delivered = statistics.fmean(f for _, f, _ in noisy[500:])
    assert delivered > statistics.fmean(f for _, f, _ in without[500:]) + 5.0   # mean surge made up
