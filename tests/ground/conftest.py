"""A real Autopilot (null hardware, test clock) behind a MavlinkLink, and a ground station
on a real UDP socket on 127.0.0.1 speaking to it."""
from __future__ import annotations

import dataclasses
import select
import time

import pytest

from autopilot.config import AutopilotConfig
from autopilot.core import Autopilot
from ground.dialect import GCS_COMPONENT_ID, GCS_SYSTEM_ID, mavlink2 as mav
from ground.link import LinkOptions, MavlinkLink
from ground.transport import Channel, parse_endpoint
from hal import null
from hal.interfaces import Clock, HalBundle
from hal.sitl import SitlHal
from sim.simulator import Simulator
from vessel import load_vehicle

WAIT_S = 10.0    # bound of every wait (wall time, loopback): reached only when a test fails


class StepClock(Clock):
    """Simulated time that moves only when the test says so."""

    def __init__(self) -> None:
        self.t_s = 0.0

    def now(self) -> float:
        return self.t_s

    def sleep_until(self, t_s: float) -> None:
        self.t_s = max(self.t_s, t_s)


def null_hal() -> HalBundle:
    return HalBundle(StepClock(), null.NullImuGps(), null.NullCompass(), null.NullMotorOutput(),
                     null.NullRcInput())


class Rig:
    """``sitl=False``: null sensors (no estimate); ``sitl=True``: the lockstep SITL HAL."""

    def __init__(self, options: LinkOptions | None = None, sitl: bool = False,
                 secure: bool = False):
        self.sitl = SitlHal(Simulator(load_vehicle()), seed=0) if sitl else None
        hal = self.sitl.bundle if sitl else null_hal()
        self.clock = hal.clock
        self.autopilot = Autopilot(AutopilotConfig(), hal)
        self.gcs = Channel(parse_endpoint("udpin:127.0.0.1:0"), GCS_SYSTEM_ID, GCS_COMPONENT_ID)
        self.sent = 0                     # datagrams the GCS sent to the vehicle
        write = self.gcs.transport.write

        def counted_write(data: bytes) -> bool:
            self.sent += 1
            return write(data)
        self.gcs.transport.write = counted_write
        endpoint = f"udpout:127.0.0.1:{self.gcs.transport.local_port}"
        options = options or LinkOptions()
        if secure:
            options = dataclasses.replace(options, secure_endpoints=(endpoint,))
        self.link = MavlinkLink(self.autopilot, [endpoint], clock=self.clock,
                                params=self.autopilot.params, options=options)
        self.received: list = []          # everything the GCS got
        self._inbox: list = []            # not yet taken by wait_for
        self.wait_for("HEARTBEAT")        # the GCS learns the vehicle's address

    def advance(self, dt_s: float) -> None:
        self.clock.sleep_until(self.clock.now() + dt_s)

    def step(self, dt_s: float = 0.02) -> None:
        self.advance(dt_s)
        self.autopilot.tick()
        self.link.update()

    def run(self, duration_s: float, dt_s: float = 0.02) -> None:
        for _ in range(int(round(duration_s / dt_s))):
            self.step(dt_s)
            self.poll()

    def poll(self) -> list:
        select.select([self.gcs.transport._sock], [], [], 0.002)
        new = self.gcs.receive()
        self.received.extend(new)
        self._inbox.extend(new)
        return new

    def drain(self) -> None:
        """Read and forget everything the GCS has received so far (old telemetry)."""
        while self.poll():
            pass
        self._inbox.clear()

    def wait_for(self, kind: str | tuple[str, ...], pred=lambda m: True, advance_s: float = 0.0):
        """Pump the link until the GCS receives ``kind`` (one of) matching ``pred``, or fail."""
        kinds = (kind,) if isinstance(kind, str) else kind
        deadline = time.monotonic() + WAIT_S
        while time.monotonic() < deadline:
            for msg in self._inbox:
                if msg.get_type() in kinds and pred(msg):
                    self._inbox.remove(msg)
                    return msg
            if advance_s:
                self.step(advance_s)
            else:
                self.link.update()
            self.poll()
        raise AssertionError(f"no {kind} within {WAIT_S} s")

    def quiet(self, kind: str, rounds: int = 3) -> list:
        """Pump without advancing time until the vehicle has read every datagram the GCS
        sent (it answers within that update), then ``rounds`` more; every ``kind`` message
        that came back.  A condition, not a time: "nothing came back" means nothing."""
        got = []
        vehicle = self.link.channels[0]
        deadline = time.monotonic() + WAIT_S
        while vehicle.datagrams_in < self.sent:
            if time.monotonic() > deadline:
                raise AssertionError(f"the vehicle read {vehicle.datagrams_in} of {self.sent} "
                                     f"datagrams within {WAIT_S} s")
            self.link.update()
            got += [m for m in self.poll() if m.get_type() == kind]
        for _ in range(rounds):
            self.link.update()
            got += [m for m in self.poll() if m.get_type() == kind]
        return got

    def send(self, msg) -> None:
        self.gcs.send(msg)

    def command(self, command: int, *params: float, kind: str = "long"):
        """Send one command and return its COMMAND_ACK."""
        p = list(params) + [0.0] * (7 - len(params))
        if kind == "long":
            self.send(mav.MAVLink_command_long_message(1, 1, command, 0, *p))
        else:
            self.send(mav.MAVLink_command_int_message(1, 1, mav.MAV_FRAME_GLOBAL, command, 0, 0,
                                                      *p[:4], int(p[4]), int(p[5]), p[6]))
        return self.wait_for("COMMAND_ACK", lambda m: m.command == command)

    def close(self) -> None:
        self.link.close()
        self.gcs.close()
        if self.sitl is not None:
            self.sitl.close()


@pytest.fixture
def rig():
    r = Rig()
    yield r
    r.close()


@pytest.fixture
def sitl_rig():
    """A rig on the SITL HAL, run until the EKF is healthy (AUTO / GUIDED allowed)."""
    r = Rig(sitl=True)
    for _ in range(1000):
        r.step(0.02)
        est = r.autopilot.status.estimate
        if est is not None and est.healthy:
            break
    else:
        raise AssertionError("EKF not healthy after 20 s of SITL")
    yield r
    r.close()
