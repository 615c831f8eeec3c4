"""Mission protocol (upload and download) serving a stored mission.

The link stores the mission and serves it back; following it is not implemented yet.
Upload: MISSION_COUNT -> the vehicle asks for each item with MISSION_REQUEST_INT (repeated
after ``ITEM_TIMEOUT_S`` up to ``MAX_RETRIES`` times) -> MISSION_ITEM_INT (or the float
MISSION_ITEM) -> MISSION_ACK.  The new mission replaces the stored one only when every
item has arrived and is valid; a failed or abandoned upload leaves the old one intact.
Download: MISSION_REQUEST_LIST -> MISSION_COUNT -> the client's MISSION_REQUEST(_INT)
-> MISSION_ITEM_INT (MISSION_ITEM for the float request) -> the client's MISSION_ACK.
Only plan missions (MAV_MISSION_TYPE_MISSION) are stored; fence and rally are refused.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

from autopilot.navigation.items import MissionItem

from .dialect import mavlink2 as mav

ITEM_TIMEOUT_S = 1.5
MAX_RETRIES = 5
MAX_ITEMS = 500
GLOBAL_FRAMES = frozenset({
    mav.MAV_FRAME_GLOBAL, mav.MAV_FRAME_GLOBAL_INT, mav.MAV_FRAME_GLOBAL_RELATIVE_ALT,
    mav.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, mav.MAV_FRAME_GLOBAL_TERRAIN_ALT,
    mav.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT})


def item_from_message(msg) -> MissionItem:
    """MissionItem from MISSION_ITEM_INT, or from the float MISSION_ITEM (x, y scaled)."""
    x, y = msg.x, msg.y
    if msg.get_type() == "MISSION_ITEM" and msg.frame in GLOBAL_FRAMES:
        x, y = int(round(x * 1e7)), int(round(y * 1e7))
    elif msg.get_type() == "MISSION_ITEM":
        x, y = int(round(x * 1e4)), int(round(y * 1e4))   # local frames: metres * 1e4
    return MissionItem(msg.seq, msg.frame, msg.command, msg.current, msg.autocontinue,
                       msg.param1, msg.param2, msg.param3, msg.param4, x, y, msg.z)


def check_item(item: MissionItem) -> int:
    """MAV_MISSION_RESULT for one item: ACCEPTED or the first invalid field."""
    if item.command not in mav.enums["MAV_CMD"]:
        return mav.MAV_MISSION_UNSUPPORTED
    if item.frame not in mav.enums["MAV_FRAME"]:
        return mav.MAV_MISSION_UNSUPPORTED_FRAME
    if item.frame in GLOBAL_FRAMES and item.command != mav.MAV_CMD_DO_CHANGE_SPEED:
        if not -900_000_000 <= item.x <= 900_000_000:
            return mav.MAV_MISSION_INVALID_PARAM5_X
        if not -1_800_000_000 <= item.y <= 1_800_000_000:
            return mav.MAV_MISSION_INVALID_PARAM6_Y
    if not math.isfinite(item.z):
        return mav.MAV_MISSION_INVALID_PARAM7
    return mav.MAV_MISSION_ACCEPTED


def item_int_message(item: MissionItem, target: tuple[int, int]):
    return mav.MAVLink_mission_item_int_message(
        target[0], target[1], item.seq, item.frame, item.command, item.current,
        item.autocontinue, item.param1, item.param2, item.param3, item.param4,
        item.x, item.y, item.z, mav.MAV_MISSION_TYPE_MISSION)


def item_float_message(item: MissionItem, target: tuple[int, int]):
    scale = 1e-7 if item.frame in GLOBAL_FRAMES else 1e-4
    return mav.MAVLink_mission_item_message(
        target[0], target[1], item.seq, item.frame, item.command, item.current,
        item.autocontinue, item.param1, item.param2, item.param3, item.param4,
        item.x * scale, item.y * scale, item.z, mav.MAV_MISSION_TYPE_MISSION)


@dataclass(slots=True)
class _Upload:
    channel: object
    peer: tuple[int, int]       # (system, component) of the uploader
    count: int
    items: list
    requested_at_s: float
    retries: int = 0


class MissionServer:
    """Stores one mission; ``send(channel, msg)`` and ``notify(text, severity)`` reply."""

    def __init__(self, send: Callable[[object, object], None],
                 notify: Callable[[str, int], None]):
        self.items: tuple[MissionItem, ...] = ()
        self._send = send
        self._notify = notify
        self._upload: _Upload | None = None

    def handle(self, channel, msg, now_s: float) -> None:
        """Dispatch one mission-protocol message addressed to this vehicle."""
        peer = (msg.get_srcSystem(), msg.get_srcComponent())
        kind = msg.get_type()
        if getattr(msg, "mission_type", 0) != mav.MAV_MISSION_TYPE_MISSION:
            self._ack(channel, peer, mav.MAV_MISSION_UNSUPPORTED, msg.mission_type)
        elif kind == "MISSION_COUNT":
            self._start_upload(channel, peer, msg.count, now_s)
        elif kind in ("MISSION_ITEM_INT", "MISSION_ITEM"):
            self._receive_item(channel, peer, msg, now_s)
        elif kind == "MISSION_REQUEST_LIST":
            self._send(channel, mav.MAVLink_mission_count_message(
                peer[0], peer[1], len(self.items), mav.MAV_MISSION_TYPE_MISSION))
        elif kind in ("MISSION_REQUEST_INT", "MISSION_REQUEST"):
            self._serve_item(channel, peer, msg.seq, float_item=kind == "MISSION_REQUEST")
        elif kind == "MISSION_CLEAR_ALL":
            self.items = ()
            self._upload = None
            self._ack(channel, peer, mav.MAV_MISSION_ACCEPTED)
        # a client's MISSION_ACK ends a download: nothing to do on the vehicle side

    def _start_upload(self, channel, peer, count: int, now_s: float) -> None:
        if self._upload is not None and self._upload.peer != peer:
            self._notify("mission upload refused: another upload is in progress",
                         mav.MAV_SEVERITY_WARNING)
            self._ack(channel, peer, mav.MAV_MISSION_DENIED)
            return
        if count > MAX_ITEMS:
            self._notify(f"mission upload refused: {count} items > {MAX_ITEMS}",
                         mav.MAV_SEVERITY_WARNING)
            self._ack(channel, peer, mav.MAV_MISSION_NO_SPACE)
            return
        if count == 0:
            self.items = ()
            self._upload = None
            self._ack(channel, peer, mav.MAV_MISSION_ACCEPTED)
            return
        self._upload = _Upload(channel, peer, count, [], now_s)
        self._request_next()

    def _request_next(self) -> None:
        up = self._upload
        self._send(up.channel, mav.MAVLink_mission_request_int_message(
            up.peer[0], up.peer[1], len(up.items), mav.MAV_MISSION_TYPE_MISSION))

    def _receive_item(self, channel, peer, msg, now_s: float) -> None:
        up = self._upload
        if up is None or up.peer != peer:
            return                                   # stray item: no upload from this peer
        if msg.seq != len(up.items):
            self._request_next()                     # out of order: ask again for ours
            return
        item = item_from_message(msg)
        result = check_item(item)
        if result != mav.MAV_MISSION_ACCEPTED:
            self._notify(f"mission upload failed: item {item.seq} invalid "
                         f"({mav.enums['MAV_MISSION_RESULT'][result].name}); old mission kept",
                         mav.MAV_SEVERITY_WARNING)
            self._upload = None
            self._ack(channel, peer, result)
            return
        up.items.append(item)
        up.requested_at_s, up.retries = now_s, 0
        if len(up.items) < up.count:
            self._request_next()
            return
        self.items = tuple(up.items)
        self._upload = None
        self._ack(channel, peer, mav.MAV_MISSION_ACCEPTED)
        self._notify(f"mission stored: {len(self.items)} items", mav.MAV_SEVERITY_INFO)

    def _serve_item(self, channel, peer, seq: int, float_item: bool) -> None:
        if not 0 <= seq < len(self.items):
            self._ack(channel, peer, mav.MAV_MISSION_INVALID_SEQUENCE)
            return
        build = item_float_message if float_item else item_int_message
        self._send(channel, build(self.items[seq], peer))

    def _ack(self, channel, peer, result: int, mission_type: int = 0) -> None:
        self._send(channel, mav.MAVLink_mission_ack_message(peer[0], peer[1], result,
                                                            mission_type))

    def check_timeouts(self, now_s: float) -> None:
        """Repeat the pending item request; give up after MAX_RETRIES (old mission kept)."""
        up = self._upload
        if up is None or now_s - up.requested_at_s < ITEM_TIMEOUT_S:
            return
        if up.retries >= MAX_RETRIES:
            self._upload = None
            self._notify(f"mission upload timed out at item {len(up.items)}; old mission kept",
                         mav.MAV_SEVERITY_WARNING)
            self._ack(up.channel, up.peer, mav.MAV_MISSION_OPERATION_CANCELLED)
            return
        up.retries += 1
        up.requested_at_s = now_s
        self._request_next()
