"""`--plant KEY=VALUE`: the simulated boat changes, the controllers' nominal model does not."""
import json
import subprocess
import sys
from dataclasses import fields

import pytest

from autopilot.control import ControlModel, DobsGains
from sim.plant import PlantVariation
from sim.simulator import Simulator
from trials.scenarios import RunOptions, run
from trials.stack import StackPilot

EVERY_KEY = PlantVariation(motor_lag_s=0.6, drag_scale=1.4, yaw_damping_scale=0.7, inertia_scale=1.5,
                           added_mass_scale=1.3, thrust_scale=0.8, jet_asymmetry=0.1, sensor_latency_s=0.2)


def same_model(a: ControlModel, b: ControlModel) -> bool:
    numbers = [f.name for f in fields(ControlModel) if f.name != "surge_drag"]
    return (all(getattr(a, n) == getattr(b, n) for n in numbers)
            and all(a.surge_drag(u) == b.surge_drag(u) for u in (0.5, 1.0, 2.0, 3.5)))


@pytest.mark.parametrize("controller", ["dobs", "abs", "bs"])
def test_plant_options_never_reach_the_controllers_model(controller):
    sim = Simulator(condition="full", plant=EVERY_KEY)
    pilot = StackPilot(sim, 1.0, controller=controller, gains={}, feedback="estimate", faults=(), seed=0,
                       under_way=False, rate_hz=50, setpoint=(1.0, 0.0))
    try:
        ctrl = pilot.ap.controller
        assert same_model(ctrl.model, ControlModel.from_vessel())   # the vessel file's lightship model
        if controller == "dobs":
            assert ctrl.gains.motor_lag_s == DobsGains().motor_lag_s
        assert sim.tau_motor_s == 0.6 and pilot.sitl.sensor_latency_s == 0.2   # while the plant did change
        assert sim.dyn.hy.I_z_kgm2 != ControlModel.from_vessel().I_yaw_kgm2
    finally:
        pilot.stack.close()


def test_run_records_the_plant_and_the_plant_changes_the_result():
    opt = RunOptions(feedback="truth", calm=True, speed_m_s=2.5)
    nominal, _ = run("setpoint", opt)
    weak, _ = run("setpoint", RunOptions(feedback="truth", calm=True, speed_m_s=2.5,
                                         plant=PlantVariation(thrust_scale=0.8)))
    assert nominal["plant"] == {} and weak["plant"] == {"thrust-scale": 0.8}
    # 2.5 m/s is within reach of the nominal jets (top speed 2.70 m/s), not of 80 % of them (2.40)
    assert nominal["metrics"]["speed_error_after_mps"] < 0.05
    assert weak["metrics"]["speed_error_after_mps"] > 0.08 and weak["metrics"]["saturated_after_fraction"] > 0.9


def test_json_document_carries_the_plant_options():
    p = subprocess.run([sys.executable, "-m", "trials.cli", "run", "accel", "--plant", "thrust-scale=0.8",
                        "--plant", "motor-lag=0.4", "--json", "-"], capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    doc = json.loads(p.stdout)
    assert doc["plant"] == {"motor-lag": 0.4, "thrust-scale": 0.8}
    assert doc["metrics"]["steady_speed_mps"] < 2.5                # nominal 2.70 m/s
