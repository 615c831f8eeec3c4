"""The SITL's external physics (hal.remote_physics.JsonPhysics) against a JSON physics on a real
UDP socket that answers as the test scripts it: lockstep, resends, silence, bad and repeated
replies, the PWM it sends, and the SITL's sensors fed from it."""
from __future__ import annotations

import math
import socket
import threading
import time

import pytest

from hal.maestro import PulseLimits
from hal.remote_physics import JsonPhysics, PhysicsLinkError, parse_physics
from hal.sim_json import encode_state, parse_servo, planar_state
from hal.sitl import SitlHal


class ScriptedPhysics:
    """A UDP JSON physics: for each datagram, ``script(packet, n)`` (n counts datagrams from 0)
    gives the replies to send back (bytes each); every packet is kept in ``received``."""

    def __init__(self, script) -> None:
        self.script = script
        self.received = []
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(0.05)
        self.port = self.sock.getsockname()[1]
        self._stop = False
        self._thread = threading.Thread(target=self._serve, daemon=True)
        self._thread.start()

    def _serve(self) -> None:
        while not self._stop:
            try:
                data, addr = self.sock.recvfrom(1024)
            except socket.timeout:
                continue
            packet = parse_servo(data)
            self.received.append(packet)
            for reply in self.script(packet, len(self.received) - 1):
                self.sock.sendto(reply, addr)

    def close(self) -> None:
        self._stop = True
        self._thread.join(2.0)
        self.sock.close()


@pytest.fixture
def physics_with():
    peers = []

    def make(script):
        peers.append(ScriptedPhysics(script))
        return peers[-1]
    yield make
    for p in peers:
        p.close()


def state_at(t_s: float, north_m: float = 0.0, u_m_s: float = 0.0, psi_rad: float = 0.0) -> bytes:
    return encode_state(planar_state(t_s, north_m, 0.0, psi_rad, u_m_s, 0.0, 0.0, 0.0, 0.0))


def stepping(packet, n):
    """A physics that steps 1/frame_rate per datagram, the boat moving north at 1 m/s."""
    t = (n + 1) / packet.frame_rate_hz
    return [state_at(t, north_m=t, u_m_s=1.0)]


def test_the_spec_is_json_host_port():
    assert parse_physics("json:127.0.0.1:9002") == ("127.0.0.1", 9002)
    for bad, words in (("udp:1.2.3.4:5", "json:HOST:PORT"), ("json:host", "json:HOST:PORT"),
                       ("json:h:port", "'port' is not a number"), ("json:h:70000", "outside 1..65535")):
        with pytest.raises(ValueError, match=words):
            parse_physics(bad)


def test_one_exchange_per_step_time_from_the_physics_timestamps(physics_with):
    peer = physics_with(stepping)
    p = JsonPhysics("127.0.0.1", peer.port, dt_s=0.01)
    assert (p.t_s, p.x[0]) == (0.0, 0.01)              # t = 0 at the first reply (one step in)
    for _ in range(3):
        p.step()
    assert p.t_s == pytest.approx(0.03) and p.x[0] == pytest.approx(0.04) and p.x[3] == 1.0
    assert [pkt.frame_count for pkt in peer.received] == [0, 1, 2, 3]
    assert {pkt.frame_rate_hz for pkt in peer.received} == {100}
    p.close()


def test_commands_go_out_as_the_maestro_pulses_on_servos_1_and_3(physics_with):
    peer = physics_with(stepping)
    p = JsonPhysics("127.0.0.1", peer.port, release=(8, 1900))
    assert peer.received[0].pwm_us[:3] == (1000, 0, 1000)       # off pulses at the start
    p.set_command(1.0, 0.5)
    p.step()
    lim = PulseLimits()
    assert peer.received[-1].pwm_us[:3] == (1900, 0, round(lim.pulse_us(0.5)))
    p.set_command(math.nan, -1.0)                                # NaN and below 0: off
    p.change_payload("lightship")                                # the release opened
    p.step()
    pwm = peer.received[-1].pwm_us
    assert pwm[:3] == (1000, 0, 1000) and pwm[8] == 1900 and set(pwm[9:]) == {0}
    p.close()
    assert peer.received[-1].pwm_us[:3] == (1000, 0, 1000)       # close: jets off


def test_silence_is_answered_by_resending_the_same_frame(physics_with):
    peer = physics_with(lambda packet, n: [] if n in (1, 2) else stepping(packet, n - 2 if n > 2 else n))
    p = JsonPhysics("127.0.0.1", peer.port, resend_s=0.1, timeout_s=5.0)
    p.step()
    assert [pkt.frame_count for pkt in peer.received] == [0, 1, 1, 1]
    assert p.resends == 2 and p.t_s > 0.0
    p.close()


def test_a_physics_that_never_answers_is_a_clear_error_with_the_jets_off(physics_with):
    peer = physics_with(lambda packet, n: [state_at(0.01)] if n == 0 else [])
    p = JsonPhysics("127.0.0.1", peer.port, resend_s=0.1, timeout_s=0.5)
    p.set_command(0.8, 0.8)
    with pytest.raises(PhysicsLinkError, match=r"127\.0\.0\.1:\d+: no usable reply to frame 1 in 0\.5 s"):
        p.step()
    time.sleep(0.1)
    assert peer.received[-1].pwm_us[:3] == (1000, 0, 1000)
    assert len(peer.received) >= 4                               # the frame, resends, the off pulses


def test_nobody_listening_is_a_clear_error():
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]                                 # free once closed
    with pytest.raises(PhysicsLinkError, match="connection refused"):
        JsonPhysics("127.0.0.1", port, resend_s=0.05, timeout_s=0.3)


def test_bad_replies_are_counted_and_skipped(physics_with):
    def script(packet, n):
        good = stepping(packet, n)
        bad = good[0].replace(b'"gyro":[0.0,0.0,0.0]', b'"gyro":[0.0,NaN,0.0]')
        return [bad] + good if n == 1 else good
    peer = physics_with(script)
    p = JsonPhysics("127.0.0.1", peer.port)
    p.step()
    assert p.bad_replies == 1 and "imu.gyro[1]" in p.last_error and p.t_s == pytest.approx(0.01)
    p.close()


def test_a_frame_answered_without_time_passing_is_stepped_again(physics_with):
    times = [0.01, 0.01, 0.01, 0.02]                 # frames 1 and 2: no time passes
    peer = physics_with(lambda packet, n: [state_at(times[min(n, 3)])])
    p = JsonPhysics("127.0.0.1", peer.port)
    p.step()
    assert [pkt.frame_count for pkt in peer.received] == [0, 1, 2, 3]
    assert p.t_s == pytest.approx(0.01)
    p.close()


def test_a_physics_whose_time_never_advances_is_an_error(physics_with):
    peer = physics_with(lambda packet, n: [state_at(5.0)])
    # each exchange must be answered within timeout_s too: 1 s leaves a loaded machine's peer
    # thread time to answer, so that it is the stuck time that runs out, not one reply's wait
    p = JsonPhysics("127.0.0.1", peer.port, timeout_s=1.0)
    with pytest.raises(PhysicsLinkError, match="its time stays at 5.0 s"):
        p.step()


def test_a_restarted_physics_goes_on_from_our_time(physics_with):
    times = [10.0, 10.01, 0.0, 0.01]                 # restarted after the second frame
    peer = physics_with(lambda packet, n: [state_at(times[min(n, 3)])])
    p = JsonPhysics("127.0.0.1", peer.port)
    p.step()
    p.step()                                          # time 0.0: no time passes, then 0.01
    assert p.physics_restarts == 1 and p.t_s == pytest.approx(0.02)
    p.close()


def test_answers_to_resends_left_in_the_queue_are_discarded(physics_with):
    def script(packet, n):                          # answer frame 1 three times
        return stepping(packet, n) * (3 if n == 1 else 1)
    peer = physics_with(script)
    p = JsonPhysics("127.0.0.1", peer.port)
    p.step()
    time.sleep(0.1)
    p.step()
    assert p.stale_replies == 2 and p.t_s == pytest.approx(0.02)
    p.close()


def test_the_sitl_sensors_are_fed_from_the_external_physics(physics_with):
    """The same byte-level XBus/NMEA/SBUS emulation reads the external state: the driver's
    IMU frames report the physics' heading and the GPS its position."""
    psi = math.radians(30.0)
    peer = physics_with(lambda packet, n: [state_at((n + 1) / 100.0, north_m=50.0, psi_rad=psi)])
    p = JsonPhysics("127.0.0.1", peer.port)
    sitl = SitlHal(p, seed=1)
    imu_gps = sitl.bundle.imu_gps
    samples, fixes = [], []
    for k in range(1, 51):
        sitl.advance_to(k * 0.02)
        imu, fix = imu_gps.poll()
        samples += imu
        fixes += fix
    assert len(samples) >= 90 and len(fixes) >= 3
    assert math.degrees(samples[-1].yaw_rad) == pytest.approx(30.0, abs=1.0)
    assert samples[-1].accel_z_m_s2 == pytest.approx(-9.81, abs=0.3)
    north, _, _ = sitl.frame.to_ned(fixes[-1].lat_deg, fixes[-1].lon_deg)
    assert north == pytest.approx(50.0, abs=5.0)
    assert sitl.truth.north_m == 50.0 and sitl.truth.condition == "external"
    assert len(peer.received) == 101
    sitl.close()
    p.close()
