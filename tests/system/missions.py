"""Small missions and fences around the simulator's start, written by MAVProxy's own loader."""
from __future__ import annotations

from pymavlink import mavutil, mavwp

from hal.geodesy import LocalFrame

SITL_START = (26.058506, -80.114010)     # the simulator's start position (home), heading north


def offset(north_m: float, east_m: float) -> tuple[float, float]:
    lat, lon, _ = LocalFrame(*SITL_START).to_geodetic(north_m, east_m)
    return lat, lon


def write_mission(path, north_east_m) -> int:
    """A QGC WPL 110 file (pymavlink's writer, as MAVProxy's ``wp save``): home, then a
    NAV_WAYPOINT at each (north, east); returns the number of items."""
    loader = mavwp.MAVWPLoader()
    mav = mavutil.mavlink
    points = [SITL_START] + [offset(n, e) for n, e in north_east_m]
    for seq, (lat, lon) in enumerate(points):
        loader.add(mav.MAVLink_mission_item_message(
            1, 1, seq, mav.MAV_FRAME_GLOBAL if seq == 0 else mav.MAV_FRAME_GLOBAL_RELATIVE_ALT,
            mav.MAV_CMD_NAV_WAYPOINT, int(seq == 0), 1, 0, 0, 0, 0, lat, lon, 0.0))
    loader.save(str(path))
    return loader.count()


def write_fence_points(path, half_side_m: float) -> None:
    """MAVProxy's LAT LON fence file: return point (home), a square around home, closed."""
    corners = [(-half_side_m, -half_side_m), (half_side_m, -half_side_m),
               (half_side_m, half_side_m), (-half_side_m, half_side_m)]
    points = [SITL_START] + [offset(n, e) for n, e in corners] + [offset(*corners[0])]
    path.write_text("".join(f"{lat:.7f} {lon:.7f}\n" for lat, lon in points))


def square_mission_and_fence(directory) -> tuple:
    """(mission file, its item count, fence file): three 20 m legs and a 200 m fence square."""
    mission = directory / "square.waypoints"
    count = write_mission(mission, [(20, 0), (20, 20), (0, 20)])
    fence = directory / "fence.txt"
    write_fence_points(fence, 100.0)
    return mission, count, fence
