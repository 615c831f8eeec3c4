"""MAVLink endpoints: UDP (send-to and listen) and serial, each with its own parser.

Endpoint strings (the same syntax as MAVProxy / mavutil):

- ``udpout:HOST:PORT``   send to HOST:PORT from an ephemeral port and answer replies there
                         (``usv-sitl`` defaults: ``udpout:127.0.0.1:14550`` for ground
                         stations, ``udpout:127.0.0.1:14540`` for MAVSDK / API programs)
- ``udpin:HOST:PORT``    listen on HOST:PORT and answer every peer heard from
- ``serial:DEVICE:BAUD`` a telemetry radio or cable, e.g. ``serial:/dev/ttyUSB0:57600``

A channel may be marked secure (physically under the operator's control, a USB cable):
only there is SETUP_SIGNING accepted.

A ``Channel`` is one endpoint plus its MAVLink parser/packer (sequence numbers and signing
state are per link).  Reading never blocks and never raises for bad input: malformed
packets are counted in ``stats`` and dropped.
"""
from __future__ import annotations

import socket
import time
from dataclasses import dataclass
from typing import Callable

import serial

from autopilot.errors import ConfigError
from hal.interfaces import StreamStats

from . import signing
from .dialect import mavlink2

KINDS = ("udpout", "udpin", "serial")
MAX_DATAGRAM = 65535
MAX_READS_PER_POLL = 64          # bounds the time one poll can take under a flood
SERIAL_READ_BYTES = 4096


@dataclass(frozen=True, slots=True)
class EndpointSpec:
    kind: str           # "udpout" | "udpin" | "serial"
    host: str           # host name / address, or the serial device
    port: int           # UDP port, or the baud rate

    def __str__(self) -> str:
        return f"{self.kind}:{self.host}:{self.port}"


def parse_endpoint(text: str) -> EndpointSpec:
    """Parse ``kind:host:port``; ConfigError naming the bad part."""
    kind, _, rest = text.strip().partition(":")
    host, _, number = rest.rpartition(":")
    if kind not in KINDS:
        raise ConfigError(f"endpoint {text!r}: kind must be one of {', '.join(KINDS)}")
    if not host or not number.isdigit():
        what = "DEVICE:BAUD" if kind == "serial" else "HOST:PORT"
        raise ConfigError(f"endpoint {text!r}: expected {kind}:{what}")
    value = int(number)
    lowest = 0 if kind == "udpin" else 1     # udpin port 0: any free port (tests)
    if kind != "serial" and not lowest <= value < 65536:
        raise ConfigError(f"endpoint {text!r}: UDP port {value} outside {lowest}..65535")
    if kind == "serial" and value <= 0:
        raise ConfigError(f"endpoint {text!r}: baud rate must be positive")
    return EndpointSpec(kind, host, value)


class _UdpTransport:
    """Non-blocking UDP socket.  ``udpout`` sends to a fixed peer, ``udpin`` to all heard."""

    def __init__(self, spec: EndpointSpec):
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        self._sock.setblocking(False)
        if spec.kind == "udpin":
            try:
                self._sock.bind((spec.host, spec.port))
            except OSError as exc:
                self._sock.close()
                raise ConfigError(f"endpoint {spec}: cannot listen ({exc.strerror})") from None
            self.peers: list[tuple[str, int]] = []
        else:
            self._sock.bind(("0.0.0.0", 0))
            self.peers = [(spec.host, spec.port)]
        self._fixed_peer = spec.kind == "udpout"

    def read(self) -> list[bytes]:
        """Datagrams received since the last call (at most MAX_READS_PER_POLL)."""
        out = []
        for _ in range(MAX_READS_PER_POLL):
            try:
                data, addr = self._sock.recvfrom(MAX_DATAGRAM)
            except BlockingIOError:
                break
            except OSError:      # ICMP port unreachable from an absent peer, etc.
                continue
            if not self._fixed_peer and addr not in self.peers:
                self.peers.append(addr)
            out.append(data)
        return out

    def write(self, data: bytes) -> bool:
        sent = True
        for peer in self.peers:
            try:
                self._sock.sendto(data, peer)
            except OSError:      # nobody listening yet, buffer full: telemetry is lossy
                sent = False
        return sent

    @property
    def local_port(self) -> int:
        return self._sock.getsockname()[1]

    def close(self) -> None:
        self._sock.close()


class _SerialTransport:
    """Non-blocking serial port (pyserial, timeouts 0)."""

    def __init__(self, spec: EndpointSpec):
        try:
            self._port = serial.Serial(spec.host, spec.port, timeout=0, write_timeout=0)
        except (serial.SerialException, ValueError) as exc:
            raise ConfigError(f"endpoint {spec}: cannot open ({exc})") from None

    def read(self) -> list[bytes]:
        try:
            data = self._port.read(SERIAL_READ_BYTES)
        except serial.SerialException:
            return []
        return [data] if data else []

    def write(self, data: bytes) -> bool:
        try:
            return self._port.write(data) == len(data)
        except serial.SerialException:   # includes the write timeout of a full radio
            return False

    def close(self) -> None:
        self._port.close()


def open_transport(spec: EndpointSpec):
    return _SerialTransport(spec) if spec.kind == "serial" else _UdpTransport(spec)


class Channel:
    """One MAVLink link: transport + parser/packer + packet accounting."""

    def __init__(self, spec: EndpointSpec, system_id: int, component_id: int, link_id: int = 0,
                 packet_hook: Callable[[bytes], None] | None = None, secure: bool = False):
        self.spec = spec
        self.secure = secure
        self.link_id = link_id
        self.transport = open_transport(spec)
        self.mav = signing.VerifyingMAVLink(None, system_id, component_id)
        self.mav.robust_parsing = True
        self.stats = StreamStats()
        self.send_failures = 0
        self._packet_hook = packet_hook   # sees every raw packet, in and out (tlog)

    def receive(self) -> list:
        """Good messages received since the last call; bad packets are counted, dropped."""
        messages = []
        for chunk in self.transport.read():
            try:
                parsed = self.mav.parse_buffer(chunk) or []
            except mavlink2.MAVError as exc:   # the parser's first bad prefix byte
                parsed = []
                self.stats.count_bad(str(exc))
            for msg in parsed:
                if isinstance(msg, (mavlink2.MAVLink_bad_data, mavlink2.MAVLink_unknown)):
                    self.stats.count_bad(getattr(msg, "reason", "unknown message id"))
                    continue
                self.stats.count_ok(msg.get_type())
                if self._packet_hook is not None:
                    self._packet_hook(bytes(msg.get_msgbuf()))
                messages.append(msg)
            if self.spec.kind != "serial":
                self._drop_partial()
        return messages

    def _drop_partial(self) -> None:
        """A UDP datagram holds whole packets: a truncated tail must not eat the next one."""
        if self.mav.buf_len() > 0:
            self.stats.count_bad("truncated packet")
            self.stats.bytes_skipped += self.mav.buf_len()
        self.mav.buf = bytearray()
        self.mav.buf_index = 0
        self.mav.expected_length = mavlink2.HEADER_LEN_V1 + 2
        self.mav.have_prefix_error = False

    def send(self, msg) -> None:
        packet = msg.pack(self.mav)
        self.mav.seq = (self.mav.seq + 1) % 256      # as MAVLink.send does after pack
        if self._packet_hook is not None:
            self._packet_hook(packet)
        if not self.transport.write(packet):
            self.send_failures += 1

    def close(self) -> None:
        self.transport.close()


def wall_clock_s() -> float:
    """Unix time for signing timestamps and tlog stamps (never used for control)."""
    return time.time()


__all__ = ["EndpointSpec", "parse_endpoint", "Channel", "wall_clock_s"]
