"""Mission, fence and rally items as the autopilot stores them.

One representation for the whole vehicle: the MAVLink link (``ground/mission.py``) builds
``MissionItem`` values from MISSION_ITEM_INT / MISSION_ITEM and serves them back on download
unchanged; the mission executor, the fence and the rally points read them.  ``x`` and ``y``
are the integer fields of MISSION_ITEM_INT (degrees * 1e7 in global frames, metres * 1e4 in
local frames).  The command numbers are MAVLink's ``MAV_CMD`` values, spelled out here so the
autopilot does not depend on the MAVLink library.
"""
from __future__ import annotations

from dataclasses import dataclass

# MAV_MISSION_TYPE
MISSION_TYPE_MISSION, MISSION_TYPE_FENCE, MISSION_TYPE_RALLY = 0, 1, 2

# MAV_CMD values the vehicle executes (ArduPilot Rover semantics)
NAV_WAYPOINT = 16
NAV_LOITER_UNLIM = 17
NAV_LOITER_TIME = 19
NAV_RETURN_TO_LAUNCH = 20
NAV_DELAY = 93
CONDITION_DELAY = 112
DO_JUMP = 177
DO_CHANGE_SPEED = 178
DO_SET_HOME = 179
DO_SET_RELAY = 181
DO_SET_SERVO = 183
# fence and rally items
NAV_FENCE_POLYGON_VERTEX_INCLUSION = 5001
NAV_FENCE_POLYGON_VERTEX_EXCLUSION = 5002
NAV_FENCE_CIRCLE_INCLUSION = 5003
NAV_FENCE_CIRCLE_EXCLUSION = 5004
NAV_RALLY_POINT = 5100

# MAV_FRAME values whose x, y are latitude, longitude (degrees * 1e7)
GLOBAL_FRAMES = frozenset({0, 3, 5, 6, 10, 11})


@dataclass(frozen=True, slots=True)
class MissionItem:
    """One item as MISSION_ITEM_INT carries it (x, y: degrees * 1e7 in global frames)."""

    seq: int
    frame: int
    command: int
    current: int
    autocontinue: int
    param1: float
    param2: float
    param3: float
    param4: float
    x: int
    y: int
    z: float
    mission_type: int = MISSION_TYPE_MISSION

    @property
    def lat_deg(self) -> float:
        return self.x * 1e-7

    @property
    def lon_deg(self) -> float:
        return self.y * 1e-7

FRAME_GLOBAL_RELATIVE_ALT_INT = 6     # what QGroundControl and MAVProxy send for waypoints
FRAME_MISSION = 2                     # MAV_FRAME_MISSION: items without a position


def make_item(seq: int, command: int, lat_deg: float = 0.0, lon_deg: float = 0.0,
              param1: float = 0.0, param2: float = 0.0, param3: float = 0.0, param4: float = 0.0,
              z: float = 0.0, mission_type: int = MISSION_TYPE_MISSION,
              frame: int = FRAME_GLOBAL_RELATIVE_ALT_INT) -> MissionItem:
    """An item as a ground station would send it (latitude/longitude in degrees)."""
    return MissionItem(seq, frame, command, 0, 1, float(param1), float(param2), float(param3),
                       float(param4), int(round(lat_deg * 1e7)), int(round(lon_deg * 1e7)),
                       float(z), mission_type)
