"""MAVLink endpoints: UDP (send-to and listen) and serial, each with its own parser.

Endpoint strings (the same syntax as MAVProxy / mavutil):

- ``udpout:HOST:PORT``   send to HOST:PORT from an ephemeral port and answer replies there
                         (``usv-sitl`` defaults: ``udpout:127.0.0.1:14550`` for ground
                         stations, ``udpout:127.0.0.1:14540`` for MAVSDK / API programs)
- ``udpin:HOST:PORT``    listen on HOST:PORT and answer every peer heard from
- ``serial:DEVICE:BAUD`` a telemetry radio or cable, e.g. ``serial:/dev/ttyUSB0:57600``

A channel may be marked secure (physically under the operator's control, a USB cable):
only there is SETUP_SIGNING accepted.

A ``Channel`` is one endpoint plus its MAVLink parser/packer (sequence numbers and the
outgoing signing timestamp are per link; the signing replay state is the vehicle's, shared).
Reading never blocks and never raises for bad input: malformed packets are counted in
``stats`` and dropped.

Floods: each read empties the socket (up to ``MAX_DATAGRAMS_PER_READ``, about 1 ms of
``recvfrom``), so the kernel never drops a datagram for want of buffer space, and handling
stops at the caller's deadline.  Datagrams from a known ground station are handled first:
the ``udpout`` peer, and every address and system id that sent a GCS HEARTBEAT; among the
others the senders take turns.  What is left at the deadline is dropped and counted in
``datagrams_dropped``; the link keeps its tick time.
"""
from __future__ import annotations

import itertools
import math
import socket
import time
from dataclasses import dataclass
from typing import Callable, Iterator

import serial

from autopilot.errors import ConfigError
from hal.interfaces import StreamStats

from . import signing
from .dialect import mavlink2

KINDS = ("udpout", "udpin", "serial")
MAX_DATAGRAM = 65535
MAX_DATAGRAMS_PER_READ = 2048    # a 100k datagrams/s flood at 50 Hz; memory bound per read
RECEIVE_BUFFER_BYTES = 1 << 20   # SO_RCVBUF asked for (the kernel caps it at rmem_max)
MAX_PEERS = 8                    # udpin: ground stations answered, the least recent dropped
MAX_GROUND_STATIONS = 8          # addresses preferred under a flood
SERIAL_READ_BYTES = 4096
SYSTEM_ID_OFFSET = {0xFD: 5, 0xFE: 3}   # header byte of the sender's system id: v2, v1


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
    """Non-blocking UDP socket.  ``udpout`` sends to a fixed peer, ``udpin`` to the peers heard."""

    def __init__(self, spec: EndpointSpec):
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            self._sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, RECEIVE_BUFFER_BYTES)
        except OSError:
            pass                 # the default buffer: a flood may then lose datagrams
        self._sock.setblocking(False)
        self._fixed_peer = spec.kind == "udpout"
        try:
            if self._fixed_peer:
                self._sock.bind(("0.0.0.0", 0))
                self.peers = [(socket.gethostbyname(spec.host), spec.port)]
            else:
                self._sock.bind((spec.host, spec.port))
                self.peers: list[tuple[str, int]] = []
        except OSError as exc:
            self._sock.close()
            what = "cannot resolve the host" if self._fixed_peer else "cannot listen"
            raise ConfigError(f"endpoint {spec}: {what} ({exc.strerror or exc})") from None
        self.ground_stations: list[tuple[str, int]] = list(self.peers)

    def read(self) -> list[tuple[bytes, tuple[str, int]]]:
        """Every datagram waiting (at most MAX_DATAGRAMS_PER_READ), with its sender."""
        recv = self._sock.recvfrom
        out = []
        for _ in range(MAX_DATAGRAMS_PER_READ):
            try:
                out.append(recv(MAX_DATAGRAM))
            except BlockingIOError:
                break
            except OSError:      # ICMP port unreachable from an absent peer, etc.
                continue
        return out

    def heard(self, addr, ground_station: bool) -> None:
        """``addr`` sent a good packet: udpin answers it; a GCS heartbeat makes it preferred."""
        if ground_station and addr not in self.ground_stations:
            _push_bounded(self.ground_stations, addr, MAX_GROUND_STATIONS)
        if not self._fixed_peer and addr not in self.peers:
            _push_bounded(self.peers, addr, MAX_PEERS)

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


def _push_bounded(items: list, item, limit: int) -> None:
    items.append(item)
    if len(items) > limit:
        del items[0]


class _SerialTransport:
    """Non-blocking serial port (pyserial, timeouts 0)."""

    def __init__(self, spec: EndpointSpec):
        try:
            self._port = serial.Serial(spec.host, spec.port, timeout=0, write_timeout=0)
        except (serial.SerialException, ValueError) as exc:
            raise ConfigError(f"endpoint {spec}: cannot open ({exc})") from None

    ground_stations: tuple = ()      # one peer: nothing to prefer

    def read(self) -> list[tuple[bytes, None]]:
        try:
            data = self._port.read(SERIAL_READ_BYTES)
        except serial.SerialException:
            return []
        return [(data, None)] if data else []

    def heard(self, addr, ground_station: bool) -> None:
        pass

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
                 packet_hook: Callable[[bytes], None] | None = None, secure: bool = False,
                 replay: signing.ReplayGuard | None = None):
        self.spec = spec
        self.secure = secure
        self.link_id = link_id
        self.transport = open_transport(spec)
        self.mav = signing.VerifyingMAVLink(None, system_id, component_id, replay=replay)
        self.mav.robust_parsing = True
        self.stats = StreamStats()
        self.send_failures = 0
        self.datagrams_in = 0          # datagrams (UDP) or reads (serial) taken in
        self.datagrams_dropped = 0     # left unhandled at the deadline (a flood)
        self.ground_station_ids: set[int] = set()   # system ids of GCS heartbeats heard
        self._packet_hook = packet_hook   # sees every raw packet, in and out (tlog)

    def receive(self) -> list:
        """Good messages received since the last call; bad packets are counted, dropped."""
        return list(self.messages())

    def messages(self, deadline_s: float = math.inf,
                 timer: Callable[[], float] = time.perf_counter) -> Iterator:
        """The good messages waiting, known ground stations first, until ``timer()`` passes
        ``deadline_s`` (at least one datagram is handled, the rest counted as dropped).

        A generator: the caller's handling of each message counts against the deadline.
        """
        datagrams = self.transport.read()
        if not datagrams:
            return
        self.datagrams_in += len(datagrams)
        if len(datagrams) > 1:
            datagrams = self._ground_stations_first(datagrams)
        for n, (chunk, addr) in enumerate(datagrams):
            if n and timer() > deadline_s:
                self.datagrams_dropped += len(datagrams) - n
                return
            yield from self._parse(chunk, addr)

    def _parse(self, chunk: bytes, addr) -> Iterator:
        try:
            parsed = self.mav.parse_buffer(chunk) or []
        except mavlink2.MAVError as exc:   # the parser's first bad prefix byte
            parsed = []
            self.stats.count_bad(str(exc))
        if self.spec.kind != "serial":
            self._drop_partial()
        for msg in parsed:
            if isinstance(msg, (mavlink2.MAVLink_bad_data, mavlink2.MAVLink_unknown)):
                self.stats.count_bad(getattr(msg, "reason", "unknown message id"))
                continue
            kind = msg.get_type()
            self.stats.count_ok(kind)
            gcs = kind == "HEARTBEAT" and msg.type == mavlink2.MAV_TYPE_GCS
            if gcs:
                self.ground_station_ids.add(msg.get_srcSystem())
            if addr is not None:
                self.transport.heard(addr, gcs)
            if self._packet_hook is not None:
                self._packet_hook(bytes(msg.get_msgbuf()))
            yield msg

    def _ground_stations_first(self, datagrams: list) -> list:
        """Datagrams from a known GCS address, then with a known GCS system id, then the
        rest; within each, the senders take turns (a flooder does not crowd out one
        heartbeat from a station not known yet)."""
        known, ids = self.transport.ground_stations, self.ground_station_ids
        classes: tuple[dict, dict, dict] = ({}, {}, {})
        for item in datagrams:
            chunk, addr = item
            offset = SYSTEM_ID_OFFSET.get(chunk[0]) if chunk else None
            rank = 0 if addr in known else \
                1 if offset is not None and len(chunk) > offset and chunk[offset] in ids else 2
            classes[rank].setdefault(addr, []).append(item)
        ordered = []
        for senders in classes:
            if len(senders) == 1:
                ordered += next(iter(senders.values()))
            elif senders:
                ordered += [item for turn in itertools.zip_longest(*senders.values())
                            for item in turn if item is not None]
        return ordered

    def _drop_partial(self) -> None:
        """A UDP datagram holds whole packets: a truncated tail must not eat the next one."""
        if self.mav.buf_len() > 0:
            self.stats.count_bad("truncated packet")
            self.stats.bytes_skipped += self.mav.buf_len()
        self.mav.buf = bytearray()
        self.mav.buf_index = 0
        self.mav.expected_length = mavlink2.HEADER_LEN_V1 + 2
        self.mav.have_prefix_error = False

    @property
    def listened_to(self) -> bool:
        """Something receives what is sent: a peer (a ``udpin`` link has none until a ground
        station is heard), a serial line (a radio may listen at any time) or the tlog."""
        return self._packet_hook is not None or bool(getattr(self.transport, "peers", True))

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
