"""The programs as processes: usv-sitl, usv-autopilot (bad configs exit 2), usv-log, the unit file."""
import os
import re
import shutil
import signal
import subprocess
import sys

import pytest

from sitl_process import free_udp_port

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
EXAMPLE = os.path.join(ROOT, "config", "usv-autopilot.toml")
UNIT = os.path.join(ROOT, "deploy", "usv-autopilot.service")

pytestmark = pytest.mark.system


def program(name, module):
    exe = shutil.which(name)
    return [exe] if exe else [sys.executable, "-m", module]


def run(cmd, **kwargs):
    return subprocess.run(cmd, capture_output=True, text=True, timeout=120, cwd=ROOT, **kwargs)


def test_usv_sitl_fast_flies_guided_and_writes_a_log(tmp_path):
    result = run(program("usv-sitl", "apps.sitl_main") + [
        "--fast", "--duration", "30", "--arm", "--mode", "guided", "--speed", "1.0",
        "--heading", "90", "--status-every", "10", "--log-dir", str(tmp_path), "--no-mavlink"])
    assert result.returncode == 0, result.stderr
    lines = result.stdout.splitlines()
    assert any(" GUIDED " in line and "ARMED" in line for line in lines)
    summary = next(line for line in lines if line.startswith("usv-sitl: 30.0 s simulated"))
    assert "1501 ticks" in summary and "0 overruns" in summary
    log = run(program("usv-log", "apps.log_main") + ["summary", str(tmp_path)])
    assert log.returncode == 0 and "GUIDED" in log.stdout and "1501 rows" in log.stdout
    png = tmp_path / "log.png"
    plot = run(program("usv-log", "apps.log_main") + ["plot", str(tmp_path), "--out", str(png)])
    assert plot.returncode == 0 and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize("stop", [signal.SIGINT, signal.SIGTERM])
def test_usv_sitl_runs_in_real_time_by_default(stop):
    # no option but the link's endpoint (never the default ports a ground station listens on);
    # Ctrl-C or a SIGTERM (systemd's stop) ends it cleanly at a tick, whatever code it is in
    proc = subprocess.Popen(program("usv-sitl", "apps.sitl_main") + [
        "--mavlink", f"udpout:127.0.0.1:{free_udp_port()}"], stdout=subprocess.PIPE,
        stderr=subprocess.PIPE, text=True, cwd=ROOT)
    try:
        first = proc.stdout.readline()             # the status line of the first tick
        assert first.startswith("t=") and "HOLD" in first and "disarmed" in first
        second = proc.stdout.readline()            # the next one, 5 s of simulated time later
        second_t_s = float(re.match(r"t=\s*([\d.]+)s", second).group(1))
        assert second_t_s >= 5.0, second
        assert proc.poll() is None
        proc.send_signal(stop)
        out, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, err
    simulated = float(re.search(r"usv-sitl: ([\d.]+) s simulated in ([\d.]+) s wall", out).group(1))
    wall = float(re.search(r"simulated in ([\d.]+) s wall", out).group(1))
    assert second_t_s <= simulated <= wall + 0.05  # paced: never ahead of the wall (rounding)


@pytest.mark.parametrize("text,fragment", [
    ("[loop]\nrate_hz = 400\n", "[loop].rate_hz: 400 outside 1..200"),
    ("[failsafe]\ntimeout = 2\n", "[failsafe].timeout: unknown key"),
    ("[loop\nrate_hz = 50\n", ":1: TOML syntax error"),
    ('sensors = "sitl"\n', 'use usv-sitl'),
    ("[params]\nvalues = { FS_TIMEOUT = 99 }\n", "parameter FS_TIMEOUT: 99 outside 0..30"),
    ("[control]\ncontroller = \"lqr\"\n", "[control].controller: unknown 'lqr'"),
])
def test_usv_autopilot_bad_config_exits_2_with_one_line(tmp_path, text, fragment):
    path = tmp_path / "bad.toml"
    body = open(EXAMPLE).read() if text.startswith("[params]") or text.startswith("[control]") else ""
    body = re.sub(r'"udpout:127\.0\.0\.1:\d+"', f'"udpout:127.0.0.1:{free_udp_port()}"', body)
    if body:   # a complete vehicle file with one bad field appended in its own section
        body = re.sub(r"\n\[params\][^\[]*", "\n", body) if text.startswith("[params]") else body
        body = re.sub(r"\n\[control\][^\[]*", "\n", body) if text.startswith("[control]") else body
    path.write_text(body + text)
    result = run(program("usv-autopilot", "apps.autopilot_main") + ["--config", str(path)])
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and fragment in lines[0] and str(path) in lines[0]


def test_usv_autopilot_check_accepts_the_example_and_missing_devices_exit_1(tmp_path):
    text = open(EXAMPLE).read().replace("/var/log/usv-autopilot", str(tmp_path / "log"))
    text = text.replace("/var/lib/usv-autopilot", str(tmp_path / "lib"))
    text = re.sub(r'"udpout:127\.0\.0\.1:\d+"', f'"udpout:127.0.0.1:{free_udp_port()}"', text)
    path = tmp_path / "c.toml"
    path.write_text(text)
    check = run(program("usv-autopilot", "apps.autopilot_main") + ["--config", str(path), "--check"])
    assert check.returncode == 0 and check.stdout.strip().endswith("OK"), check.stderr
    path.write_text(text.replace("/dev/ttyUSB0", str(tmp_path / "no-such-port")))
    result = run(program("usv-autopilot", "apps.autopilot_main") + ["--config", str(path)])
    assert result.returncode == 1 and "cannot start the hardware" in result.stderr


def test_usv_log_rejects_non_logs(tmp_path):
    bogus = tmp_path / "x.usvlog"
    bogus.write_text("not a log")
    result = run(program("usv-log", "apps.log_main") + ["summary", str(bogus)])
    assert result.returncode == 2 and "bad magic" in result.stderr


@pytest.mark.skipif(shutil.which("systemd-analyze") is None, reason="systemd-analyze not installed")
def test_unit_file_passes_systemd_analyze_verify(tmp_path):
    exe = shutil.which("usv-autopilot") or shutil.which("true")
    unit = tmp_path / "usv-autopilot.service"
    text = open(UNIT).read()
    assert "Type=notify" in text and "WatchdogSec=" in text and "Restart=on-failure" in text
    assert "CPUSchedulingPolicy=fifo" in text
    unit.write_text(text.replace("/usr/local/bin/usv-autopilot", exe))
    result = run(["systemd-analyze", "verify", str(unit)])
    assert result.returncode == 0, result.stderr
    assert result.stderr.strip() == "", result.stderr


def test_usv_sitl_flies_a_mission_file_in_auto_and_refuses_a_bad_one(tmp_path):
    from tests.system.missions import write_mission
    path = tmp_path / "two.waypoints"
    write_mission(path, [(25.0, 0.0), (25.0, 10.0)])
    result = run(program("usv-sitl", "apps.sitl_main") + [
        "--fast", "--duration", "70", "--mission", str(path), "--arm", "--mode", "auto",
        "--status-every", "0", "--no-mavlink"])
    assert result.returncode == 0, result.stderr
    assert result.stderr == ""                      # AUTO accepted: the mission was stored
    events = result.stdout
    assert "reached item 1" in events and "reached item 2" in events and "Mission Complete" in events
    bad = tmp_path / "bad.waypoints"
    bad.write_text("QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\tnan\t-80.0\t0\t1\n")
    result = run(program("usv-sitl", "apps.sitl_main") + ["--fast", "--duration", "1", "--mission",
                                                          str(bad), "--no-mavlink"])
    assert result.returncode == 2 and result.stdout == ""
    assert result.stderr.count("\n") == 1 and "bad.waypoints:2" in result.stderr and "nan" in result.stderr
