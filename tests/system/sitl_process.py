"""Start ``usv-sitl`` as a real process on free UDP ports; always stopped afterwards."""
from __future__ import annotations

import contextlib
import socket
import subprocess
import sys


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
