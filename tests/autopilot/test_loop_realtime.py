"""The real-time side of the loop: systemd notifications and the vehicle's stall guard."""
import socket
import time

import pytest

from apps.sitl_main import build_sitl_stack
from apps.stack import GuardedMotorOutput, StallGuard
from hal.interfaces import MotorCommand
from hal.null import NullMotorOutput


@pytest.fixture
def notify_socket(tmp_path, monkeypatch):
    path = str(tmp_path / "notify")
    sock = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
    sock.bind(path)
    sock.settimeout(0)
    monkeypatch.setenv("NOTIFY_SOCKET", path)
    yield sock
    sock.close()


def received(sock):
    messages = []
    while True:
        try:
            messages.append(sock.recv(4096).decode())
        except BlockingIOError:
            return messages


def test_ready_and_watchdog_notifications_from_the_loop(notify_socket):
    stack, _ = build_sitl_stack()
    messages = []
    stack.add_task(stack.loop.rate_hz, lambda: messages.extend(received(notify_socket)),
                   "systemd-side")        # read every tick: at most 3 datagrams queued
    stack.run(2.0)
    stack.close()
    messages.extend(received(notify_socket))
    assert stack.notifier.dropped == 0
    assert messages[0] == "READY=1"
    assert messages.count("WATCHDOG=1") == 9          # 4 Hz over 2 s of loop time, t = 0 .. 2
    assert messages[-1] == "STOPPING=1"


def test_a_full_notify_socket_never_blocks_the_loop(notify_socket):
    """Nobody reads the socket: its queue fills up (after net.unix.max_dgram_qlen datagrams,
    10 to 512 by host), the loop keeps every tick."""
    stack, _ = build_sitl_stack()
    t_s = 0.0
    while stack.notifier.dropped == 0 and t_s < 1000.0:   # 4000 notifications at most
        t_s += 10.0
        stack.run(t_s)
    stack.close()
    assert stack.notifier.dropped > 0
    assert stack.loop.stats.ticks == round(50 * t_s) + 1


def test_no_notifications_without_notify_socket(monkeypatch):
    monkeypatch.delenv("NOTIFY_SOCKET", raising=False)
    stack, _ = build_sitl_stack()
    assert not stack.notifier.active
    assert "systemd" not in [task.name for task in stack.loop.tasks]
    stack.close()


class GuardClock:
    """The guard's view of time, moved by the test: the guard thread's polling (wall clock)
    decides only when it looks, not what it sees."""

    def __init__(self) -> None:
        self.t_s = 100.0

    def now(self) -> float:
        return self.t_s


def until(predicate, timeout_s: float = 10.0) -> bool:
    deadline = time.monotonic() + timeout_s
    while not predicate() and time.monotonic() < deadline:
        time.sleep(0.01)
    return predicate()


def test_stall_guard_turns_motors_off_when_the_loop_stops():
    motors = GuardedMotorOutput(NullMotorOutput())
    clock = GuardClock()
    last_tick = {"t": clock.now()}
    guard = StallGuard(motors, lambda: last_tick["t"], clock.now, timeout_s=0.1)
    guard.start()
    try:
        motors.write(MotorCommand(0.7, 0.7), True)
        for _ in range(10):                      # a live loop: each tick within the timeout
            clock.t_s += 0.02
            last_tick["t"] = clock.t_s
            time.sleep(0.03)                     # the guard looks in between (every 25 ms)
        assert guard.trips == 0 and motors.inner.last_armed
        clock.t_s += 0.2                         # the loop stops ticking
        assert until(lambda: guard.trips == 1)
    finally:
        guard.stop()
    assert guard.trips == 1
    assert motors.inner.last_armed is False and motors.inner.last_command == MotorCommand(0, 0)
