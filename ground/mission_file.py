"""Mission, fence and rally files: QGC WPL 110 text and QGroundControl ``.plan`` JSON.

Read (``load``, ``parse``) and written (``write_wpl``, ``write_plan``, ``save``):

- **QGC WPL 110** (MAVProxy ``wp save`` / ``fence save`` / ``rally save``, Mission Planner
  ``.waypoints``): the header ``QGC WPL 110``, then one item per line, twelve columns separated
  by tabs or spaces: ``INDEX CURRENT FRAME COMMAND P1 P2 P3 P4 X Y Z AUTOCONTINUE`` (x, y in
  degrees in global frames); ``#`` lines are comments.  Indices run 0, 1, 2 ...; item 0 of a
  mission is home.  Whether a file holds a mission, a fence or rally points follows from its
  commands (fence items 5000-5004, rally points 5100), as MAVProxy loads them.
- **MAVProxy's fence point list** (what ``fence load`` reads besides WPL): ``LAT LON`` lines,
  the first the return point, then the polygon with its first vertex repeated at the end; it
  becomes a return point (5000) and one inclusion polygon (5001), as MAVProxy uploads it.
  MAVProxy's ``RALLY LAT LON ALT BREAK_ALT LAND_DIR FLAGS`` lines are read as rally points.
- **QGroundControl .plan**: ``mission.items`` (SimpleItem; the survey and corridor-scan
  ComplexItems through their ``TransectStyleComplexItem.Items``), ``plannedHomePosition`` as
  item 0 (as QGC uploads to ArduPilot), ``geoFence`` polygons and circles (and
  ``breachReturn``), ``rallyPoints``.  JSON ``null`` is NaN ("unused").  A DO_JUMP's param1
  is the ``doJumpId`` of its target (QGC's convention) and becomes the target's seq.

Every item is checked with the protocol's own rules (``ground.item_check``).  Bad input raises
``MissionFileError`` naming the file, the line (text) or item (JSON) and the field.
"""
from __future__ import annotations

import json
import math
import os
import re
from dataclasses import dataclass, replace
from pathlib import Path

from autopilot.navigation import items as nav
from autopilot.navigation.items import MissionItem

from . import item_check
from .dialect import mavlink2 as mav

WPL_HEADER = "QGC WPL 110"
WPL_COLUMNS = "INDEX CURRENT FRAME COMMAND P1 P2 P3 P4 X Y Z AUTOCONTINUE"
FENCE_POINT_LINE = re.compile(r"^\s*[-+0-9.eE]+\s+[-+0-9.eE]+\s*$")
PLAN_VERSION, PLAN_MISSION_VERSION, PLAN_FENCE_VERSION, PLAN_RALLY_VERSION = 1, 2, 2, 2
TRANSECT_ITEMS = ("survey", "CorridorScan")          # ComplexItems that carry their items
FRAME_GLOBAL = mav.MAV_FRAME_GLOBAL
FRAME_RELATIVE_ALT = mav.MAV_FRAME_GLOBAL_RELATIVE_ALT
FENCE_RETURN_POINT = mav.MAV_CMD_NAV_FENCE_RETURN_POINT
POLYGON_COMMANDS = {True: nav.NAV_FENCE_POLYGON_VERTEX_INCLUSION,
                    False: nav.NAV_FENCE_POLYGON_VERTEX_EXCLUSION}
CIRCLE_COMMANDS = {True: nav.NAV_FENCE_CIRCLE_INCLUSION, False: nav.NAV_FENCE_CIRCLE_EXCLUSION}
FIRMWARE_ARDUPILOT = mav.MAV_AUTOPILOT_ARDUPILOTMEGA
VEHICLE_SURFACE_BOAT = mav.MAV_TYPE_SURFACE_BOAT


class MissionFileError(ValueError):
    """A mission file that cannot be read; the message names file, line or item, and field."""


@dataclass(frozen=True, slots=True)
class MissionPlan:
    """The three lists a ground station uploads (each item's ``seq`` is its index)."""

    mission: tuple[MissionItem, ...] = ()
    fence: tuple[MissionItem, ...] = ()
    rally: tuple[MissionItem, ...] = ()

    def of_type(self, mission_type: int) -> tuple[MissionItem, ...]:
        return {nav.MISSION_TYPE_MISSION: self.mission, nav.MISSION_TYPE_FENCE: self.fence,
                nav.MISSION_TYPE_RALLY: self.rally}[mission_type]


# ====================================================================== reading
def load(path: str | os.PathLike) -> MissionPlan:
    """The plan in ``path`` (any of the formats above)."""
    name = str(path)
    try:
        data = Path(path).read_bytes()
    except OSError as exc:
        raise MissionFileError(f"{name}: cannot read: {exc.strerror or exc}") from None
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise MissionFileError(f"{name}: not a text file (byte {exc.start} is not UTF-8)") \
            from None
    return parse(text, name)


def parse(text: str, name: str = "<mission>") -> MissionPlan:
    """The plan in ``text``; ``name`` (the file) is used in error messages."""
    first = next((line.strip() for line in text.splitlines()
                  if line.strip() and not line.lstrip().startswith("#")), "")
    if first.startswith("{"):
        return read_plan_json(text, name)
    if first.startswith("QGC WPL"):
        return read_wpl(text, name)
    if first.upper().startswith("RALLY"):
        return MissionPlan(rally=read_rally_lines(text, name))
    if FENCE_POINT_LINE.match(first):
        return MissionPlan(fence=read_fence_points(text, name))
    if not first:
        raise MissionFileError(f"{name}: empty file")
    raise MissionFileError(f"{name}: not a mission file: expected '{WPL_HEADER}', a "
                           f".plan (JSON) or MAVProxy fence points, found {first[:40]!r}")


def _number(text: str, where: str, field: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise MissionFileError(f"{where}: {field}: {text!r} is not a number") from None


def _integer(text: str, where: str, field: str) -> int:
    value = _number(text, where, field)
    if not (math.isfinite(value) and value == int(value)):
        raise MissionFileError(f"{where}: {field}: {text!r} is not an integer")
    return int(value)


def _coordinate(frame: int, value: float, where: str, field: str) -> int:
    scaled = item_check.coordinate_int(frame, value)
    if scaled is None:
        raise MissionFileError(f"{where}: {field}: {value!r} is not a finite coordinate")
    return scaled


def _checked(item: MissionItem, where: str) -> MissionItem:
    error = item_check.check_item(item)
    if error is not None:
        raise MissionFileError(f"{where}: {error.field}: {error.reason}")
    return item


def _mission_type_of(commands: list[int]) -> int:
    if commands and all(c in item_check.FENCE_COMMANDS for c in commands):
        return nav.MISSION_TYPE_FENCE
    if commands and all(c in item_check.RALLY_COMMANDS for c in commands):
        return nav.MISSION_TYPE_RALLY
    return nav.MISSION_TYPE_MISSION


def read_wpl(text: str, name: str = "<mission>") -> MissionPlan:
    """A QGC WPL 110 file: a mission, a fence or rally points, by its commands."""
    rows: list[tuple[int, list[str]]] = []
    header_seen = False
    for number, line in enumerate(text.splitlines(), 1):
        stripped = line.strip()
        if not stripped or stripped.startswith("#"):
            continue
        if not header_seen:
            if stripped != WPL_HEADER:
                raise MissionFileError(f"{name}:{number}: header {stripped!r}: only "
                                       f"'{WPL_HEADER}' is supported")
            header_seen = True
            continue
        rows.append((number, stripped.split()))
    items = []
    for number, columns in rows:
        where = f"{name}:{number}"
        if len(columns) != 12:
            raise MissionFileError(f"{where}: {len(columns)} columns, expected 12 "
                                   f"({WPL_COLUMNS})")
        index = _integer(columns[0], where, "INDEX")
        if index != len(items):
            raise MissionFileError(f"{where}: INDEX {index}, expected {len(items)} "
                                   "(items are numbered 0, 1, 2 ...)")
        current, frame, command = (_integer(columns[i], where, field)
                                   for i, field in ((1, "CURRENT"), (2, "frame"), (3, "command")))
        if index == 0 and command == 0:        # Mission Planner's home line
            command = nav.NAV_WAYPOINT
        error = item_check.check_frame(frame)
        if error is not None:
            raise MissionFileError(f"{where}: frame: {error.reason}")
        p1, p2, p3, p4 = (_number(columns[i], where, f"param{i - 3}") for i in range(4, 8))
        x = _coordinate(frame, _number(columns[8], where, "x (latitude)"), where, "x (latitude)")
        y = _coordinate(frame, _number(columns[9], where, "y (longitude)"), where,
                        "y (longitude)")
        z = _number(columns[10], where, "z")
        autocontinue = _integer(columns[11], where, "AUTOCONTINUE")
        items.append((where, MissionItem(index, frame, command, current, autocontinue,
                                         p1, p2, p3, p4, x, y, z)))
    if not header_seen:
        raise MissionFileError(f"{name}: no '{WPL_HEADER}' header")
    mission_type = _mission_type_of([item.command for _, item in items])
    checked = tuple(_checked(replace(item, mission_type=mission_type), where)
                    for where, item in items)
    return MissionPlan(**{_FIELD_OF_TYPE[mission_type]: checked})


_FIELD_OF_TYPE = {nav.MISSION_TYPE_MISSION: "mission", nav.MISSION_TYPE_FENCE: "fence",
                  nav.MISSION_TYPE_RALLY: "rally"}


def _point_lines(text: str, name: str, columns: int, label: str):
    for number, line in enumerate(text.splitlines(), 1):
        stripped = line.strip()
        if not stripped or stripped.startswith("#"):
            continue
        words = stripped.split()
        if len(words) != columns:
            raise MissionFileError(f"{name}:{number}: {len(words)} columns, expected "
                                   f"{columns} ({label})")
        yield f"{name}:{number}", words


def _position_item(seq: int, frame: int, command: int, lat: float, lon: float, where: str,
                   mission_type: int, param1: float = 0.0, z: float = 0.0) -> MissionItem:
    item = MissionItem(seq, frame, command, 0, 0, param1, 0.0, 0.0, 0.0,
                       _coordinate(frame, lat, where, "latitude"),
                       _coordinate(frame, lon, where, "longitude"), z, mission_type)
    return _checked(item, where)


def read_fence_points(text: str, name: str = "<fence>") -> tuple[MissionItem, ...]:
    """MAVProxy's "LAT LON" fence file: return point, polygon, first vertex repeated."""
    points = [(where, _number(w[0], where, "latitude"), _number(w[1], where, "longitude"))
              for where, w in _point_lines(text, name, 2, "LAT LON")]
    if len(points) < 5:
        raise MissionFileError(f"{name}: {len(points)} points: a fence point list needs the "
                               "return point, at least 3 vertices and the first vertex again")
    vertices = points[1:-1]
    (_, lat_first, lon_first), (where_last, lat_last, lon_last) = points[1], points[-1]
    if (lat_first, lon_first) != (lat_last, lon_last):
        raise MissionFileError(f"{where_last}: the last point must repeat the first vertex "
                               f"({lat_first:g} {lon_first:g}) to close the polygon")
    where, lat, lon = points[0]
    items = [_position_item(0, FRAME_GLOBAL, FENCE_RETURN_POINT, lat, lon, where,
                            nav.MISSION_TYPE_FENCE)]
    for seq, (where, lat, lon) in enumerate(vertices, 1):
        items.append(_position_item(seq, FRAME_GLOBAL, nav.NAV_FENCE_POLYGON_VERTEX_INCLUSION,
                                    lat, lon, where, nav.MISSION_TYPE_FENCE, len(vertices)))
    return tuple(items)


def read_rally_lines(text: str, name: str = "<rally>") -> tuple[MissionItem, ...]:
    """MAVProxy's "RALLY LAT LON ALT BREAK_ALT LAND_DIR FLAGS" file."""
    items = []
    for where, words in _point_lines(text, name, 7, "RALLY LAT LON ALT BREAK_ALT LAND_DIR FLAGS"):
        if words[0].upper() != "RALLY":
            raise MissionFileError(f"{where}: expected a RALLY line, found {words[0]!r}")
        lat, lon, alt = (_number(w, where, f) for w, f in zip(words[1:4], ("latitude",
                                                                           "longitude", "ALT")))
        items.append(_position_item(len(items), FRAME_RELATIVE_ALT, nav.NAV_RALLY_POINT, lat,
                                    lon, where, nav.MISSION_TYPE_RALLY, z=alt))
    return tuple(items)


# ---------------------------------------------------------------------- .plan
def _get(obj: dict, key: str, kind, where: str, default=None):
    value = obj.get(key, default)
    if value is None and default is None and key not in obj:
        raise MissionFileError(f"{where}: {key} missing")
    if kind is float:
        ok = isinstance(value, (int, float)) and not isinstance(value, bool)
    elif kind is int:
        ok = isinstance(value, int) and not isinstance(value, bool)
    else:
        ok = isinstance(value, kind)
    if not ok:
        raise MissionFileError(f"{where}: {key}: {value!r} is not {_KIND_NAMES[kind]}")
    return value


_KIND_NAMES = {float: "a number", int: "an integer", bool: "true or false", list: "a list",
               dict: "an object", str: "a string"}


def _json_number(value, where: str) -> float:
    if value is None:
        return math.nan
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise MissionFileError(f"{where}: {value!r} is not a number or null")
    return float(value)


def _lat_lon(point, where: str, length: tuple[int, ...] = (2, 3)) -> tuple[float, float]:
    if not isinstance(point, list) or len(point) not in length:
        raise MissionFileError(f"{where}: {point!r} is not [latitude, longitude"
                               f"{', altitude' if 3 in length else ''}]")
    return (_json_number(point[0], f"{where}[0] (latitude)"),
            _json_number(point[1], f"{where}[1] (longitude)"))


def _version(section: dict, expected: int, where: str) -> None:
    version = section.get("version")
    if version != expected:
        raise MissionFileError(f"{where}.version: {version!r} not supported (expected "
                               f"{expected})")


def read_plan_json(text: str, name: str = "<plan>") -> MissionPlan:
    """A QGroundControl .plan: its mission, geofence and rally points."""
    try:
        root = json.loads(text)
    except json.JSONDecodeError as exc:
        raise MissionFileError(f"{name}:{exc.lineno}: not valid JSON: {exc.msg} "
                               f"(column {exc.colno})") from None
    if not isinstance(root, dict) or root.get("fileType") != "Plan":
        raise MissionFileError(f"{name}: fileType: not a QGroundControl plan "
                               "(expected \"fileType\": \"Plan\")")
    _version(root, PLAN_VERSION, name)
    mission = _plan_mission(_get(root, "mission", dict, name, {}), f"{name}: mission")
    fence = _plan_fence(_get(root, "geoFence", dict, name, {}), f"{name}: geoFence")
    rally = _plan_rally(_get(root, "rallyPoints", dict, name, {}), f"{name}: rallyPoints")
    return MissionPlan(mission, fence, rally)


def _objects(entries: list, where: str):
    """(where, entry) of each JSON object of a list."""
    for index, entry in enumerate(entries):
        at = f"{where}[{index}]"
        if not isinstance(entry, dict):
            raise MissionFileError(f"{at}: {entry!r} is not an object")
        yield at, entry


def _simple_items(entries: list, where: str):
    """(where, SimpleItem dict) of every item, complex items expanded."""
    for at, entry in _objects(entries, f"{where}.items"):
        kind = entry.get("type")
        if kind == "SimpleItem":
            yield at, entry
        elif kind == "ComplexItem":
            complex_type = entry.get("complexItemType")
            if complex_type not in TRANSECT_ITEMS:
                raise MissionFileError(f"{at}: complexItemType {complex_type!r} not supported "
                                       f"(supported: {', '.join(TRANSECT_ITEMS)})")
            transect = _get(entry, "TransectStyleComplexItem", dict, at)
            inner = _get(transect, "Items", list, f"{at}.TransectStyleComplexItem")
            for sub, item in enumerate(inner):
                sub_at = f"{at}.TransectStyleComplexItem.Items[{sub}]"
                if not isinstance(item, dict) or item.get("type") != "SimpleItem":
                    raise MissionFileError(f"{sub_at}: not a SimpleItem")
                yield sub_at, item
        else:
            raise MissionFileError(f"{at}: type {kind!r}: expected SimpleItem or ComplexItem")


def _plan_mission(section: dict, where: str) -> tuple[MissionItem, ...]:
    entries = _get(section, "items", list, where, [])
    if not entries and "plannedHomePosition" not in section:
        return ()
    _version(section, PLAN_MISSION_VERSION, where)
    home = section.get("plannedHomePosition")
    if home is None:
        raise MissionFileError(f"{where}: plannedHomePosition missing (item 0 is home)")
    lat, lon = _lat_lon(home, f"{where}.plannedHomePosition", (3,))
    at = f"{where}.plannedHomePosition"
    alt = _json_number(home[2], f"{at}[2] (altitude)")
    parsed = [(at, MissionItem(0, FRAME_GLOBAL, nav.NAV_WAYPOINT, 0, 1, 0.0, 0.0, 0.0, 0.0,
                               _coordinate(FRAME_GLOBAL, lat, at, "latitude"),
                               _coordinate(FRAME_GLOBAL, lon, at, "longitude"), alt))]
    jump_ids: dict[int, int] = {}
    for at, entry in _simple_items(entries, where):
        seq = len(parsed)
        command = _get(entry, "command", int, at)
        frame = _get(entry, "frame", int, at)
        auto = _get(entry, "autoContinue", bool, at, True)
        params = _get(entry, "params", list, at)
        if len(params) != 7:
            raise MissionFileError(f"{at}.params: {len(params)} values, expected 7")
        p = [_json_number(v, f"{at}.params[{i}]") for i, v in enumerate(params)]
        if "doJumpId" in entry:
            jump_ids[_get(entry, "doJumpId", int, at)] = seq
        error = item_check.check_frame(frame)
        if error is not None:
            raise MissionFileError(f"{at}.frame: {error.reason}")
        x = _coordinate(frame, p[4], at, "params[4] (latitude)")
        y = _coordinate(frame, p[5], at, "params[5] (longitude)")
        parsed.append((at, MissionItem(seq, frame, command, 0, int(auto), p[0], p[1], p[2],
                                       p[3], x, y, p[6])))
    items = []
    for at, item in parsed:
        if item.command == nav.DO_JUMP:
            target = item.param1
            if not (math.isfinite(target) and int(target) in jump_ids):
                raise MissionFileError(f"{at}.params[0]: DO_JUMP to doJumpId {target!r}: "
                                       "no such item")
            item = replace(item, param1=float(jump_ids[int(target)]))
        items.append(_checked(item, at))
    return tuple(items)


def _plan_fence(section: dict, where: str) -> tuple[MissionItem, ...]:
    polygons = _get(section, "polygons", list, where, [])
    circles = _get(section, "circles", list, where, [])
    ret = section.get("breachReturn")
    if not (polygons or circles or ret):
        return ()
    _version(section, PLAN_FENCE_VERSION, where)
    items: list[MissionItem] = []
    kind = nav.MISSION_TYPE_FENCE
    if ret:
        lat, lon = _lat_lon(ret, f"{where}.breachReturn")
        items.append(_position_item(0, FRAME_GLOBAL, FENCE_RETURN_POINT, lat, lon,
                                    f"{where}.breachReturn", kind))
    for at, polygon in _objects(polygons, f"{where}.polygons"):
        inclusion = _get(polygon, "inclusion", bool, at, True)
        vertices = _get(polygon, "polygon", list, at)
        if len(vertices) < 3:
            raise MissionFileError(f"{at}.polygon: {len(vertices)} vertices, at least 3 needed")
        for v, point in enumerate(vertices):
            lat, lon = _lat_lon(point, f"{at}.polygon[{v}]", (2,))
            items.append(_position_item(len(items), FRAME_GLOBAL, POLYGON_COMMANDS[inclusion],
                                        lat, lon, f"{at}.polygon[{v}]", kind, len(vertices)))
    for at, circle in _objects(circles, f"{where}.circles"):
        inclusion = _get(circle, "inclusion", bool, at, True)
        geometry = _get(circle, "circle", dict, at)
        lat, lon = _lat_lon(geometry.get("center"), f"{at}.circle.center", (2,))
        radius = _json_number(geometry.get("radius"), f"{at}.circle.radius")
        if not (math.isfinite(radius) and radius > 0.0):
            raise MissionFileError(f"{at}.circle.radius: {radius!r} m: must be positive")
        items.append(_position_item(len(items), FRAME_GLOBAL, CIRCLE_COMMANDS[inclusion], lat,
                                    lon, f"{at}.circle", kind, radius))
    return tuple(items)


def _plan_rally(section: dict, where: str) -> tuple[MissionItem, ...]:
    points = _get(section, "points", list, where, [])
    if not points:
        return ()
    _version(section, PLAN_RALLY_VERSION, where)
    items = []
    for index, point in enumerate(points):
        at = f"{where}.points[{index}]"
        lat, lon = _lat_lon(point, at, (3,))
        alt = _json_number(point[2], f"{at}[2] (altitude)")
        items.append(_position_item(index, FRAME_RELATIVE_ALT, nav.NAV_RALLY_POINT, lat, lon,
                                    at, nav.MISSION_TYPE_RALLY, z=alt))
    return tuple(items)


# ====================================================================== writing
def _num(value: float) -> str:
    return "nan" if math.isnan(value) else f"{value:.9g}"


def _xy_text(frame: int, value: int) -> str:
    if frame in nav.GLOBAL_FRAMES:
        return f"{item_check.coordinate_float(frame, value):.7f}"
    return str(value)


def write_wpl(items) -> str:
    """QGC WPL 110 text of ``items`` (a mission, a fence or rally points)."""
    lines = [WPL_HEADER]
    for i in items:
        lines.append("\t".join([
            str(i.seq), str(i.current), str(i.frame), str(i.command),
            _num(i.param1), _num(i.param2), _num(i.param3), _num(i.param4),
            _xy_text(i.frame, i.x), _xy_text(i.frame, i.y), _num(i.z), str(i.autocontinue)]))
    return "\n".join(lines) + "\n"


def _json_value(value: float):
    return None if math.isnan(value) else value


def _plan_item(item: MissionItem) -> dict:
    xy = [item_check.coordinate_float(item.frame, v) for v in (item.x, item.y)]
    params = [item.param1, item.param2, item.param3, item.param4, *xy, item.z]
    return {"autoContinue": bool(item.autocontinue), "command": item.command,
            "doJumpId": item.seq, "frame": item.frame,
            "params": [_json_value(v) for v in params], "type": "SimpleItem"}


def _plan_geofence(fence) -> dict:
    polygons, circles, breach_return, i = [], [], None, 0
    fence = list(fence)
    while i < len(fence):
        item = fence[i]
        lat_lon = [item.lat_deg, item.lon_deg]
        if item.command == FENCE_RETURN_POINT:
            breach_return = lat_lon + [_json_value(item.z)]
            i += 1
        elif item.command in CIRCLE_COMMANDS.values():
            circles.append({"circle": {"center": lat_lon, "radius": item.param1},
                            "inclusion": item.command == nav.NAV_FENCE_CIRCLE_INCLUSION,
                            "version": 1})
            i += 1
        else:
            count = max(1, int(item.param1)) if math.isfinite(item.param1) else 1
            run = fence[i:i + count]
            polygons.append({"inclusion": item.command == nav.NAV_FENCE_POLYGON_VERTEX_INCLUSION,
                             "polygon": [[v.lat_deg, v.lon_deg] for v in run], "version": 1})
            i += len(run)
    section = {"circles": circles, "polygons": polygons, "version": PLAN_FENCE_VERSION}
    if breach_return is not None:
        section["breachReturn"] = breach_return
    return section


def write_plan(plan: MissionPlan) -> str:
    """A QGroundControl .plan of ``plan`` (item 0 of the mission is its plannedHomePosition)."""
    mission: dict = {"cruiseSpeed": 15, "firmwareType": FIRMWARE_ARDUPILOT, "hoverSpeed": 5,
                     "items": [_plan_item(i) for i in plan.mission[1:]],
                     "vehicleType": VEHICLE_SURFACE_BOAT, "version": PLAN_MISSION_VERSION}
    if plan.mission:
        home = plan.mission[0]
        mission["plannedHomePosition"] = [home.lat_deg, home.lon_deg, _json_value(home.z)]
    root = {"fileType": "Plan", "geoFence": _plan_geofence(plan.fence),
            "groundStation": "usv-autopilot", "mission": mission,
            "rallyPoints": {"points": [[i.lat_deg, i.lon_deg, _json_value(i.z)]
                                       for i in plan.rally], "version": PLAN_RALLY_VERSION},
            "version": PLAN_VERSION}
    return json.dumps(root, indent=4) + "\n"


def save(path: str | os.PathLike, plan: MissionPlan, mission_type: int | None = None) -> None:
    """``.plan`` (the whole plan) by its suffix, else QGC WPL 110 of one list (``mission_type``,
    default the mission)."""
    if str(path).endswith(".plan"):
        text = write_plan(plan)
    else:
        text = write_wpl(plan.of_type(nav.MISSION_TYPE_MISSION if mission_type is None
                                      else mission_type))
    Path(path).write_text(text)
