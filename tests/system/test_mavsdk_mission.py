"""MAVSDK (native 4.x binding): MissionRaw upload of a 5-waypoint mission, start, progress
advancing, and the Mission plugin's is_mission_finished, against a running usv-sitl."""
import pytest

from missions import SITL_START, offset
from sitl_process import free_udp_port, mavsdk_system, running_sitl, until

mavsdk = pytest.importorskip("mavsdk")
from mavsdk.plugins.action.action import Action, ActionError  # noqa: E402
from mavsdk.plugins.mission.mission import Mission  # noqa: E402
from mavsdk.plugins.mission_raw.mission_raw import (MissionItem, MissionRaw,  # noqa: E402
                                                    MissionRawResult)
from mavsdk.plugins.param.param import Param  # noqa: E402
from mavsdk.plugins.telemetry.telemetry import Telemetry  # noqa: E402

pytestmark = pytest.mark.system
FRAME_REL_ALT_INT, NAV_WAYPOINT = 6, 16
LEGS = ((20, 0), (20, 20), (40, 20), (40, 0), (20, -10))     # metres north, east of home


def armed(action) -> bool:
    """One arming attempt (refused until the EKF has converged)."""
    try:
        action.arm()
        return True
    except ActionError:
        return False


def raw_item(seq, lat, lon):
    return MissionItem(seq, FRAME_REL_ALT_INT, NAV_WAYPOINT, int(seq == 0), 1, 0.0, 0.0, 0.0,
                       0.0, int(round(lat * 1e7)), int(round(lon * 1e7)), 0.0, 0)


@pytest.mark.timeout(180)
def test_mavsdk_mission_raw_upload_start_progress_and_finished():
    port = free_udp_port()
    with running_sitl(f"udpout:127.0.0.1:{port}", speedup=8.0), mavsdk_system(port) as system:
        raw, mission = MissionRaw(system), Mission(system)
        action, telemetry, param = Action(system), Telemetry(system), Param(system)
        assert until(lambda: abs(telemetry.position().latitude_deg) > 1.0, 20.0)
        param.set_param_float("CRUISE_SPEED", 1.5)
        items = [raw_item(0, *SITL_START)] + [raw_item(i, *offset(n, e))
                                              for i, (n, e) in enumerate(LEGS, 1)]
        assert raw.upload_mission(items) == MissionRawResult.SUCCESS
        downloaded = raw.download_mission()
        assert [(i.x, i.y) for i in downloaded] == [(i.x, i.y) for i in items]
        mission.download_mission()          # the Mission plugin learns the items
        assert not mission.is_mission_finished()
        assert until(lambda: armed(action), 30.0)
        assert raw.start_mission() == MissionRawResult.SUCCESS
        seen = []

        def progressed():
            progress = raw.mission_progress()
            if not seen or seen[-1] != progress.current:
                seen.append(progress.current)
            return mission.is_mission_finished()

        assert until(progressed, 120.0), seen
        assert raw.mission_progress().total == 6
        assert seen == sorted(seen) and seen[-1] == 6 and len(set(seen)) >= 4
