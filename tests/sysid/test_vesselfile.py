"""The fitted vessel file: read back by the vessel loader with the fitted numbers, tagged with
their uncertainty and logs, written atomically."""
import os
import tomllib

import numpy as np
import pytest

from sysid import vesselfile
from sysid.fit import FitResult
from sysid.model import parameter_values
from vessel import DEFAULT_VEHICLE_FILE, hydro_for, load_vehicle

FITTED = {"X_u": 50.5, "X_uu": -3.25, "T_jet_N": 97.0, "k1": 7.5, "k2": 4.5, "motor_tau_s": 0.27,
          "N_r": -17.0, "N_rr": -1500.0, "I_z": 450.0, "Y_v": -900.0, "N_v": -30.0}


class FakeSegment:
    class rec:
        source = "/data/2024-06-01/flight-03"


def result(condition="full", values=FITTED):
    base = parameter_values(load_vehicle(), condition)
    stderr = {n: abs(v) * 0.02 for n, v in values.items()}
    return FitResult(condition, list(values), dict(base, **values), stderr,
                     {n: (v - 2 * stderr[n], v + 2 * stderr[n]) for n, v in values.items()},
                     np.eye(len(values)), {}, [FakeSegment()], {}, 10, "ok")


def test_fitted_file_round_trips_through_the_vessel_loader(tmp_path):
    out = tmp_path / "fitted.toml"
    back = vesselfile.write(str(out), str(DEFAULT_VEHICLE_FILE), result(), load_vehicle())
    again = parameter_values(load_vehicle(str(out)), "full")
    for name, value in FITTED.items():
        assert again[name] == pytest.approx(value, rel=1e-5), name
    hy = hydro_for(back, "full")
    assert hy.I_z_kgm2 == pytest.approx(450.0, rel=1e-5) and back.T_max_N == pytest.approx(194.0)
    assert hydro_for(back, "lightship").X_u == 55.771            # other conditions untouched
    doc = tomllib.loads(out.read_text())
    rec = doc["sysid"]["fits"]["conditions.full.X_u"]
    assert rec["value"] == 50.5 and rec["stderr"] == pytest.approx(1.01) and rec["logs"] == ["/data/2024-06-01/flight-03"]
    assert rec["interval"] == pytest.approx([48.48, 52.52]) and rec["condition"] == "full"
    bollard = doc["sysid"]["fits"]["waterjet.bollard_pull_total_N"]
    assert bollard["value"] == 194.0 and bollard["stderr"] == pytest.approx(2 * 1.94)
    assert bollard["coefficient"] == "T_jet_N" and bollard["coefficient_value"] == 97.0
    assert "FITTED by usv-sysid (full)" in out.read_text()


def test_a_second_fit_on_a_fitted_file_keeps_the_first_records(tmp_path):
    first, second = tmp_path / "one.toml", tmp_path / "two.toml"
    vesselfile.write(str(first), str(DEFAULT_VEHICLE_FILE), result("full", {"X_u": 50.5, "X_uu": -3.25}),
                     load_vehicle())
    vesselfile.write(str(second), str(first), result("lightship", {"X_u": 60.0, "X_uu": -8.0}),
                     load_vehicle(str(first)))
    fits = tomllib.loads(second.read_text())["sysid"]["fits"]
    assert set(fits) == {"conditions.full.X_u", "conditions.full.X_uu", "conditions.lightship.X_u",
                         "conditions.lightship.X_uu"}
    v = load_vehicle(str(second))
    assert hydro_for(v, "full").X_u == 50.5 and hydro_for(v, "lightship").X_u == 60.0


def test_a_file_the_loader_would_refuse_is_never_written(tmp_path):
    out = tmp_path / "fitted.toml"
    out.write_text("previous contents\n")
    bad = result("full", {"I_z": -5.0})          # no real radius of gyration
    with pytest.raises(ValueError, match="yaw_radius_of_gyration_m must be > 0"):
        vesselfile.write(str(out), str(DEFAULT_VEHICLE_FILE), bad, load_vehicle())
    assert out.read_text() == "previous contents\n"
    assert os.listdir(tmp_path) == ["fitted.toml"]                 # no temporary file left
