"""The scalar kernel of sim/vessel.py equals eq. (3) written with matrices."""
import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from sim.vessel import VesselDynamics
from tests.sim.matrix_form import nu_dot
from vessel import CONDITIONS, hydro_for, load_vehicle

VEHICLE = load_vehicle()
speed = st.floats(-3.0, 3.0)


@settings(max_examples=60, deadline=None)
@given(st.sampled_from(CONDITIONS), speed, st.floats(-1.0, 1.0), st.floats(-0.6, 0.6),
       st.floats(0, 200), st.floats(-150, 150))
def test_scalar_kernel_matches_matrix_form(condition, u, v, r, X, N):
    hy = hydro_for(VEHICLE, condition)
    got = VesselDynamics(hy).nu_r_dot(u, v, r, X, 0.0, N)
    want = nu_dot(hy, np.array([u, v, r]), np.array([X, 0.0, N]))
    assert np.allclose(got, want, rtol=1e-9, atol=1e-9)


@settings(max_examples=60, deadline=None)
@given(st.sampled_from(CONDITIONS), speed, st.floats(-1.0, 1.0), st.floats(-0.6, 0.6),
       st.floats(0.0, 1.0), st.floats(0.0, 1.0), st.floats(-40, 40), st.floats(-40, 40), st.floats(-60, 60))
def test_simulator_inlined_derivative_matches_matrix_form(condition, u, v, r, c_port, c_stbd, X, Y, N):
    from sim.simulator import Simulator
    sim = Simulator(VEHICLE, condition=condition, motor_lag=False)
    sim.set_command(c_port, c_stbd)
    sim.step()                                  # applies the commands to the jets
    hy, hb = sim.dyn.hy, 0.5 * sim.dyn.hy.B_m
    t_port, t_stbd = sim.jet.thrust_N(c_port, u + r * hb), sim.jet.thrust_N(c_stbd, u - r * hb)
    tau = np.array([t_port + t_stbd + X, Y, (t_port - t_stbd) * hb + N])
    want = nu_dot(hy, np.array([u, v, r]), tau)
    got = sim.derivatives(0.3, u, v, r, (X, Y, N))[3:]
    assert np.allclose(got, want, rtol=1e-9, atol=1e-9)


@settings(max_examples=40, deadline=None)
@given(st.sampled_from(CONDITIONS), speed, st.floats(-1.0, 1.0), st.floats(-0.6, 0.6),
       st.floats(0.0, 1.0), st.floats(0.0, 1.0), st.floats(-40, 40), st.floats(-40, 40), st.floats(-60, 60))
def test_compiled_step_equals_the_interpreted_kernel_bit_for_bit(condition, u, v, r, c_port, c_stbd, X, Y, N):
    """numba compiles the RK4 step; the same source interpreted (numba absent) gives the same
    bits, so a trial's numbers do not depend on whether numba is installed."""
    from sim import simulator
    sim = simulator.Simulator(VEHICLE, condition=condition, motor_lag=False)
    sim.set_command(c_port, c_stbd)
    sim.step()
    args = (sim._k, sim._jet, (c_port, c_stbd), (0.1, -0.2), (X, Y, N), sim.dt_s, (3.0, -4.0, 0.3, u, v, r))
    compiled = simulator.rk4_step(*args)
    with pytest.MonkeyPatch.context() as mp:      # the Python source of every function
        for name in ("derivatives", "held_jets"):
            fn = getattr(simulator, name)
            mp.setattr(simulator, name, getattr(fn, "py_func", fn))
        interpreted = getattr(simulator.rk4_step, "py_func", simulator.rk4_step)(*args)
    assert compiled == interpreted


@settings(max_examples=40, deadline=None)
@given(st.sampled_from(CONDITIONS), speed, st.floats(-1.0, 1.0), st.floats(-0.6, 0.6),
       st.floats(0.0, 1.0), st.floats(0.0, 1.0), st.floats(0.1, 15.0), st.floats(-7.0, 7.0),
       st.booleans(), st.floats(-40, 40), st.floats(-60, 60))
def test_compiled_plant_step_with_wind_and_tow_equals_the_interpreted_one_and_the_python_loads(
        condition, u, v, r, c_port, c_stbd, wind_speed, wind_from, towing, T, N):
    """The wind loads run compiled inside the step: the same bits as interpreted, and as the
    step of ``rk4_step`` with ``Simulator._env_loads`` (the loads summed in Python)."""
    from sim import environment, simulator
    from sim.environment import Environment, WindSpec
    sim = simulator.Simulator(VEHICLE, condition=condition, env=Environment(wind=WindSpec(wind_speed, 0.0)))
    sim.wind.gust_dir = wind_from                    # any direction, through the gust state
    x = (3.0, -4.0, 0.3, u, v, r)
    tow = (T, 0.1 * T, N)
    args = (sim._k, sim._jet, (c_port, c_stbd), (0.1, -0.2), True, sim.wind.coefficients, sim.wind.now(),
            towing, tow, sim.dt_s, x)
    compiled = simulator.plant_step(*args)
    with pytest.MonkeyPatch.context() as mp:      # the Python source of every function
        for module, name in ((simulator, "derivatives"), (simulator, "held_jets"), (simulator, "rk4_step"),
                             (simulator, "wind_loads"), (environment, "wind_loads")):
            fn = getattr(module, name)
            mp.setattr(module, name, getattr(fn, "py_func", fn))
        interpreted = getattr(simulator.plant_step, "py_func", simulator.plant_step)(*args)
        wx, wy, wn = sim.wind.loads(x[2], u, v)          # interpreted wind_loads
    ext = (0.0 + wx + (T if towing else 0.0), 0.0 + wy + (0.1 * T if towing else 0.0),
           0.0 + wn + (N if towing else 0.0))
    assert compiled == interpreted == simulator.rk4_step(*args[:4], ext, sim.dt_s, x)
