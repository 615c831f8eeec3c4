"""The scenarios' ground station: mission, fence and rally uploads through the MAVLink mission
protocol, in process.

A scenario is an operator's session, so its plan reaches the autopilot the way a ground
station's does: MISSION_COUNT, the vehicle's MISSION_REQUEST_INT for each item, MISSION_ITEM_INT
(packed and parsed as MAVLink 2 frames, so every field goes through the link's checks),
MISSION_ACK -- the link's ``ground.mission.MissionServer`` on the autopilot, without sockets
(the scenarios run in lockstep; the sockets are the system tests' business).
"""
from __future__ import annotations

from typing import Sequence

from autopilot.navigation.items import MissionItem
from ground.dialect import GCS_COMPONENT_ID, GCS_SYSTEM_ID, SYSTEM_ID, COMPONENT_ID, mavlink2 as mav
from ground.mission import MissionServer, item_int_message

MAX_EXCHANGES = 4 * 500 + 10


class UploadError(ValueError):
    """The vehicle refused an upload; the message is its answer."""


def upload(autopilot, items: Sequence[MissionItem], mission_type: int) -> str:
    """Upload ``items`` (one mission type) through the mission protocol; returns the vehicle's
    verdict text, raises UploadError if the MISSION_ACK is not ACCEPTED."""
    replies: list = []
    notes: list[str] = []
    server = MissionServer(autopilot, send=lambda _channel, msg: replies.append(msg),
                           notify=lambda text, _severity: notes.append(text))
    gcs = mav.MAVLink(None, srcSystem=GCS_SYSTEM_ID, srcComponent=GCS_COMPONENT_ID)

    def send(msg) -> None:                 # as on the wire: packed, then parsed
        server.handle(None, gcs.decode(bytearray(msg.pack(gcs))), 0.0)

    send(mav.MAVLink_mission_count_message(SYSTEM_ID, COMPONENT_ID, len(items), mission_type))
    for _ in range(MAX_EXCHANGES):
        if not replies:
            break
        reply = replies.pop(0)
        kind = reply.get_type()
        if kind == "MISSION_REQUEST_INT":
            send(item_int_message(items[reply.seq], (SYSTEM_ID, COMPONENT_ID)))
        elif kind == "MISSION_ACK":
            if reply.type != mav.MAV_MISSION_ACCEPTED:
                result = mav.enums["MAV_MISSION_RESULT"][reply.type].name
                why = "; ".join(notes) or next((e.detail for e in reversed(autopilot.events)
                                                if "refused" in e.detail), "")
                raise UploadError(f"upload refused ({result}): {why}")
            return notes[-1] if notes else "accepted"
    raise UploadError("the vehicle did not finish the upload")
