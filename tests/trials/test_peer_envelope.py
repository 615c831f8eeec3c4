"""The peer benchmark's envelope block (benchmarks/peer.py): the same draws for both autopilots,
summarised for each by the envelope's own statistics (trials.envelope), with and without the
draws that autopilot flew thrust-limited, and each one's worst draws named by their command.
No binary needed: the records are made up, with known answers."""
from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))
import peer  # noqa: E402


def record(who: str, draw: int, xtrack_max: float, speed_error: float = 0.0) -> dict:
    return {"who": who, "kind": "envelope", "label": f"draw {draw}", "status": "ok",
            "command": f"usv-sim run survey --seed {draw}", "speed_d_mps": 1.5, "current_speed_mps": 0.0,
            "current_toward_deg": None, "xtrack_rms_m": xtrack_max / 4.0, "xtrack_max_m": xtrack_max,
            "turn_xtrack_max_m": 1.0, "leg_speed_error_mps": speed_error, "mission_complete": True}


def test_each_autopilot_is_judged_without_its_own_thrust_limited_draws():
    records = [record("ours", 0, 0.8), record("ours", 1, 1.2),
               record("ardupilot", 0, 4.0), record("ardupilot", 1, 9.0, speed_error=0.3)]
    doc = peer.build(records, 0, "v", "params", "command", "commit")
    assert doc["envelope"]["ours"]["xtrack_max_m"] == pytest.approx(1.2)
    assert doc["envelope"]["ardupilot"]["xtrack_max_m"] == pytest.approx(9.0)
    lim = doc["envelope_report"]["ardupilot"]["not_thrust_limited"]
    assert lim["runs"] == 1 and lim["xtrack_max_m"] == pytest.approx(4.0)
    assert doc["envelope_report"]["ours"]["not_thrust_limited"]["runs"] == 2
    text = peer.markdown(doc)
    assert "| `xtrack_max_m` | 1.200 | 9.000 | 1.200 | 4.000 | <= 1.5 (met) |" in text
    assert "ours 0 / 0 / 0, ArduPilot 1 / 0 / 0" in text
    worst = text.split("Worst draws by `xtrack_max_m`, ArduPilot:")[1]
    assert worst.index("--seed 1") < worst.index("--seed 0")       # the worst first
    assert "| scenario | metric |" not in text                      # no scenario was flown


def test_a_share_is_reported_for_both_without_a_ratio():
    held = [{"who": who, "kind": "speed-hold", "label": "seed 0", "status": "ok",
             "speed_error_after_mps": err, "jet_at_limit_after_fraction": share}
            for who, err, share in (("ours", 0.01, 0.5), ("ardupilot", 0.02, 0.8))]
    doc = peer.build(held, 1, "v", "params", "command", "commit")
    rows = {r["metric"]: r for r in doc["rows"] if r["scenario"] == "speed-hold"}
    assert rows["speed_error_after_mps"]["ratio"] == pytest.approx(2.0)
    share = rows["jet_at_limit_after_fraction"]
    assert (share["ours"], share["ardupilot"], share["ratio"]) == (0.5, 0.8, None)
    assert "| speed-hold | `jet_at_limit_after_fraction` | 0.500 | 0.800 | - | - |" in peer.markdown(doc)


def test_the_ideal_imu_speed_hold_is_flown_by_ours_alone_and_set_beside_ardupilots_speed_hold():
    todo = [j for j in peer.jobs(1, 0, "ardurover", "p") if j[1].startswith("speed-hold")]
    assert sorted((j[0], j[1]) for j in todo) == [("ardupilot", "speed-hold"), ("ours", "speed-hold"),
                                                   ("ours", "speed-hold-ideal-imu")]
    ideal = next(j for j in todo if j[1] == "speed-hold-ideal-imu")[3]
    plain = next(j for j in todo if j[1] == "speed-hold" and j[0] == "ours")[3]
    assert ideal == (*plain, "--plant", "imu-noise-scale=0")       # the same run, the gyro's noise off
    held = [{"who": who, "kind": kind, "label": "seed 0", "status": "ok", "speed_error_after_mps": err,
             "jet_at_limit_after_fraction": 0.5}
            for who, kind, err in (("ours", "speed-hold", 0.01), ("ardupilot", "speed-hold", 0.02),
                                   ("ours", "speed-hold-ideal-imu", 0.008))]
    rows = {(r["scenario"], r["metric"]): r for r in peer.build(held, 1, "v", "params", "command", "commit")["rows"]}
    row = rows[("speed-hold-ideal-imu", "speed_error_after_mps")]
    assert (row["ours"], row["ardupilot"], row["ratio"], row["target_ratio"]) == (0.008, 0.02, 2.5, None)
    assert rows[("speed-hold", "speed_error_after_mps")]["ratio"] == pytest.approx(2.0)


def test_only_the_envelope_flies_no_scenario_and_only_the_scenarios_no_draw():
    assert {j[1] for j in peer.jobs(0, 2, "ardurover", "p")} == {"envelope"}
    assert len(peer.jobs(0, 2, "ardurover", "p")) == 4               # each draw by both
    assert "envelope" not in {j[1] for j in peer.jobs(1, 0, "ardurover", "p")}


def test_each_draw_is_kept_in_draw_order_and_the_distributions_are_drawn(tmp_path):
    records = [record("ours", 1, 1.2), record("ours", 0, 0.8),
               record("ardupilot", 0, 4.0), record("ardupilot", 1, 9.0, speed_error=0.3)]
    doc = peer.build(records, 0, "v", "params", "command", "commit")
    ours, theirs = doc["envelope_draws"]["ours"], doc["envelope_draws"]["ardupilot"]
    assert [d["draw"] for d in ours] == [0, 1]
    assert [d["xtrack_max_m"] for d in ours] == [0.8, 1.2]
    assert [d["thrust_limited"] for d in theirs] == [False, True]
    path = tmp_path / "peer-envelope.png"
    peer.plot_envelope(doc, str(path))
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
