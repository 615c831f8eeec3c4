"""usv-gcs starts an identification manoeuvre on a running usv-sitl (usv-sysid's procedure)."""
import re
import subprocess
import sys

import pytest

from sitl_process import free_udp_port, running_sitl

pytestmark = pytest.mark.system


@pytest.mark.timeout(150)
def test_usv_gcs_test_sets_the_manoeuvre_streams_the_fit_telemetry_and_selects_test():
    port = free_udp_port()
    script = ("wait 3; arm; test turn 0.4 20 port; wait 1; status; "
              "param get TEST_TYPE; param get TEST_THR; param get TEST_DURATION; param get TEST_TURN_DIR")
    with running_sitl(f"udpout:127.0.0.1:{port}", speedup=8.0):
        run = subprocess.run([sys.executable, "-m", "ground.gcs", "--connect", f"udpin:127.0.0.1:{port}",
                              "--timeout", "20", "--cmd", script], capture_output=True, text=True, timeout=90)
        assert run.returncode == 0, run.stderr
        bad = subprocess.run([sys.executable, "-m", "ground.gcs", "--connect", f"udpin:127.0.0.1:{port}",
                              "--timeout", "20", "--cmd", "test spin 0.5; test accel 1.5"],
                             capture_output=True, text=True, timeout=60)
    assert re.search(r"^TEST\s+ARMED", run.stdout, re.M), run.stdout
    for line in ("TEST_TYPE = 3", "TEST_THR = 0.4", "TEST_DURATION = 20", "TEST_TURN_DIR = -1"):
        assert line in run.stdout
    assert "vehicle: test: turn: starboard jet 0.400 for 20 s" in run.stdout
    assert bad.returncode == 1
    assert "test 'spin': choose one of accel, coast, zigzag, turn" in bad.stderr
    assert "TEST_THR: refused" in bad.stderr
