"""Start ``usv-sitl`` as a real process on free UDP ports; always stopped afterwards."""
from __future__ import annotations

import contextlib
import socket
import subprocess
import sys
import time


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


@contextlib.contextmanager
def running_sitl(*endpoints: str, speedup: float = 1.0, duration_s: float = 600.0):
    """usv-sitl (calm water) sending MAVLink to ``endpoints``; killed on exit."""
    cmd = [sys.executable, "-m", "apps.sitl_main", "--calm", "--status-every", "0",
           "--speedup", str(speedup), "--duration", str(duration_s)]
    for endpoint in endpoints:
        cmd += ["--mavlink", endpoint]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        yield proc
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(timeout=10)


def until(predicate, timeout_s: float = 10.0, poll_s: float = 0.1) -> bool:
    """Wait (wall time) until ``predicate()`` is true; False after ``timeout_s``."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(poll_s)
    return False


@contextlib.contextmanager
def mavsdk_system(port: int, timeout_s: float = 20.0):
    """MAVSDK (the native 4.x binding) as a ground station on udpin ``port``: its first
    autopilot's System; the library is destroyed on exit."""
    import mavsdk
    sdk = mavsdk.Mavsdk(mavsdk.Configuration.create_with_component_type(
        mavsdk.ComponentType.GROUND_STATION))
    try:
        sdk.add_any_connection(f"udpin://127.0.0.1:{port}")
        system = sdk.first_autopilot(timeout_s)
        assert system is not None, f"no autopilot on udp {port} within {timeout_s} s"
        yield system
    finally:
        sdk.destroy()
