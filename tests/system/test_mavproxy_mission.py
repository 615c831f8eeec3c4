"""MAVProxy, unmodified, flies a mission on a running usv-sitl: wp load, fence load and enable,
mode AUTO to "Mission Complete", then mode RTL and mode LOITER."""
import pytest

from missions import square_mission_and_fence
from sitl_process import free_udp_port, running_sitl

pexpect = pytest.importorskip("pexpect")
pytestmark = pytest.mark.system


@pytest.mark.timeout(180)
def test_mavproxy_loads_a_mission_and_fence_flies_auto_then_rtl_and_loiter(tmp_path):
    port = free_udp_port()
    mission, count, fence = square_mission_and_fence(tmp_path)
    with running_sitl(f"udpout:127.0.0.1:{port}", speedup=8.0):
        mp = pexpect.spawn(
            f"mavproxy.py --master=udpin:127.0.0.1:{port} --state-basedir={tmp_path} "
            "--default-modules=param,mode,arm,cmdlong,wp,fence", encoding="utf-8", timeout=30,
            cwd=str(tmp_path))
        log = []
        mp.logfile_read = _Collector(log)
        try:
            mp.expect("Detected vehicle 1:1")
            mp.sendline(f"wp load {mission}")
            mp.expect(f"Loaded {count} waypoints")
            mp.expect("Got MISSION_ACK: TYPE_MISSION: ACCEPTED")
            mp.sendline(f"fence load {fence}")
            mp.expect("Got MISSION_ACK: TYPE_FENCE: ACCEPTED")
            mp.sendline("fence enable")
            mp.expect("fence enabled")
            mp.sendline("arm throttle")
            mp.expect("ARMED", timeout=60)       # once the EKF has converged
            mp.sendline("mode AUTO")
            mp.expect(r"AUTO> ")
            mp.expect("Mission Complete", timeout=120)
            mp.sendline("mode RTL")
            mp.expect(r"RTL> ")
            mp.sendline("mode LOITER")
            mp.expect(r"LOITER> ")
            mp.sendline("wp list")
            mp.expect("Saved waypoints to")
        finally:
            mp.sendline("exit")
            mp.close(force=True)
    text = "".join(log)
    assert "fence present" in text               # SYS_STATUS geofence bits true to the fence ...
    assert "fence breach" not in text            # ... and healthy: MAVProxy says so otherwise
    for seq in range(1, count):
        assert f"waypoint {seq}" in text          # MAVProxy announces each MISSION_CURRENT


class _Collector:
    """pexpect's logfile: keeps everything MAVProxy printed."""

    def __init__(self, sink: list):
        self.sink = sink

    def write(self, text: str) -> None:
        self.sink.append(text)

    def flush(self) -> None:
        pass
