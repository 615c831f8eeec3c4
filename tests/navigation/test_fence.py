"""Geofence geometry in the local frame: polygons (concave too), circles, inclusion/exclusion."""
import pytest

from autopilot.navigation import items as it
from autopilot.navigation.fence import (NAV_FENCE_RETURN_POINT, FenceSet, polygon_contains,
                                        polygon_boundary_distance)
from autopilot.navigation.items import make_item
from autopilot.navigation.mission import MissionError
from hal.geodesy import LocalFrame

# a "U": concave, the notch open to the north between east 10 and 20
U_SHAPE = [(0.0, 0.0), (30.0, 0.0), (30.0, 10.0), (10.0, 10.0), (10.0, 20.0), (30.0, 20.0),
           (30.0, 30.0), (0.0, 30.0)]


def fence_items(frame, vertices_ne, command=it.NAV_FENCE_POLYGON_VERTEX_INCLUSION, start=0):
    out = []
    for i, (n, e) in enumerate(vertices_ne):
        lat, lon, _ = frame.to_geodetic(n, e)
        out.append(make_item(start + i, command, lat, lon, param1=len(vertices_ne),
                             mission_type=it.MISSION_TYPE_FENCE))
    return out


def test_concave_polygon_contains():
    assert polygon_contains(U_SHAPE, 5.0, 15.0)          # the base of the U
    assert polygon_contains(U_SHAPE, 25.0, 5.0)          # a prong
    assert not polygon_contains(U_SHAPE, 25.0, 15.0)     # in the notch
    assert not polygon_contains(U_SHAPE, 35.0, 5.0)
    assert polygon_boundary_distance(U_SHAPE, 25.0, 15.0) == pytest.approx(5.0)


def test_inclusion_and_exclusion_clearance_in_the_local_frame():
    frame = LocalFrame(26.0585, -80.1140)
    square = [(-60.0, -60.0), (60.0, -60.0), (60.0, 60.0), (-60.0, 60.0)]
    island = [(10.0, 10.0), (20.0, 10.0), (20.0, 20.0), (10.0, 20.0)]
    items = fence_items(frame, square)
    items += fence_items(frame, island, it.NAV_FENCE_POLYGON_VERTEX_EXCLUSION, start=len(items))
    fence = FenceSet.from_items(items).local(frame)
    assert fence.clearance(0.0, 0.0)[0] == pytest.approx(10.0 * 2 ** 0.5, abs=0.01)
    assert fence.clearance(15.0, 15.0) == (pytest.approx(-5.0, abs=0.01), "exclusion polygon (fence item 4)")
    assert fence.clearance(70.0, 0.0) == (pytest.approx(-10.0, abs=0.01), "inclusion polygon (fence item 0)")
    assert fence.clearance(55.0, 0.0)[0] == pytest.approx(5.0, abs=0.01)


def test_circles_and_the_return_point():
    frame = LocalFrame(26.0585, -80.1140)
    lat, lon, _ = frame.to_geodetic(100.0, 0.0)
    items = [make_item(0, it.NAV_FENCE_CIRCLE_INCLUSION, *frame.to_geodetic(0.0, 0.0)[:2], param1=200.0,
                       mission_type=it.MISSION_TYPE_FENCE),
             make_item(1, it.NAV_FENCE_CIRCLE_EXCLUSION, lat, lon, param1=20.0,
                       mission_type=it.MISSION_TYPE_FENCE),
             make_item(2, NAV_FENCE_RETURN_POINT, lat, lon, mission_type=it.MISSION_TYPE_FENCE)]
    fence = FenceSet.from_items(items).local(frame)
    assert fence.clearance(100.0, 5.0) == (pytest.approx(-15.0, abs=0.01), "exclusion circle (fence item 1)")
    assert fence.clearance(0.0, 190.0)[0] == pytest.approx(10.0, abs=0.01)
    assert fence.clearance(0.0, 210.0)[0] == pytest.approx(-10.0, abs=0.01)


def test_a_fence_across_the_antimeridian_is_a_square_in_metres():
    frame = LocalFrame(-17.0, 179.9995)                  # Fiji: +-60 m reaches past 180 deg
    square = [(-60.0, -60.0), (60.0, -60.0), (60.0, 60.0), (-60.0, 60.0)]
    items = fence_items(frame, square)
    assert any(item.y < 0 for item in items) and any(item.y > 0 for item in items)   # both sides
    fence = FenceSet.from_items(items).local(frame)
    assert fence.clearance(0.0, 0.0)[0] == pytest.approx(60.0, abs=0.01)
    assert fence.clearance(0.0, 59.0)[0] == pytest.approx(1.0, abs=0.01)
    assert fence.clearance(0.0, 61.0)[0] == pytest.approx(-1.0, abs=0.01)


@pytest.mark.parametrize("mutate, message", [
    (lambda items: items[:2], "incomplete"),
    (lambda items: [items[0].__class__(**{**_fields(items[0]), "param1": 2.0})] + items[1:], "vertex count"),
    (lambda items: items + [make_item(4, 16, 26.0, -80.0, mission_type=it.MISSION_TYPE_FENCE)], "not a fence"),
    (lambda items: items + [make_item(4, it.NAV_FENCE_CIRCLE_INCLUSION, 26.0, -80.0, param1=-5.0,
                                      mission_type=it.MISSION_TYPE_FENCE)], "radius"),
])
def test_bad_fences_are_refused(mutate, message):
    frame = LocalFrame(26.0, -80.0)
    items = fence_items(frame, [(0.0, 0.0), (10.0, 0.0), (10.0, 10.0), (0.0, 10.0)])
    with pytest.raises(MissionError, match=message):
        FenceSet.from_items(mutate(items))


def _fields(item):
    return {name: getattr(item, name) for name in item.__dataclass_fields__}
