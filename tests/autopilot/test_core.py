"""Autopilot core on the lockstep SITL: arming checks, modes, setpoints, manual mixing, TEST."""
import math

import pytest

from apps.sitl_main import build_sitl_stack
from autopilot.errors import ParameterError
from autopilot.modes import ModeNumber
from trials.missions import waypoints


@pytest.fixture
def vehicle():
    stack, sitl = build_sitl_stack()
    yield stack, sitl
    stack.close()


def test_prearm_checks(vehicle):
    stack, sitl = vehicle
    ap = stack.autopilot
    assert ap.arm() == (False, "EKF not converged")           # before any sensor data
    assert not ap.armed and ap.events[-1].kind == "arming"
    stack.run(1.0)
    sitl.set_rc_signal("cut")
    stack.run(2.0)
    assert ap.arm() == (False, "RC not present")
    stack.params.set("ARMING_RC_REQ", 0)
    assert ap.arm() == (True, "armed") and ap.status.armed is False   # status updates next tick
    stack.run(2.1)
    assert ap.status.armed


def test_invalid_rc_parameters_are_refused_and_arming_still_works(vehicle):
    stack, sitl = vehicle
    ap = stack.autopilot
    stack.run(1.0)
    with pytest.raises(ParameterError, match="RCMAP_THROTTLE and MODE_CH both on RC channel 3"):
        stack.params.set("MODE_CH", 3)                   # same channel as the throttle
    assert stack.params.get("MODE_CH") == 5
    assert ap.arm() == (True, "armed")


def test_gps_loss_is_a_health_event_and_keeps_auto():
    stack, sitl = build_sitl_stack(faults=["gps-loss@10:5"])
    ap = stack.autopilot
    stack.run(1.0)
    assert ap.upload_mission(waypoints(sitl.frame, [(200.0, 0.0)]))[0]
    assert ap.arm()[0] and ap.set_mode(ModeNumber.AUTO)[0]
    stack.run(20.0)
    kinds = {(e.kind, e.detail.split(":")[0].split(" ")[0]) for e in ap.events}
    assert ("health", "gps") in kinds and ("failsafe", "gps") not in kinds
    assert ap.mode == ModeNumber.AUTO                          # dead reckoning carried it through
    stack.close()


def test_forced_arming_and_disarm(vehicle):
    stack, _ = vehicle
    ap = stack.autopilot
    assert ap.arm(force=True) == (True, "armed")
    assert ap.disarm() == (True, "disarmed") and not ap.armed
    assert [e.detail for e in ap.events if e.kind == "arming"] == ["armed (forced)", "disarmed"]


def test_auto_without_a_mission_is_refused_and_the_rc_switch_loiters(vehicle):
    stack, sitl = vehicle
    ap = stack.autopilot
    stack.run(1.0)
    assert ap.arm()[0]
    assert ap.set_mode(ModeNumber.AUTO) == (False, "AUTO refused: no mission items")
    sitl.set_rc(throttle=0.6, steering=0.5, auto=False)       # MANUAL, then flip to auto
    stack.run(8.0)
    assert ap.mode == ModeNumber.MANUAL
    sitl.set_rc(auto=True)
    stack.run(8.5)
    assert ap.mode == ModeNumber.LOITER
    assert any(e.detail == "RC switch AUTO: no mission items -> LOITER where the boat is"
               for e in ap.events)
    assert ap.upload_mission(waypoints(sitl.frame, [(100.0, 0.0)]))[0]
    sitl.set_rc(auto=False)
    stack.run(9.0)
    sitl.set_rc(auto=True)                                    # now a mission can be flown
    stack.run(9.5)
    assert ap.mode == ModeNumber.AUTO


def test_setpoints_are_refused_outside_guided_and_flown_in_it(vehicle):
    """As Rover (Mode::set_desired_speed is false but in the modes that take it): HOLD takes no
    speed or heading setpoint and changes nothing; GUIDED starts holding the present heading at
    zero speed, then flies the setpoints it is given."""
    stack, sitl = vehicle
    ap = stack.autopilot
    stack.run(1.0)
    assert ap.set_heading(math.radians(-90.0)) == (False, "HOLD takes no heading setpoint (GUIDED does)")
    assert ap.set_speed(1.5)[0] is False
    assert ap.arm()[0] and ap.set_mode(ModeNumber.GUIDED)[0]
    stack.run(1.1)
    assert ap.setpoint.u_d_m_s == 0.0
    assert abs(math.remainder(ap.setpoint.psi_d_rad - sitl.truth.psi_rad, math.tau)) < math.radians(5)
    assert ap.set_speed(9.0)[0] is False and ap.set_heading(math.nan)[0] is False
    assert ap.set_heading(math.radians(-90.0))[0] and ap.set_speed(1.5)[0]
    stack.run(1.2)
    assert ap.setpoint.psi_d_rad == pytest.approx(math.radians(270.0))
    assert ap.setpoint.u_d_m_s == 1.5
    stack.run(60.0)
    assert abs(math.degrees(math.remainder(sitl.truth.psi_rad - math.radians(270), math.tau))) < 5
    assert sitl.truth.u_m_s > 1.2


def test_guided_setpoints_apply_at_once(vehicle):
    stack, sitl = vehicle
    ap = stack.autopilot
    stack.run(1.0)
    assert ap.arm()[0] and ap.set_mode(ModeNumber.GUIDED)[0]
    stack.run(1.02)
    assert ap.setpoint.u_d_m_s == 0.0                                   # GUIDED waits for a speed
    ap.set_speed(1.0)
    ap.set_heading(math.radians(45))
    stack.run(1.04)
    assert ap.setpoint.u_d_m_s == 1.0 and ap.setpoint.psi_d_rad == pytest.approx(math.radians(45))
    stack.run(40.0)
    assert ap.status.u_d_m_s == 1.0 and sitl.truth.u_m_s > 0.7


def test_manual_rc_mixing_reaches_the_jets(vehicle):
    stack, sitl = vehicle
    ap = stack.autopilot
    stack.run(1.0)
    assert ap.arm()[0]
    sitl.set_rc(throttle=0.5, steering=0.25, auto=False)
    stack.run(2.0)
    assert ap.mode == ModeNumber.MANUAL
    port, stbd = sitl.sim.cmd
    trim, high, dz = 992, 1811, 40                           # RC3/RC1 defaults: FrSky, 40 dead
    sent = lambda x: round(trim + x * (high - trim))         # the SITL transmitter (no dead zone)
    throttle = (sent(0.5) - trim - dz) / (high - trim - dz)
    steering = (sent(0.25) - trim - dz) / (high - trim - dz)
    assert port == pytest.approx(throttle + steering, abs=0.01)
    assert stbd == pytest.approx(throttle - steering, abs=0.01)


def test_gcs_sticks_when_no_rc_and_their_timeout(vehicle):
    stack, sitl = vehicle
    ap = stack.autopilot
    stack.params.set("FS_THR_ENABLE", 0)
    stack.params.set("ARMING_RC_REQ", 0)
    sitl.set_rc_signal("cut")
    stack.run(1.0)
    assert ap.arm()[0] and ap.set_mode(ModeNumber.MANUAL)[0]
    assert ap.manual_input(0.8, 0.0, "gcs") == (True, "sticks from gcs")
    stack.run(1.5)
    assert sitl.sim.cmd[0] == pytest.approx((0.8 - 0.0), abs=0.01)
    stack.run(3.0)                                             # no new sticks for 1.5 s
    assert tuple(sitl.sim.cmd) == (0.0, 0.0)
    assert ap.manual_input(math.inf, 0.0)[0] is False


def test_zigzag_test_manoeuvre_then_hold(vehicle):
    stack, sitl = vehicle
    ap = stack.autopilot
    stack.params.set("TEST_TYPE", 1)
    stack.params.set("TEST_DURATION", 21.0)
    stack.run(1.0)
    assert ap.arm()[0] and ap.set_mode(ModeNumber.TEST)[0]
    t0 = ap.status.t_s
    commands = []
    peak_r = [0.0]
    stack.add_task(50, lambda: commands.append((stack.hal.clock.now() - t0, *sitl.sim.cmd)), "rec")
    stack.add_task(50, lambda: peak_r.append(max(peak_r.pop(), abs(sitl.truth.r_rad_s))), "r")
    stack.run(t0 + 25.0)
    by_phase = {}
    for t, port, stbd in commands:
        if 0.1 < t < 20.9 and (t % 7.0) > 0.1:
            by_phase.setdefault(int(t // 7.0), set()).add((port, stbd))
    assert by_phase == {0: {(1.0, 0.0)}, 1: {(0.0, 1.0)}, 2: {(1.0, 0.0)}}
    assert ap.mode == ModeNumber.HOLD and tuple(sitl.sim.cmd) == (0.0, 0.0)
    assert any("test finished" in e.detail for e in ap.events)
    assert 8.0 < math.degrees(peak_r[0]) < 20.0          # paper: 13 deg/s peak (Fig. 14)


def test_unknown_mode_refused(vehicle):
    stack, _ = vehicle
    assert stack.autopilot.set_mode(3) == (False, "unknown mode 3")


def test_control_log_rows_and_events(tmp_path):
    from autopilot.config import AutopilotConfig, LogConfig
    from autopilot.logs import log_files, read_log

    stack, sitl = build_sitl_stack(AutopilotConfig(log=LogConfig(dir=str(tmp_path))))
    ap = stack.autopilot
    stack.run(1.0)
    ap.arm()
    ap.set_mode(ModeNumber.GUIDED)
    stack.run(3.0)
    s = sitl.truth                                          # the plant's state at the last row
    stack.close()
    data = read_log(log_files(str(tmp_path)))
    true_fields = ("true_north_m", "true_east_m", "true_psi_rad", "true_u_m_s", "true_v_m_s", "true_r_rad_s")
    assert tuple(data.column(name)[-1] for name in true_fields) == \
        (s.north_m, s.east_m, s.psi_rad, s.u_m_s, s.v_m_s, s.r_rad_s) != (0.0,) * 6
    assert len(data.rows) == 151
    assert data.column("t_s")[-1] == pytest.approx(3.0)
    assert data.column("mode")[-1] == float(ModeNumber.GUIDED)
    true_u, est_u = data.column("true_u_m_s")[-1], data.column("est_u_m_s")[-1]
    assert math.isfinite(true_u) and abs(true_u - est_u) < 0.3
    assert [e.kind for e in data.events].count("arming") == 2     # armed, disarmed on close
    assert any(name.startswith("diag_") for name in data.fields)


def test_parameters_persist_through_the_stack(tmp_path):
    from autopilot.config import AutopilotConfig, LogConfig, ParamsConfig
    from autopilot.parameters import default_registry

    path = tmp_path / "vehicle.parm"
    config = AutopilotConfig(log=LogConfig(enabled=False), params=ParamsConfig(file=str(path)))
    stack, _ = build_sitl_stack(config)
    stack.params.set("CRUISE_SPEED", 1.7)
    stack.run(1.5)                                            # maintenance task saves it
    stack.close()
    saved = default_registry()
    saved.load_parm(path, keep_unknown=True)          # the controller gains are not in it
    assert saved.get("CRUISE_SPEED") == 1.7
    again, _ = build_sitl_stack(config)
    assert again.params.get("CRUISE_SPEED") == 1.7
    again.close()
