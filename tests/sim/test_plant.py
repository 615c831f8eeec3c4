"""Plant options (sim.plant.PlantVariation): each changes what it names in the simulated boat."""
import math

import pytest

from hal.geodesy import wrap_pi
from hal.interfaces import MotorCommand
from hal.sitl import SitlHal
from hal.sitl_sensors import SensorModel
from sim.environment import Environment
from sim.plant import PLANT_KEYS, PlantVariation, parse_plant, parse_plant_option
from sim.simulator import Simulator
from tests.hal.test_hal_sitl import fly
from vessel import hydro_for, load_vehicle

VEHICLE = load_vehicle()


def top_speed(sim: Simulator) -> float:
    sim.set_command(1.0, 1.0)
    sim.advance_to(60.0)
    return sim.state.u_m_s


def eq15_top_speed(thrust_factor: float, drag_factor: float = 1.0) -> float:
    """Surge row of eq. (15) at equilibrium: f (T_port + T_stbd)(u) = drag_factor D(u), by bisection."""
    hy = hydro_for(VEHICLE, "lightship")
    jet = Simulator(VEHICLE).jet
    lo, hi = 0.5, 3.5
    for _ in range(60):
        u = 0.5 * (lo + hi)
        if 2.0 * thrust_factor * jet.thrust_N(1.0, u) > drag_factor * hy.surge_drag_N(u):
            lo = u
        else:
            hi = u
    return lo


def test_nominal_variation_changes_nothing():
    a, b = Simulator(seed=1), Simulator(seed=1, plant=PlantVariation())
    for sim in (a, b):
        sim.set_command(0.9, 0.6)
        sim.advance_to(20.0)
    assert a.state == b.state and PlantVariation().options() == {} and PlantVariation().nominal


@pytest.mark.parametrize("thrust, drag", [(0.8, 1.0), (1.1, 1.0), (1.0, 1.4), (1.0, 0.7)])
def test_thrust_and_drag_scale_move_the_top_speed_as_eq_15_predicts(thrust, drag):
    u = top_speed(Simulator(plant=PlantVariation(thrust_scale=thrust, drag_scale=drag)))
    assert u == pytest.approx(eq15_top_speed(thrust, drag), abs=0.01)
    nominal = eq15_top_speed(1.0)
    assert (u < nominal - 0.1) if thrust * 1.0 / drag < 1.0 else (u > nominal + 0.05)


def test_thrust_scale_scales_the_bollard_pull():
    sim = Simulator(plant=PlantVariation(thrust_scale=0.8), motor_lag=False)
    sim.set_command(1.0, 1.0)
    sim.step()
    assert sim.state.thrust_port_N + sim.state.thrust_stbd_N == pytest.approx(0.8 * 204.0, rel=1e-3)


@pytest.mark.parametrize("lag_s", [0.1, 0.4, 0.6])
def test_motor_lag_delays_the_thrust_step(lag_s):
    sim = Simulator(plant=PlantVariation(motor_lag_s=lag_s))
    sim.set_command(1.0, 1.0)
    sim.advance_to(lag_s)                       # one time constant: 1 - 1/e of the step
    assert sim.state.cmd_port == pytest.approx(1.0 - math.exp(-1.0), abs=0.01)
    assert sim.state.thrust_port_N == pytest.approx((1.0 - math.exp(-1.0)) * 102.0, rel=0.03)   # barely moving
    nominal = Simulator()
    nominal.set_command(1.0, 1.0)
    nominal.advance_to(lag_s)
    assert (nominal.state.thrust_port_N > sim.state.thrust_port_N) == (lag_s > 0.2)


def test_jet_asymmetry_makes_port_stronger_and_equal_commands_turn_to_starboard():
    sim = Simulator(plant=PlantVariation(jet_asymmetry=0.1), motor_lag=False)
    sim.set_command(0.7, 0.7)
    sim.step()
    s = sim.state
    assert s.thrust_port_N / s.thrust_stbd_N == pytest.approx(1.1 / 0.9, rel=1e-3)   # inflows barely differ yet
    sim.advance_to(10.0)
    assert sim.state.r_rad_s > 0.01            # more port thrust turns to starboard
    mirror = Simulator(plant=PlantVariation(jet_asymmetry=-0.1), motor_lag=False)
    mirror.set_command(0.7, 0.7)
    mirror.advance_to(10.0)
    assert mirror.state.r_rad_s == pytest.approx(-sim.state.r_rad_s, rel=1e-9)


def test_inertia_and_added_mass_scales_change_the_response_to_a_force_as_eq_3_predicts():
    hy = hydro_for(VEHICLE, "lightship")

    def first_rates(plant):
        sim = Simulator(plant=plant, motor_lag=False)
        sim.set_command(1.0, 0.0)              # at rest: 102 N surge, 102 * B/2 N*m yaw
        sim.step()
        return sim.state.u_dot_m_s2, sim.state.r_dot_rad_s2

    def predicted(I_scale, a_scale):
        # eq. (3) at rest: M nu_dot = tau, sway-yaw block inverted by hand
        m, N_rdot, Y_vdot = hy.m_kg, a_scale * hy.N_rdot, a_scale * hy.Y_vdot
        Y_rdot, N_vdot = a_scale * hy.Y_rdot, a_scale * hy.N_vdot
        a, b, c, d = m - Y_vdot, -Y_rdot, -N_vdot, I_scale * hy.I_z_kgm2 - N_rdot
        tau_x, tau_n = 102.0, 102.0 * 0.5 * hy.B_m
        return tau_x / (m - a_scale * hy.X_udot), a / (a * d - b * c) * tau_n

    for I_scale, a_scale in ((1.0, 1.0), (1.5, 1.0), (0.7, 1.0), (1.0, 2.0), (1.0, 0.0)):
        got = first_rates(PlantVariation(inertia_scale=I_scale, added_mass_scale=a_scale))
        assert got == pytest.approx(predicted(I_scale, a_scale), rel=0.01)
    slow, fast = first_rates(PlantVariation(inertia_scale=1.5)), first_rates(PlantVariation(inertia_scale=0.7))
    assert slow[1] < fast[1] and slow[0] == pytest.approx(fast[0], rel=1e-3)   # I_z: yaw only


def test_yaw_damping_scale_scales_N_r_and_N_rr_only_and_slows_the_turn():
    nominal = hydro_for(VEHICLE, "lightship")
    scaled = PlantVariation(yaw_damping_scale=1.4).hydro(nominal)
    assert scaled.Nr_k == pytest.approx(1.4 * nominal.Nr_k) and scaled.N_rr == pytest.approx(1.4 * nominal.N_rr)
    assert (scaled.N_vv, scaled.Y_vv, scaled.X_u, scaled.I_z_kgm2) == (nominal.N_vv, nominal.Y_vv, nominal.X_u,
                                                                       nominal.I_z_kgm2)

    def steady_turn(k):
        sim = Simulator(u0_m_s=1.5, plant=PlantVariation(yaw_damping_scale=k))
        sim.set_command(0.8, 0.4)
        sim.advance_to(30.0)
        return sim.state.r_rad_s
    assert steady_turn(1.4) < steady_turn(1.0) < steady_turn(0.7)


def test_drag_scale_applies_after_the_payload_drop_too():
    from sim.environment import PayloadEvent
    sim = Simulator(condition="full", env=Environment(payload_events=(PayloadEvent(1.0, "lightship"),)),
                    plant=PlantVariation(drag_scale=1.4))
    sim.advance_to(2.0)
    assert sim.condition == "lightship"
    assert sim.dyn.hy.X_u == pytest.approx(1.4 * hydro_for(VEHICLE, "lightship").X_u)


def test_sensor_latency_delivers_compass_and_gps_late():
    latency = 0.2

    def hal_for(lag):
        return SitlHal(Simulator(env=Environment(), seed=3, plant=PlantVariation(sensor_latency_s=lag)), seed=3)

    prompt, late = hal_for(0.0), hal_for(latency)
    got = {}
    for name, hal in (("prompt", prompt), ("late", late)):
        got[name] = fly(hal, 8.0, cmd=MotorCommand(1.0, 0.0), dt_s=0.01)   # a hard turn to starboard
    # same samples (same seed), each arriving 0.2 s later
    assert [h.heading_rad for h in got["late"].headings] == [h.heading_rad for h in got["prompt"].headings][:len(got["late"].headings)]
    for a, b in zip(got["prompt"].headings, got["late"].headings):
        assert b.t_s - a.t_s == pytest.approx(latency, abs=0.011)
    for a, b in zip(got["prompt"].fixes, got["late"].fixes):
        assert (b.lat_deg, b.lon_deg) == (a.lat_deg, a.lon_deg)
        assert b.t_s - a.t_s == pytest.approx(latency, abs=0.011)
    assert len(got["late"].fixes) < len(got["prompt"].fixes)
    # what the compass says at arrival is the true heading 0.2 s before it, 1-2 deg behind in this turn
    psi = {round(s.t_s, 2): s.psi_rad for s in got["late"].truth}
    turning = [h for h in got["late"].headings if h.t_s > 4.0]
    behind = [abs(math.degrees(wrap_pi(h.heading_rad - psi[round(h.t_s, 2)]))) for h in turning]
    then = [abs(math.degrees(wrap_pi(h.heading_rad - psi[round(h.t_s - latency, 2)]))) for h in turning]
    assert sum(then) / len(then) < 0.3 < 1.0 < sum(behind) / len(behind)


def test_gps_error_scale_zero_is_an_ideal_receiver_and_leaves_the_other_noise_alone():
    """gps-error-scale=0: every fix is the true position (and velocity), while the IMU and the
    compass draw the same noise as with the full GPS error model (the same draws are made)."""
    def hal_for(scale):
        return SitlHal(Simulator(env=Environment(), seed=3, plant=PlantVariation(gps_error_scale=scale)), seed=3)

    got = {scale: fly(hal_for(scale), 6.0, cmd=MotorCommand(0.8, 0.5), dt_s=0.01) for scale in (0.0, 1.0, 2.0)}
    hal = hal_for(0.0)
    truth = {round(s.t_s, 2): s for s in got[0.0].truth}
    errors = {}
    for scale, run in got.items():
        errs = []
        for fix in run.fixes:
            s = truth[round(fix.t_s, 2)]
            n, e, _ = hal.frame.to_ned(fix.lat_deg, fix.lon_deg, 0.0)
            errs.append(math.hypot(n - s.north_m, e - s.east_m))
        errors[scale] = max(errs)
    assert errors[0.0] < 0.01 < errors[1.0] < errors[2.0]       # ideal; the model; twice the model
    assert [h.heading_rad for h in got[0.0].headings] == [h.heading_rad for h in got[1.0].headings]
    assert [i.gyro_z_rad_s for i in got[0.0].imu] == [i.gyro_z_rad_s for i in got[1.0].imu]
    assert parse_plant(["gps-error-scale=0"]).options() == {"gps-error-scale": 0.0}
    with pytest.raises(ValueError, match="outside"):
        parse_plant_option("gps-error-scale=-1")


def test_imu_noise_scale_zero_is_a_noiseless_gyro_and_leaves_the_other_noise_alone():
    """imu-noise-scale=0: every gyro sample is the true yaw rate plus the constant bias
    (quantised), while the GPS and the compass draw the same noise as at the full model."""
    def hal_for(scale):
        return SitlHal(Simulator(env=Environment(), seed=3, plant=PlantVariation(imu_noise_scale=scale)), seed=3)

    got = {scale: fly(hal_for(scale), 6.0, cmd=MotorCommand(0.8, 0.5), dt_s=0.01) for scale in (0.0, 1.0)}
    truth = {round(s.t_s, 2): s for s in got[0.0].truth}
    bias = hal_for(0.0).errors.gyro_bias_rad_s[2]

    def gyro_error(run):
        return [abs(i.gyro_z_rad_s - truth[round(i.t_s, 2)].r_rad_s - bias) for i in run.imu
                if round(i.t_s, 2) in truth]
    step = math.radians(SensorModel().gyro_resolution_deg_s)
    assert max(gyro_error(got[0.0])) <= step / 2 + 1e-12 < max(gyro_error(got[1.0]))
    assert [h.heading_rad for h in got[0.0].headings] == [h.heading_rad for h in got[1.0].headings]
    assert [f.lat_deg for f in got[0.0].fixes] == [f.lat_deg for f in got[1.0].fixes]
    assert parse_plant(["imu-noise-scale=0"]).options() == {"imu-noise-scale": 0.0}
    with pytest.raises(ValueError, match="outside"):
        parse_plant_option("imu-noise-scale=6")


@pytest.mark.parametrize("text, needle", [
    ("motor-lag", "KEY=VALUE"), ("motor-lag=slow", "not a number"), ("mass=2", "unknown plant option"),
    ("drag-scale=0", "outside"), ("jet-asymmetry=0.9", "outside"), ("sensor-latency=-1", "outside"),
    ("thrust-scale=inf", "finite"), ("inertia-scale=nan", "finite"),
])
def test_bad_plant_options_name_what_is_wrong(text, needle):
    with pytest.raises(ValueError, match=needle):
        parse_plant_option(text)


def test_parse_plant_and_options_round_trip():
    p = parse_plant(["motor-lag=0.4", " drag-scale = 1.4", "jet-asymmetry=-0.1", "sensor-latency=0.2"])
    assert p == PlantVariation(motor_lag_s=0.4, drag_scale=1.4, jet_asymmetry=-0.1, sensor_latency_s=0.2)
    assert p.options() == {"motor-lag": 0.4, "drag-scale": 1.4, "jet-asymmetry": -0.1, "sensor-latency": 0.2}
    assert PlantVariation.from_options(p.options()) == p
    assert p.jet_scales() == pytest.approx((1.0 * 0.9, 1.0 * 1.1))
    assert set(PLANT_KEYS) == {"motor-lag", "drag-scale", "yaw-damping-scale", "inertia-scale",
                               "added-mass-scale", "thrust-scale", "jet-asymmetry", "sensor-latency",
                               "gps-error-scale", "imu-noise-scale"}
    with pytest.raises(ValueError, match="given twice"):
        parse_plant(["motor-lag=0.4", "motor-lag=0.5"])
    with pytest.raises(ValueError, match="not a number"):
        PlantVariation.from_options({"motor-lag": "slow"})
