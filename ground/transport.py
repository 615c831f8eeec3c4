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

Load: each read empties the socket (up to ``MAX_DATAGRAMS_PER_READ``, about 1 ms of
``recvfrom``), so the kernel never drops a datagram for want of buffer space.  A channel with
``triage`` (the vehicle's; a ground station's keeps the arrival order) then sorts the
datagrams (``ground.triage``: the class of the first frame, read from its header) into tiers,
handled in this order until the caller's deadline:

1. commands from a known ground station (the ``udpout`` peer, every address and system id that
   sent a GCS HEARTBEAT; the address known first): commands, mode and mission messages,
2. its control messages (HEARTBEAT, sticks, setpoints),
3. commands and control messages from other senders, the senders taking turns,
4. the known ground stations' routine messages (requests for information, TIMESYNC ...),
5. the others' routine messages, the senders taking turns,
6. junk (no MAVLink header, unknown message ids, unsigned frames on a signed link).

On a signed link a signed frame's signature and freshness are checked as it is sorted, in
arrival order (``signing.VerifyingMAVLink.verify_ahead``); a forged or replayed one is
refused there (counted as a bad frame) and never parsed.

At least ``MIN_URGENT_PER_READ`` datagrams of tiers 1 and 2 are handled whatever the time
(a slow handler, a preempted process); at least one datagram is handled in any case.  What a
known ground station sent and the deadline left (tiers 1, 2 and 4) waits in a backlog for the
next call (before anything newer of its tier), bounded by ``MAX_BACKLOG`` datagrams and
``MAX_BACKLOG_BYTES``; the rest is dropped.  Every drop is counted (``datagrams_dropped``, and
by reason in ``dropped``): "flood" (another sender's datagram left at the deadline), "junk"
(junk left at the deadline) and "backlog full" (a known ground station's datagram that did
not fit the backlog); a channel without triage drops what its deadline left ("deadline").
Serial links are one stream from one peer: each read is parsed whole.
"""
from __future__ import annotations

import itertools
import math
import socket
import time
from dataclasses import dataclass, field
from typing import Callable, Iterator

import serial

from autopilot.errors import ConfigError
from hal.interfaces import StreamStats

from . import signing, triage
from .dialect import mavlink2

KINDS = ("udpout", "udpin", "serial")
MAX_DATAGRAM = 65535
MAX_DATAGRAMS_PER_READ = 2048    # a 100k datagrams/s flood at 50 Hz; memory bound per read
RECEIVE_BUFFER_BYTES = 1 << 20   # SO_RCVBUF asked for (the kernel caps it at rmem_max)
MAX_PEERS = 8                    # udpin: ground stations answered, the least recent dropped
MAX_GROUND_STATIONS = 8          # addresses preferred under a flood
SERIAL_READ_BYTES = 4096
MIN_URGENT_PER_READ = 4          # known ground stations' commands / control handled per read
MAX_BACKLOG = 256                # datagrams of known ground stations kept for the next read
MAX_BACKLOG_BYTES = 1 << 18      # ... and their bytes
KNOWN_COMMAND, KNOWN_CONTROL, OTHER_URGENT, KNOWN_ROUTINE, OTHER_ROUTINE, JUNK_TIER = range(6)
TIERS = 6
URGENT_TIERS = (KNOWN_COMMAND, KNOWN_CONTROL)
BACKLOG_TIERS = (KNOWN_COMMAND, KNOWN_CONTROL, KNOWN_ROUTINE)
KNOWN_TIER = {triage.COMMAND: KNOWN_COMMAND, triage.CONTROL: KNOWN_CONTROL,
              triage.ROUTINE: KNOWN_ROUTINE, triage.JUNK: JUNK_TIER}
OTHER_TIER = {triage.COMMAND: OTHER_URGENT, triage.CONTROL: OTHER_URGENT,
              triage.ROUTINE: OTHER_ROUTINE, triage.JUNK: JUNK_TIER}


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
        # No SO_REUSEADDR: with it Linux lets a second socket bind a port already held (even
        # an ephemeral one, bind(0)), and the datagrams sent there reach only one of the two.
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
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

    def write(self, data: bytes, to: tuple[str, int] | None = None) -> bool:
        """Send to ``to`` (a reply), or to every peer."""
        sent = True
        for peer in self.peers if to is None else (to,):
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

    def write(self, data: bytes, to=None) -> bool:
        try:
            return self._port.write(data) == len(data)
        except serial.SerialException:   # includes the write timeout of a full radio
            return False

    def close(self) -> None:
        self._port.close()


def open_transport(spec: EndpointSpec):
    return _SerialTransport(spec) if spec.kind == "serial" else _UdpTransport(spec)


@dataclass(frozen=True, slots=True)
class ReplyTo:
    """Where the answer to one received message goes: its channel, and on UDP the sender's
    address (None: the channel's peers, e.g. a serial link)."""

    channel: "Channel"
    addr: tuple[str, int] | None

    def reply(self, msg) -> None:
        self.channel.send(msg, self.addr)


@dataclass(slots=True)
class ReceiveStats:
    """What a channel did with the datagrams it read (UDP datagrams, serial reads)."""

    handled: int = 0               # parsed (every good message went to the caller)
    deferred: int = 0              # left at a deadline, kept for the next read
    dropped: dict[str, int] = field(default_factory=dict)   # reason -> datagrams never read
    by_class: list[int] = field(default_factory=lambda: [0] * len(triage.CLASS_NAMES))
    backlog_max: int = 0           # the longest backlog seen

    def drop(self, reason: str, n: int) -> None:
        if n:
            self.dropped[reason] = self.dropped.get(reason, 0) + n


class Channel:
    """One MAVLink link: transport + parser/packer + packet accounting."""

    def __init__(self, spec: EndpointSpec, system_id: int, component_id: int, link_id: int = 0,
                 packet_hook: Callable[[bytes], None] | None = None, secure: bool = False,
                 replay: signing.ReplayGuard | None = None, triage: bool = False):
        self.spec = spec
        self.secure = secure
        self.triage = triage           # sort what arrives (the vehicle); else arrival order
        self.link_id = link_id
        self.transport = open_transport(spec)
        self.mav = signing.VerifyingMAVLink(None, system_id, component_id, replay=replay)
        self.mav.robust_parsing = True
        self.stats = StreamStats()
        self.receive_stats = ReceiveStats()
        self.send_failures = 0
        self.datagrams_in = 0          # datagrams (UDP) or reads (serial) taken in
        self.ground_station_ids: set[int] = set()   # system ids of GCS heartbeats heard
        self.sender: tuple[str, int] | None = None  # address of the message being handled
        self._backlog: list[tuple[int, bytes, object]] = []   # (tier, datagram, sender)
        self._packet_hook = packet_hook   # sees every raw packet, in and out (tlog)

    @property
    def datagrams_dropped(self) -> int:
        """Datagrams never read: every reason of ``receive_stats.dropped``."""
        return sum(self.receive_stats.dropped.values())

    @property
    def backlog(self) -> int:
        return len(self._backlog)

    def receive(self) -> list:
        """Good messages received since the last call; bad packets are counted, dropped."""
        return list(self.messages())

    def messages(self, deadline_s: float = math.inf,
                 timer: Callable[[], float] = time.perf_counter) -> Iterator:
        """The good messages waiting, in triage order, until ``timer()`` passes ``deadline_s``
        (see the module's docstring for what is handled anyway, kept or dropped then).

        A generator: the caller's handling of each message counts against the deadline, and
        while it handles one, ``sender`` is the address it came from (``reply`` answers it).
        """
        fresh = self.transport.read()
        self.datagrams_in += len(fresh)
        if not fresh and not self._backlog:
            return
        if self.spec.kind == "serial" or not self.triage:
            tiers = [list(fresh)]
        else:
            tiers = self._tiers(fresh)
        handled = urgent = 0
        cursor = (0, 0)                 # (tier, position) of the first datagram not taken
        try:
            for tier, items in enumerate(tiers):
                for position, (chunk, addr) in enumerate(items):
                    if handled and timer() > deadline_s and not (
                            tier in URGENT_TIERS and urgent < MIN_URGENT_PER_READ):
                        return
                    cursor = (tier, position + 1)
                    handled += 1
                    urgent += tier in URGENT_TIERS
                    self.receive_stats.handled += 1
                    self.sender = addr
                    yield from self._parse(chunk, addr)
                cursor = (tier + 1, 0)
        finally:
            self.sender = None
            self._leave(tiers, *cursor)

    def _tiers(self, fresh: list) -> list[list]:
        """The backlog and ``fresh`` sorted into the six tiers (module docstring)."""
        known_addrs, known_ids = self.transport.ground_stations, self.ground_station_ids
        signed_link = self.mav.signing.secret_key is not None
        by_address: list[list] = [[] for _ in range(TIERS)]
        by_id: list[list] = [[] for _ in range(TIERS)]
        others: tuple[dict, dict] = ({}, {})
        for tier, chunk, addr in self._backlog:
            by_address[tier].append((chunk, addr))
        self._backlog = []
        counts = self.receive_stats.by_class        # datagrams received, per triage class
        for item in fresh:
            chunk, addr = item
            msg_class, system_id, signed = triage.classify(chunk, signed_link)
            if signed and signed_link and msg_class != triage.JUNK \
                    and not self.mav.verify_ahead(triage.first_frame(chunk)):
                counts[triage.JUNK] += 1             # forged or replayed (in arrival order):
                self.receive_stats.handled += 1      # refused here, never parsed
                self.stats.count_bad("invalid signature or replay")
                continue
            counts[msg_class] += 1
            if addr in known_addrs:
                by_address[KNOWN_TIER[msg_class]].append(item)
            elif system_id in known_ids:
                by_id[KNOWN_TIER[msg_class]].append(item)
            else:
                tier = OTHER_TIER[msg_class]
                if tier == JUNK_TIER:
                    by_id[JUNK_TIER].append(item)
                else:
                    others[tier == OTHER_ROUTINE].setdefault(addr, []).append(item)
        tiers = [by_address[t] + by_id[t] for t in range(TIERS)]
        for tier, senders in ((OTHER_URGENT, others[0]), (OTHER_ROUTINE, others[1])):
            tiers[tier] = _turns(senders)
        return tiers

    def _leave(self, tiers: list[list], tier: int, position: int) -> None:
        """What was not handled: a known ground station's into the backlog while it fits,
        the rest dropped and counted."""
        stats = self.receive_stats
        if len(tiers) == 1:                      # not sorted: arrival order
            stats.drop("deadline", sum(len(items) for items in tiers[tier:]) - position)
            return
        size = 0
        for t in range(tier, TIERS):
            left = tiers[t][position:] if t == tier else tiers[t]
            if not left:
                continue
            if t not in BACKLOG_TIERS:
                stats.drop("junk" if t == JUNK_TIER else "flood", len(left))
                continue
            for n, (chunk, addr) in enumerate(left):
                if len(self._backlog) >= MAX_BACKLOG or size + len(chunk) > MAX_BACKLOG_BYTES:
                    stats.drop("backlog full", len(left) - n)
                    break
                self._backlog.append((t, chunk, addr))
                size += len(chunk)
        stats.deferred += len(self._backlog)
        stats.backlog_max = max(stats.backlog_max, len(self._backlog))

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

    def send(self, msg, to: tuple[str, int] | None = None) -> None:
        """Pack and send ``msg`` to the address ``to``, or to every peer of the channel."""
        packet = msg.pack(self.mav)
        self.mav.seq = (self.mav.seq + 1) % 256      # as MAVLink.send does after pack
        if self._packet_hook is not None:
            self._packet_hook(packet)
        if not self.transport.write(packet, to):
            self.send_failures += 1

    def reply(self, msg) -> None:
        """Answer the message being handled: to its sender only (outside the handling of a
        received message, or on a serial link: to every peer)."""
        self.send(msg, self.sender)

    def reply_to(self) -> ReplyTo:
        """The sender of the message being handled, to answer later."""
        return ReplyTo(self, self.sender)

    def close(self) -> None:
        self.transport.close()


def _turns(senders: dict) -> list:
    """The datagrams of several senders, the senders taking turns (a flooder does not crowd
    out one heartbeat from a station not known yet)."""
    if len(senders) <= 1:
        return next(iter(senders.values()), [])
    return [item for turn in itertools.zip_longest(*senders.values())
            for item in turn if item is not None]


def wall_clock_s() -> float:
    """Unix time for signing timestamps and tlog stamps (never used for control)."""
    return time.time()


__all__ = ["EndpointSpec", "parse_endpoint", "Channel", "ReplyTo", "ReceiveStats", "wall_clock_s"]
