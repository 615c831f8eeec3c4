"""The Smart RTL trail on tracks made on paper: what is recorded, simplified, pruned, kept."""
from __future__ import annotations

import math

import numpy as np
import pytest

from autopilot.navigation.breadcrumbs import (NO_POSITION, NOT_ARMED, POSITION_TIMEOUT_S, SIMPLIFY_EVERY,
                                              Breadcrumbs, closest_approach, prune_loops, simplify)
from autopilot.navigation.navigator import NavState
from autopilot.parameters import default_registry


def at(n: float, e: float) -> NavState:
    return NavState(0.0, n, e, 0.0, 0.0, 0.0, 0.0, 0.02)


@pytest.fixture
def params():
    return default_registry()


@pytest.fixture
def events() -> list[tuple[str, str]]:
    return []


@pytest.fixture
def trail(params, events):
    """A trail on ``params``, its events in ``events`` (kept apart: a compiled build's
    Breadcrumbs takes no attributes it does not declare)."""
    return Breadcrumbs(params, lambda kind, detail: events.append((kind, detail)))


def fly(trail: Breadcrumbs, points, t0: float = 0.0, dt: float = 0.5) -> float:
    """Feed the positions one tick each (armed); the time after the last."""
    t = t0
    for n, e in points:
        trail.record(t, at(n, e), True)
        t += dt
    return t


def test_segments_crossing_touching_and_apart():
    p, q = np.array([0.0, 0.0]), np.array([10.0, 0.0])
    c = np.array([[5.0, -5.0], [0.0, 3.0], [12.0, 1.0], [3.0, 0.0]])
    d = np.array([[5.0, 5.0], [10.0, 3.0], [20.0, 1.0], [7.0, 0.0]])
    dist, mid = closest_approach(p, q, c, d)
    assert dist == pytest.approx([0.0, 3.0, math.sqrt(5.0), 0.0])
    assert mid[0] == pytest.approx([5.0, 0.0])          # they cross there
    assert mid[1][1] == pytest.approx(1.5)               # halfway across the gap
    assert mid[2] == pytest.approx([11.0, 0.5])          # between the end (10, 0) and (12, 1)


def test_a_straight_line_keeps_its_two_ends_and_a_corner_its_three():
    line = [(0.0, 2.1 * k) for k in range(60)]
    assert simplify(line, 1.0) == [0, 59]
    wobbly = [(0.4 * (-1) ** k, 2.1 * k) for k in range(60)]        # within the tolerance
    assert simplify(wobbly, 1.0) == [0, 59]
    corner = [(2.0 * k, 0.0) for k in range(30)] + [(58.0, 2.0 * k) for k in range(1, 30)]
    assert [corner[i] for i in simplify(corner, 1.0)] == [(0.0, 0.0), (58.0, 0.0), (58.0, 58.0)]
    assert prune_loops(line, 1.98) == line               # spaced SRTL_ACCURACY apart: no loop


def test_an_excursion_out_and_back_is_pruned_to_the_way_home():
    out = [(2.1 * k, 0.0) for k in range(11)]           # 21 m north ...
    back = [(21.0 - 2.1 * k, 1.0) for k in range(11)]   # ... and back 1 m to the east of it
    pruned = prune_loops([(-10.0, 0.0)] + out + back, 1.98)
    # the start, halfway between the first leg out and the last leg back, the end
    assert pruned == [(-10.0, 0.0), pytest.approx((0.0, 0.5)), (0.0, 1.0)]


def test_a_loop_round_a_circle_is_cut_out_where_the_track_crosses_itself():
    approach = [(0.0, -40.0 + 2.0 * k) for k in range(20)]       # east along n = 0, to (0, -2)
    circle = [(20.0 * (1 - math.cos(a)), 20.0 * math.sin(a) - 2.0)   # a lap to the north, back
              for a in np.linspace(0.1, 2 * math.pi - 0.1, 70)]              # over (0, -2)
    onward = [(0.0, 2.0 * k) for k in range(1, 20)]               # and on east
    track = approach + circle + onward
    pruned = prune_loops(track, 1.98)
    assert len(pruned) < len(approach) + len(onward) + 2
    assert max(abs(n) for n, _ in pruned) < 2.0                   # the circle is gone


def test_recording_starts_at_arming_every_accuracy_and_is_cleared_at_disarming(trail):
    trail.record(0.0, at(5.0, 5.0), False)
    assert trail.points == [] and trail.problem == NOT_ARMED       # disarmed: nothing
    trail.record(1.0, None, True)
    assert trail.problem == NO_POSITION                          # armed without a position
    trail.record(1.5, at(0.0, 0.0), True)
    assert trail.points == [(0.0, 0.0)] and trail.problem == ""  # the first position: home
    fly(trail, [(0.0, 1.0), (0.0, 1.9), (0.0, 2.1), (0.0, 3.0), (0.0, 4.3)], 2.0)
    assert trail.points == [(0.0, 0.0), (0.0, 2.1), (0.0, 4.3)]  # more than SRTL_ACCURACY apart
    trail.record(5.0, at(0.0, 10.0), False)
    assert trail.points == [] and trail.problem == NOT_ARMED


def test_a_new_trail_is_simplified_as_it_grows(trail):
    fly(trail, [(0.0, 2.1 * k) for k in range(SIMPLIFY_EVERY - 1)])
    assert len(trail.points) == SIMPLIFY_EVERY - 1
    fly(trail, [(0.0, 2.1 * (SIMPLIFY_EVERY - 1))], 100.0)
    assert trail.points == [(0.0, 0.0), (0.0, 2.1 * (SIMPLIFY_EVERY - 1))]


def test_memory_is_bounded_and_a_full_trail_without_loops_is_unusable(trail, params, events):
    params.set("SRTL_POINTS", 40)
    spiral = [(r * math.cos(r / 4.0), r * math.sin(r / 4.0)) for r in np.arange(2.0, 400.0, 1.5)]
    peak = 0
    t = 0.0
    for n, e in spiral:
        trail.record(t, at(n, e), True)
        peak = max(peak, len(trail.points))
        t += 0.5
        if trail.problem:
            break
    assert peak <= 40 and trail.problem == "buffer full"
    assert ("smart_rtl", "SmartRTL deactivated: buffer full") in events
    trail.record(t, at(0.0, 0.0), True)
    assert trail.points == []                    # until the next arming


def test_circling_round_and_round_stays_within_the_bound_by_pruning(trail, params):
    params.set("SRTL_POINTS", 40)
    laps = [(15.0 * math.sin(a), 15.0 * math.cos(a)) for a in np.arange(0.0, 20 * math.pi, 0.13)]
    fly(trail, laps)
    assert trail.problem == "" and len(trail.points) <= 40


def test_no_position_for_too_long_makes_it_unusable(trail):
    fly(trail, [(0.0, 0.0), (0.0, 5.0)])
    trail.record(10.0, None, True)
    assert trail.problem == ""
    trail.record(10.0 + POSITION_TIMEOUT_S + 1.0, None, True)
    assert trail.problem == "bad position" and trail.points == []


def test_nothing_is_recorded_while_it_is_flown_back_and_points_are_dropped_once_reached(trail):
    fly(trail, [(0.0, 0.0), (0.0, 5.0), (5.0, 5.0)])
    trail.begin_retrace()
    trail.record(9.0, at(20.0, 5.0), True)
    assert trail.points == [(0.0, 0.0), (0.0, 5.0), (5.0, 5.0)]
    trail.pop()
    trail.pop()
    trail.pop()                                  # the first point stays: home
    assert trail.points == [(0.0, 0.0)]
    trail.end_retrace()
    trail.record(10.0, at(0.0, 3.0), True)
    assert trail.points == [(0.0, 0.0), (0.0, 3.0)]


def test_srtl_points_zero_disables_it_from_the_next_arming(trail, params):
    params.set("SRTL_POINTS", 0)
    fly(trail, [(0.0, 0.0), (0.0, 5.0)])
    assert trail.points == [] and trail.problem.startswith("disabled")
