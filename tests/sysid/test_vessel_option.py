"""A fitted vessel file as the controllers' nominal model: `usv-sim run|compare --vessel FILE`
changes the controllers' model only, never the simulated boat."""
import pytest

from sim.simulator import Simulator
from trials.cli import main
from trials.scenarios import SCENARIOS, RunOptions, resolve
from trials.stack import StackPilot, preroll_s
from vessel import DEFAULT_VEHICLE_FILE


def test_a_bad_vessel_file_is_refused_with_exit_2(tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        main(["run", "setpoint", "--vessel", str(tmp_path / "none.toml")])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert err.startswith("usv-sim") and "none.toml" in err and err.count("\n") == 1


def test_the_controllers_fly_on_the_file_and_the_plant_stays_the_packaged_boat(tmp_path):
    fitted = tmp_path / "fitted.toml"
    fitted.write_text(DEFAULT_VEHICLE_FILE.read_text().replace("bollard_pull_total_N = 204.0",
                                                               "bollard_pull_total_N = 180.0"))
    sc, env = resolve(SCENARIOS["setpoint"], RunOptions())
    pilots = {}
    for label, path in (("packaged", None), ("fitted", str(fitted))):
        sim = Simulator(env=env)
        pilots[label] = StackPilot(sim, preroll_s(False), controller="dobs", gains={}, feedback="truth",
                                   faults=(), seed=0, under_way=False, rate_hz=50,
                                   setpoint=(1.0, 0.0), vessel_file=path)
    assert pilots["packaged"].ap.controller.model.T_jet_max_N == 102.0
    assert pilots["fitted"].ap.controller.model.T_jet_max_N == 90.0
    assert pilots["fitted"].sim.vehicle.T_max_N == 204.0              # the plant: the packaged boat
    for pilot in pilots.values():
        pilot.finish()
