"""usv-gcs flies a mission on a running usv-sitl: mission load / start / status / download,
fence load and enable, rtl, loiter and goto."""
import re
import subprocess
import sys

import pytest

from missions import offset, square_mission_and_fence
from sitl_process import free_udp_port, running_sitl

pytestmark = pytest.mark.system


def gcs(port: int, commands: str, timeout_s: float = 90) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "ground.gcs", "--connect",
                           f"udpin:127.0.0.1:{port}", "--timeout", "20", "--cmd", commands],
                          capture_output=True, text=True, timeout=timeout_s)


@pytest.mark.timeout(240)
def test_usv_gcs_mission_fence_rtl_loiter_and_goto(tmp_path):
    port = free_udp_port()
    mission, count, fence = square_mission_and_fence(tmp_path)
    saved = tmp_path / "back.plan"
    with running_sitl(f"udpout:127.0.0.1:{port}", speedup=8.0):
        first = gcs(port, f"mission load {mission}; fence load {fence}; fence enable; "
                          f"mission download {saved}; wait 3; arm; mission start; status")
        assert first.returncode == 0, first.stdout + first.stderr
        assert f"mission: {count} items from {mission} accepted" in first.stdout
        assert "fence: 5 items" in first.stdout
        assert re.search(r"^AUTO\s+ARMED", first.stdout, re.M)
        assert saved.exists() and '"plannedHomePosition"' in saved.read_text()
        # one session: MISSION_ITEM_REACHED goes out once per item, so a ground station sees
        # the last one only if it is listening when the boat gets there
        early = gcs(port, "mission wait 0.5")
        assert early.returncode == 1 and "mission wait: not complete after 0.5 s" in early.stderr
        status = gcs(port, "mission wait 120", timeout_s=150)
        assert status.returncode == 0, status.stdout + status.stderr
        done = re.search(r"mission: item \d+ of (\d+), (\w+), last reached (\w+)", status.stdout)
        assert done and done.groups() == (str(count - 1), "COMPLETE", str(count - 1)), \
            status.stdout
        modes = gcs(port, "rtl; status; loiter; status")
        assert modes.returncode == 0, modes.stderr
        assert re.search(r"^RTL\s", modes.stdout, re.M) and re.search(r"^LOITER\s", modes.stdout,
                                                                        re.M)
        lat, lon = offset(30, -30)
        goto = gcs(port, f"goto {lat:.7f} {lon:.7f}; status; goto 95 0")
        assert goto.returncode == 1                  # the second goto is refused ...
        assert re.search(r"^GUIDED\s", goto.stdout, re.M)
        assert "DO_REPOSITION" in goto.stderr        # ... with the command named
        assert re.search(r"^vehicle: DO_REPOSITION: latitude 95\.0 invalid", goto.stdout, re.M)
        bad = gcs(port, f"mission load {tmp_path / 'absent.waypoints'}")
        assert bad.returncode == 1 and "cannot read" in bad.stderr
