"""usv-gcs in script mode flies a running usv-sitl: modes, speed and heading setpoints."""
import re
import subprocess
import sys

import pytest

from sitl_process import free_udp_port, running_sitl

pytestmark = pytest.mark.system


def gcs(port: int, commands: str, timeout_s: float) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "ground.gcs", "--connect",
                           f"udpin:127.0.0.1:{port}", "--timeout", "20", "--cmd", commands],
                          capture_output=True, text=True, timeout=timeout_s)


@pytest.mark.timeout(150)
def test_usv_gcs_switches_modes_and_the_boat_turns_to_the_heading():
    port = free_udp_port()
    with running_sitl(f"udpout:127.0.0.1:{port}", speedup=8.0):
        # 3 s wall = 24 s simulated for the EKF to converge before arming
        first = gcs(port, "wait 3; mode MANUAL; status; arm; mode GUIDED; speed 1.0; heading 150",
                    timeout_s=60)
        assert first.returncode == 0, first.stderr
        assert re.search(r"^MANUAL", first.stdout, re.M)
        # 12 s wall ~ 96 s simulated: the slow heading loop (time constant ~9 s) settles
        second = gcs(port, "wait 12; status", timeout_s=60)
        assert second.returncode == 0, second.stderr
    line = [ln for ln in second.stdout.splitlines() if ln.startswith("GUIDED")][-1]
    assert "ARMED" in line
    speed, heading = map(float, re.search(r"speed (\S+) m/s heading\s+(\d+) deg", line).groups())
    assert abs(heading - 150.0) <= 5.0, line
    assert abs(speed - 1.0) <= 0.2, line
    assert re.search(r"setpoint 1.00 m/s 150.0 deg", line)
