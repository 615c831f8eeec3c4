"""SMART_RTL alone, against the small fake vehicle (tests/modes/context.py): the trail flown back."""
from __future__ import annotations

import math

import pytest

from autopilot.modes.base import Setpoint
from autopilot.modes.hold import Hold
from autopilot.modes.rtl import Rtl
from autopilot.modes.smart_rtl import SmartRtl
from tests.modes.context import FakeContext

TRAIL = [(0.0, 0.0), (0.0, 30.0), (30.0, 30.0)]      # home, 30 m east, then 30 m north


@pytest.fixture
def ctx():
    return FakeContext()


def lay(ctx: FakeContext, points) -> None:
    """The boat goes through ``points`` (armed), the trail records them."""
    for k, (n, e) in enumerate(points):
        state = ctx.at(float(k), n, e)
        ctx.nav.trail.record(ctx.t, state, True)


def target(ctx: FakeContext) -> tuple[float, float]:
    leg = ctx.nav.follower.leg
    return round(leg.bn, 6), round(leg.be, 6)


def test_it_flies_the_trail_backwards_leg_by_leg_then_keeps_station_at_home(ctx):
    lay(ctx, TRAIL)
    mode = SmartRtl(ctx.params)
    assert mode.enter(ctx) == (True, "")
    assert mode.describe() == "home along the trail: 3 points, 60 m"
    mode.update(ctx, ctx.at(3.0, 30.0, 30.0))           # at the newest point: reached at once
    demand = mode.update(ctx, ctx.at(3.02, 30.0, 30.0, psi_rad=math.pi))
    assert target(ctx) == (0.0, 30.0) and isinstance(demand, Setpoint)
    assert 150.0 < ctx.bearing_deg(demand.psi_d_rad) < 210.0         # south, back down the trail
    assert demand.u_d_m_s <= ctx.nav.default_speed()                  # RTL's speed (RTL_SPEED 0)
    assert ctx.nav.trail.points == TRAIL[:2]                         # the point reached: dropped
    ctx.nav.trail.record(ctx.t, ctx.at(3.04, 15.0, 30.0), True)
    assert ctx.nav.trail.points == TRAIL[:2]                         # nothing recorded meanwhile
    mode.update(ctx, ctx.at(20.0, 0.5, 30.0, psi_rad=math.pi))      # at the corner
    demand = mode.update(ctx, ctx.at(20.02, 0.5, 30.0, psi_rad=math.pi))
    assert target(ctx) == (0.0, 0.0) and 240.0 < ctx.bearing_deg(demand.psi_d_rad) < 300.0
    assert not mode.arrived and ctx.nav.trail.points == TRAIL[:1]
    mode.update(ctx, ctx.at(40.0, 0.0, 0.5, psi_rad=-math.pi / 2))   # home
    assert mode.arrived and ("mission", "reached destination") in ctx.events
    mode.update(ctx, ctx.at(40.02, 0.0, 0.5, psi_rad=-math.pi / 2))
    assert ctx.nav._station and ctx.nav.keeper.point == (0.0, 0.0)   # RTL_DONE_BEHAVE 1
    ctx.params.set("RTL_DONE_BEHAVE", 0)                             # HOLD at home: jets idle
    ctx.nav.clear_output()
    assert mode.update(ctx, ctx.at(40.04, 0.0, 0.5)) is None


def test_its_turns_are_planned_with_the_next_leg_and_its_speed_is_rtl_speed(ctx):
    lay(ctx, TRAIL)
    ctx.params.set("RTL_SPEED", 1.3)
    mode = SmartRtl(ctx.params)
    assert mode.enter(ctx)[0]
    mode.update(ctx, ctx.at(3.0, 30.0, 30.0))
    demand = mode.update(ctx, ctx.at(3.02, 20.0, 30.0, psi_rad=math.pi, u_m_s=1.3))
    assert demand.u_d_m_s == pytest.approx(1.3)
    assert ctx.nav.follower.leg.next_dest is not None               # the leg after it: west


def test_without_a_trail_it_hands_over_to_rtl_with_the_reason_then_to_hold(ctx):
    mode = SmartRtl(ctx.params)                                      # never armed: no trail
    assert mode.enter(ctx) == (True, "")
    assert mode.describe() == "SmartRTL deactivated: no trail (disarmed); RTL instead"
    assert mode.update(ctx, ctx.at(0.02)) is None
    assert ctx.requests == [(Rtl.number, "SmartRTL unusable: no trail (disarmed)")]
    mode.update(ctx, ctx.at(0.04))                                   # still here: RTL was refused
    assert ctx.requests[-1] == (Hold.number, "RTL refused")


def test_a_full_trail_is_unusable_and_so_is_one_cleared_at_disarming(ctx):
    ctx.params.set("SRTL_POINTS", 10)
    spiral = [(r * math.cos(r / 4.0), r * math.sin(r / 4.0)) for r in range(3, 120, 2)]
    lay(ctx, spiral)
    mode = SmartRtl(ctx.params)
    assert mode.enter(ctx)[0] and mode.describe().startswith("SmartRTL deactivated: buffer full")
    ctx.nav.trail.record(99.0, ctx.state, False)                     # disarmed
    lay(ctx, TRAIL)                                                  # armed again: a new trail
    assert mode.enter(ctx)[0] and not mode.unusable


def test_it_is_refused_without_home_and_left_half_way_keeps_what_is_not_yet_reached(ctx):
    lay(ctx, TRAIL)
    mode = SmartRtl(ctx.params)
    home = ctx.nav.home
    ctx.nav.home = None
    assert mode.enter(ctx) == (False, "SMART_RTL refused: no home position yet")
    ctx.nav.home = home
    assert mode.enter(ctx)[0]
    mode.update(ctx, ctx.at(3.0, 30.0, 30.0))
    mode.update(ctx, ctx.at(10.0, 15.0, 30.0, psi_rad=math.pi))      # half way down the first leg
    mode.exit(ctx)                                                   # the operator takes over
    assert ctx.nav.trail.points == TRAIL[:2]                         # the corner is still to come
    ctx.nav.trail.record(10.02, ctx.at(10.02, 15.0, 30.0), True)
    assert ctx.nav.trail.points == [*TRAIL[:2], (15.0, 30.0)]        # recording goes on from there


def test_the_first_leg_is_joined_where_the_turn_onto_it_ends_and_the_next_begins_at_its_point(ctx):
    # the boat enters SMART_RTL 20 m north of the trail's newest point, still heading north at
    # 1.5 m/s: the line back begins where its turn round ends (``Navigator.join_point``), off
    # to the side of the boat, not where the boat stood pointing away from it
    lay(ctx, TRAIL)
    mode = SmartRtl(ctx.params)
    ctx.at(3.0, 50.0, 30.0, u_m_s=1.5)
    assert mode.enter(ctx)[0]
    mode.update(ctx, ctx.at(3.02, 50.0, 30.0, u_m_s=1.5))
    leg = ctx.nav.follower.leg
    assert (leg.bn, leg.be) == (30.0, 30.0)
    assert abs(leg.ae - 30.0) > 3.0                     # about a turning diameter to the side
    assert leg.pi_h == pytest.approx(math.atan2(30.0 - leg.ae, 30.0 - leg.an))
    mode.update(ctx, ctx.at(30.0, 30.5, 30.0, psi_rad=math.pi))     # the point reached
    mode.update(ctx, ctx.at(30.02, 30.5, 30.0, psi_rad=math.pi))
    leg = ctx.nav.follower.leg
    assert (leg.an, leg.ae) == (30.0, 30.0) and (leg.bn, leg.be) == (0.0, 30.0)   # not joined
