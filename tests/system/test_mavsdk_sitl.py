"""MAVSDK (the native 4.x binding, no server process) against a running usv-sitl over UDP."""
import time

import pytest

from sitl_process import free_udp_port, mavsdk_system, running_sitl, until

mavsdk = pytest.importorskip("mavsdk")
from mavsdk.plugins.action.action import Action, ActionResult  # noqa: E402
from mavsdk.plugins.param.param import Param, ParamResult  # noqa: E402
from mavsdk.plugins.telemetry.telemetry import FlightMode, Telemetry  # noqa: E402

pytestmark = pytest.mark.system
SITL_START = (26.058506, -80.114010)    # the simulator's start position, heading north


@pytest.mark.timeout(120)
def test_mavsdk_reads_state_gets_sets_params_arms_and_disarms():
    port = free_udp_port()
    with running_sitl(f"udpout:127.0.0.1:{port}", speedup=4.0), mavsdk_system(port) as system:
        telemetry, action, param = Telemetry(system), Action(system), Param(system)
        assert until(lambda: abs(telemetry.position().latitude_deg) > 1.0)   # not NaN, not 0
        position = telemetry.position()
        assert position.latitude_deg == pytest.approx(SITL_START[0], abs=5e-5)
        assert position.longitude_deg == pytest.approx(SITL_START[1], abs=5e-5)
        heading = telemetry.heading().heading_deg
        assert min(heading, 360.0 - heading) < 3.0
        assert telemetry.flight_mode() == FlightMode.HOLD
        assert not telemetry.armed()
        assert param.get_param_float("CRUISE_SPEED") == pytest.approx(1.0)
        assert param.set_param_float("CRUISE_SPEED", 1.3) == ParamResult.SUCCESS
        assert param.get_param_float("CRUISE_SPEED") == pytest.approx(1.3)
        time.sleep(2.0)                      # 8 s simulated: the EKF converges
        assert action.arm() == ActionResult.SUCCESS
        assert until(telemetry.armed)
        assert action.disarm() == ActionResult.SUCCESS
        assert until(lambda: not telemetry.armed())
