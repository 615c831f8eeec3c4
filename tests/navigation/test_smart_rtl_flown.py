"""Smart RTL on the lockstep SITL through the Autopilot's commands: the fence action, the
fallback to RTL, and the trail recorded in every mode (short runs)."""
import pytest

from apps.sitl_main import build_sitl_stack
from autopilot.modes import ModeNumber
from autopilot.navigation import items as it
from autopilot.navigation.fence import FENCE_ACTION_SMART_RTL
from trials.missions import polygon_fence, waypoints


@pytest.fixture
def boat():
    stack, sitl = build_sitl_stack()
    stack.run(1.0)
    yield stack, sitl, stack.autopilot
    stack.close()


def breach_ahead(stack, sitl, ap, **params):
    """A mission north into an exclusion square 40 m ahead, FENCE_ACTION Smart RTL."""
    stack.params.set_many({"FENCE_ENABLE": 1, "FENCE_ACTION": FENCE_ACTION_SMART_RTL, **params})
    land = polygon_fence(sitl.frame, [(40.0, -20.0), (60.0, -20.0), (60.0, 20.0), (40.0, 20.0)],
                         it.NAV_FENCE_POLYGON_VERTEX_EXCLUSION)
    assert ap.nav.upload_fence(land)[0]
    assert ap.arm()[0]
    assert ap.upload_mission(waypoints(sitl.frame, [(20.0, 0.0), (20.0, 10.0), (80.0, 10.0)],
                                       speed_m_s=1.5))[0]
    assert ap.set_mode(ModeNumber.AUTO)[0]
    stack.run(60.0)


def test_a_fence_breach_with_fence_action_3_retraces_the_way_in(boat):
    stack, sitl, ap = boat
    breach_ahead(stack, sitl, ap)
    modes = [e.detail for e in ap.events if e.kind == "mode"]
    assert "AUTO -> SMART_RTL (fence breach)" in modes
    assert any(e.kind == "fence" and e.detail.endswith("-> SMART_RTL") for e in ap.events)
    assert ap.mode == ModeNumber.SMART_RTL
    stack.run(160.0)          # (the trail back has about a hundred metres of short legs at <= 1 m/s)
    assert ap.active.arrived and abs(sitl.truth.north_m) < 6.0 and abs(sitl.truth.east_m) < 6.0
    assert "reached destination" in [e.detail for e in ap.events]


def test_without_a_trail_the_fence_action_falls_back_to_rtl(boat):
    stack, sitl, ap = boat
    breach_ahead(stack, sitl, ap, SRTL_POINTS=0)
    modes = [e.detail for e in ap.events if e.kind == "mode"]
    i = modes.index("AUTO -> SMART_RTL (fence breach)")
    assert modes[i + 1] == "SMART_RTL -> RTL (SmartRTL unusable: disabled (SRTL_POINTS 0))"
    assert ap.mode == ModeNumber.RTL
