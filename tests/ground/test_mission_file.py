"""Mission files: QGC WPL 110, MAVProxy fence lists and QGroundControl .plan, read and written."""
import dataclasses
import json
import math

import pytest
from pymavlink import mavwp

from autopilot.navigation import items as nav
from ground import mission_file
from ground.dialect import mavlink2 as mav
from ground.mission_file import MissionFileError, MissionPlan

HOME = (26.0585060, -80.1140100)

MISSION_PLANNER = """QGC WPL 110
0\t1\t0\t16\t0\t0\t0\t0\t26.058506\t-80.114010\t0.000000\t1
1\t0\t3\t16\t0.000000\t2.000000\t0.000000\t0.000000\t26.0590000\t-80.1140100\t0.000000\t1
2\t0\t2\t178\t1\t1.5\t-1\t0\t0\t0\t0\t1
3\t0\t3\t16\t5\t0\t0\t0\t26.0590000\t-80.1135000\t0\t1
4\t0\t2\t177\t1\t2\t0\t0\t0\t0\t0\t1
5\t0\t3\t20\t0\t0\t0\t0\t0\t0\t0\t1
"""


def test_mission_planner_waypoints_file_becomes_mission_items():
    plan = mission_file.parse(MISSION_PLANNER, "survey.waypoints")
    assert plan.fence == () and plan.rally == ()
    items = plan.mission
    assert [i.seq for i in items] == list(range(6))
    assert [i.command for i in items] == [16, 16, 178, 16, 177, 20]
    assert (items[0].x, items[0].y) == (260585060, -801140100)
    assert (items[3].lat_deg, items[3].lon_deg) == pytest.approx((26.059, -80.1135))
    assert items[1].param2 == 2.0 and items[3].param1 == 5.0
    assert (items[2].frame, items[2].param2) == (mav.MAV_FRAME_MISSION, 1.5)
    assert (items[4].param1, items[4].param2) == (1.0, 2.0)      # DO_JUMP to 1, twice
    assert all(i.mission_type == nav.MISSION_TYPE_MISSION for i in items)


def test_wpl_round_trip_and_nan_params_stay_unused():
    items = mission_file.parse(MISSION_PLANNER).mission
    items = (items[0], dataclasses.replace(items[1], param1=math.nan)) + items[2:]
    again = mission_file.parse(mission_file.write_wpl(items)).mission
    assert [fields(a) for a in again] == [fields(b) for b in items]
    assert math.isnan(again[1].param1)


def fields(item):
    """Every field of an item, NaN left out (NaN != NaN)."""
    return [v for v in dataclasses.astuple(item) if v == v]


def test_files_written_by_pymavlink_read_and_ours_load_in_mavproxys_loader(tmp_path):
    loader = mavwp.MAVWPLoader()
    path = tmp_path / "mp.txt"
    path.write_text(MISSION_PLANNER)
    assert loader.load(str(path)) == 6
    saved = tmp_path / "saved.txt"
    loader.save(str(saved))                         # MAVProxy's own writer ("wp save")
    ours = mission_file.load(saved).mission
    assert [i.command for i in ours] == [16, 16, 178, 16, 177, 20]
    assert ours[3].lat_deg == pytest.approx(26.059, abs=1e-6)
    back = tmp_path / "back.waypoints"
    mission_file.save(back, MissionPlan(mission=ours))
    loader2 = mavwp.MAVWPLoader()
    assert loader2.load(str(back)) == 6
    assert loader2.wp(3).x == pytest.approx(26.059, abs=1e-7)


def test_mavproxy_fence_point_list_is_a_return_point_and_one_inclusion_polygon(tmp_path):
    path = tmp_path / "fence.txt"
    path.write_text("# MAVProxy fence\n26.0585 -80.1140\n26.0580 -80.1150\n26.0595 -80.1150\n"
                    "26.0595 -80.1130\n26.0580 -80.1130\n26.0580 -80.1150\n")
    fence = mission_file.load(path).fence
    assert [i.command for i in fence] == [5000, 5001, 5001, 5001, 5001]
    assert [i.param1 for i in fence[1:]] == [4.0] * 4
    assert [i.seq for i in fence] == list(range(5))
    assert all(i.mission_type == nav.MISSION_TYPE_FENCE for i in fence)
    assert fence[2].lat_deg == pytest.approx(26.0595)


def test_wpl_fence_and_rally_files_are_typed_by_their_commands():
    fence_text = ("QGC WPL 110\n"
                  + "".join(f"{i}\t0\t0\t5001\t3\t0\t0\t0\t{lat}\t{lon}\t0\t1\n"
                            for i, (lat, lon) in enumerate([(26.05, -80.12), (26.07, -80.12),
                                                            (26.06, -80.10)]))
                  + "3\t0\t0\t5004\t15\t0\t0\t0\t26.06\t-80.11\t0\t1\n")
    fence = mission_file.parse(fence_text).fence
    assert [i.command for i in fence] == [5001, 5001, 5001, 5004]
    assert fence[3].param1 == 15.0
    rally = mission_file.parse("RALLY 26.06 -80.11 10 0 0 0\nRALLY 26.07 -80.11 10 0 0 0\n").rally
    assert [(i.command, i.seq, i.mission_type) for i in rally] == [(5100, 0, 2), (5100, 1, 2)]


def qgc_plan():
    return {
        "fileType": "Plan", "groundStation": "QGroundControl", "version": 1,
        "mission": {
            "version": 2, "firmwareType": 3, "vehicleType": 11, "cruiseSpeed": 15,
            "hoverSpeed": 5, "plannedHomePosition": [HOME[0], HOME[1], 0],
            "items": [
                {"type": "SimpleItem", "command": 16, "frame": 3, "autoContinue": True,
                 "doJumpId": 1, "params": [0, 0, 0, None, 26.0590, -80.1140, 0]},
                {"type": "ComplexItem", "complexItemType": "survey", "version": 5,
                 "TransectStyleComplexItem": {"Items": [
                     {"type": "SimpleItem", "command": 16, "frame": 3, "autoContinue": True,
                      "doJumpId": 2, "params": [0, 0, 0, None, 26.0591, -80.1139, 0]},
                     {"type": "SimpleItem", "command": 16, "frame": 3, "autoContinue": True,
                      "doJumpId": 3, "params": [0, 0, 0, None, 26.0591, -80.1135, 0]}]}},
                {"type": "SimpleItem", "command": 177, "frame": 2, "autoContinue": True,
                 "doJumpId": 4, "params": [2, 1, 0, 0, 0, 0, 0]},
                {"type": "SimpleItem", "command": 20, "frame": 2, "autoContinue": True,
                 "doJumpId": 5, "params": [None, None, None, None, 0, 0, 0]},
            ]},
        "geoFence": {"version": 2, "polygons": [
            {"inclusion": True, "version": 1, "polygon": [[26.057, -80.116], [26.061, -80.116],
                                                         [26.061, -80.112], [26.057, -80.112]]}],
            "circles": [{"inclusion": False, "version": 1,
                         "circle": {"center": [26.0588, -80.1138], "radius": 12.5}}]},
        "rallyPoints": {"version": 2, "points": [[26.0586, -80.1141, 5]]},
    }


def test_qgc_plan_mission_fence_and_rally():
    plan = mission_file.parse(json.dumps(qgc_plan()), "trip.plan")
    m = plan.mission
    assert [i.command for i in m] == [16, 16, 16, 16, 177, 20]
    assert (m[0].lat_deg, m[0].lon_deg) == pytest.approx(HOME)       # plannedHomePosition
    assert m[3].lon_deg == pytest.approx(-80.1135)                    # from the survey
    assert m[4].param1 == 2.0            # doJumpId 2 is the first survey item: seq 2
    assert math.isnan(m[1].param4) and math.isnan(m[5].param1)        # JSON null: unused
    f = plan.fence
    assert [i.command for i in f] == [5001] * 4 + [5004]
    assert [i.param1 for i in f] == [4.0] * 4 + [12.5]
    assert all(i.mission_type == nav.MISSION_TYPE_FENCE for i in f)
    assert [(i.command, i.frame, i.z) for i in plan.rally] == [(5100, 3, 5.0)]


def test_plan_round_trip_through_our_writer():
    plan = mission_file.parse(json.dumps(qgc_plan()))
    again = mission_file.parse(mission_file.write_plan(plan))
    for a, b in zip(again.mission + again.fence + again.rally,
                    plan.mission + plan.fence + plan.rally, strict=True):
        assert fields(a) == fields(b)


@pytest.mark.parametrize("text, expected", [
    ("QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t26.0\t-80.0\t0\t1\n"
     "1\t0\t3\t16\t0\t0\t0\t0\tnan\t-80.0\t0\t1\n", "m.txt:3: x (latitude): nan"),
    ("QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t26.0\t-80.0\t0\n",
     "m.txt:2: 11 columns, expected 12"),
    ("QGC WPL 110\n0\t1\t99\t16\t0\t0\t0\t0\t26.0\t-80.0\t0\t1\n", "m.txt:2: frame: frame 99"),
    ("QGC WPL 110\n0\t1\t1\t16\t0\t0\t0\t0\t26.0\t-80.0\t0\t1\n", "LOCAL_NED) not supported"),
    ("QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t95.0\t-80.0\t0\t1\n",
     "m.txt:2: x (latitude): latitude 95 deg outside +-90"),
    ("QGC WPL 110\n0\t1\t0\t16\tinf\t0\t0\t0\t26.0\t-80.0\t0\t1\n", "m.txt:2: param1: param1 inf"),
    ("QGC WPL 110\n0\t1\t0\t60000\t0\t0\t0\t0\t26.0\t-80.0\t0\t1\n",
     "m.txt:2: command: command 60000 is not a MAV_CMD"),
    ("QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t26.0\t-80.0\t0\t1\n"
     "2\t0\t0\t16\t0\t0\t0\t0\t26\t-80\t0\t1\n",
     "m.txt:3: INDEX 2, expected 1"),
    ("QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t26.0\tx80.0\t0\t1\n",
     "m.txt:2: y (longitude): 'x80.0' is not a number"),
    ("QGC WPL 100\n", "m.txt:1: header 'QGC WPL 100'"),
    ("QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t26.0\t-80.0\t0\t1\n"
     "1\t0\t0\t5001\t3\t0\t0\t0\t26\t-80\t0\t1\n",
     "5001) is not a mission item"),
    ("26.0 -80.0\n26.1 -80.1\n26.2 -80.1\n", "3 points"),
    ("hello\n", "not a mission file"),
    ("", "empty file"),
])
def test_bad_files_name_file_line_and_field(text, expected):
    with pytest.raises(MissionFileError) as info:
        mission_file.parse(text, "m.txt")
    assert expected in str(info.value)


@pytest.mark.parametrize("change, expected", [
    (lambda p: p["mission"].pop("plannedHomePosition"), "plannedHomePosition missing"),
    (lambda p: p["mission"]["items"][0]["params"].__setitem__(4, "26.1"),
     "mission.items[0].params[4]: '26.1' is not a number"),
    (lambda p: p["mission"]["items"][2]["params"].__setitem__(0, 42),
     "mission.items[2].params[0]: DO_JUMP to doJumpId 42"),
    (lambda p: p["mission"]["items"][0].pop("command"), "mission.items[0]: command missing"),
    (lambda p: p["mission"]["items"][0].__setitem__("frame", 99), "items[0].frame: frame 99"),
    (lambda p: p["mission"]["items"][1].__setitem__("complexItemType", "StructureScan"),
     "complexItemType 'StructureScan' not supported"),
    (lambda p: p["geoFence"]["circles"][0]["circle"].__setitem__("radius", -3),
     "circles[0].circle.radius: -3.0 m: must be positive"),
    (lambda p: p["geoFence"]["polygons"][0]["polygon"].pop(), None),
    (lambda p: p["rallyPoints"]["points"][0].__setitem__(0, 91.0), "latitude 91 deg"),
    (lambda p: p.__setitem__("fileType", "Mission"), "not a QGroundControl plan"),
])
def test_bad_plans_name_the_item_and_field(change, expected):
    plan = qgc_plan()
    change(plan)
    if expected is None:                  # three vertices still make a polygon
        assert len(mission_file.parse(json.dumps(plan)).fence) == 4
        return
    with pytest.raises(MissionFileError) as info:
        mission_file.parse(json.dumps(plan), "trip.plan")
    assert expected in str(info.value) and "trip.plan" in str(info.value)


def test_unreadable_and_binary_files(tmp_path):
    with pytest.raises(MissionFileError, match="cannot read"):
        mission_file.load(tmp_path / "absent.plan")
    binary = tmp_path / "bin.waypoints"
    binary.write_bytes(b"QGC WPL 110\n\xff\xfe")
    with pytest.raises(MissionFileError, match="not a text file"):
        mission_file.load(binary)
    bad_json = tmp_path / "bad.plan"
    bad_json.write_text('{"fileType": "Plan",\n "version": 1,,}')
    with pytest.raises(MissionFileError, match=r"bad.plan:2: not valid JSON"):
        mission_file.load(bad_json)
