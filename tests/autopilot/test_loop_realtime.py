"""The real-time side of the loop: systemd notifications and the vehicle's stall guard."""
import socket
import time

import pytest

from apps.sitl_main import build_sitl_stack
from apps.stack import GuardedMotorOutput, StallGuard
from hal.interfaces import MotorCommand
from hal.null import NullMotorOutput
from hal.realtime import MonotonicClock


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
    stack.add_task(10, lambda: messages.extend(received(notify_socket)), "systemd-side")
    stack.run(2.0)
    stack.close()
    messages.extend(received(notify_socket))
    assert messages[0] == "READY=1"
    assert messages.count("WATCHDOG=1") == 9          # 4 Hz over 2 s of loop time, t = 0 .. 2
    assert messages[-1] == "STOPPING=1" and stack.notifier.dropped == 0


def test_a_full_notify_socket_never_blocks_the_loop(notify_socket):
    stack, _ = build_sitl_stack()      # nobody reads the socket: its queue fills up
    stack.run(10.0)
    stack.close()
    assert stack.loop.stats.ticks == 501
    assert stack.notifier.dropped > 0


def test_no_notifications_without_notify_socket(monkeypatch):
    monkeypatch.delenv("NOTIFY_SOCKET", raising=False)
    stack, _ = build_sitl_stack()
    assert not stack.notifier.active
    assert "systemd" not in [task.name for task in stack.loop.tasks]
    stack.close()


def test_stall_guard_turns_motors_off_when_the_loop_stops():
    motors = GuardedMotorOutput(NullMotorOutput())
    clock = MonotonicClock()
    last_tick = {"t": clock.now()}
    guard = StallGuard(motors, lambda: last_tick["t"], clock.now, timeout_s=0.1)
    guard.start()
    try:
        motors.write(MotorCommand(0.7, 0.7), True)
        for _ in range(10):                      # a live loop: ticks keep coming
            last_tick["t"] = clock.now()
            time.sleep(0.02)
        assert guard.trips == 0 and motors.inner.last_armed
        deadline = clock.now() + 2.0             # the loop stops ticking
        while guard.trips == 0 and clock.now() < deadline:
            time.sleep(0.01)
    finally:
        guard.stop()
    assert guard.trips == 1
    assert motors.inner.last_armed is False and motors.inner.last_command == MotorCommand(0, 0)
