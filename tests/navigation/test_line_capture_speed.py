"""A turn onto a fast leg is flown, and its line captured, at the capture's speed (the guidance's
design speed), as is a leg from rest while the drift estimate has not settled: the speed demand
stays at ``capture_speed`` until the boat no longer closes the new line, then rises to the leg's
at CAPTURE_ACCEL_M_S2 (the boat gives up speed, never the line)."""
import math

import pytest

from autopilot.navigation.guidance import (CAPTURE_ACCEL_M_S2, DESIGN_SPEED_M_S, GuidanceParams,
                                           PathFollower, capture_speed, make_leg)

P = GuidanceParams()


def test_capture_speed_is_the_design_speed_of_the_lookahead_and_the_turns():
    assert capture_speed(2.4) == DESIGN_SPEED_M_S < 2.4
    assert capture_speed(1.0) == 1.0                    # a slower leg keeps its own speed


def fly_corner(speed_m_s: float, dt: float = 0.1):
    """A corner (north 120 m, then east 300 m) flown by a kinematic boat whose heading
    follows the follower's at 0.3 rad/s, within 8 deg/s, and whose speed follows its demand at
    0.3 m/s^2 at most, in still water (the drift it learns is nil); returns (t, u_d, y_e, y_dot)
    of every tick on the second leg, and (u_d, drift settled) of every tick on the first."""
    f = PathFollower(P)
    legs = [make_leg((0.0, 0.0), (120.0, 0.0), speed_m_s, 2.0, (120.0, 40.0), P),
            make_leg((120.0, 0.0), (120.0, 300.0), speed_m_s, 2.0, None, P)]
    f.set_leg(legs[0])
    k, n, e, psi, u, r = 0, 0.0, 0.0, 0.0, speed_m_s, 0.0
    out, first = [], []
    for i in range(int(150.0 / dt)):
        f.learn_drift(psi, u, 0.0, r, dt)
        if f.update(n, e, psi, u, r, dt):
            k += 1
            if k == len(legs):
                break
            f.set_leg(legs[k])
            continue
        err = (f.psi_d - psi + math.pi) % (2.0 * math.pi) - math.pi
        r = max(-math.radians(8.0), min(math.radians(8.0), 0.3 * err))
        psi += dt * r
        u += dt * max(-0.3, min(0.3, f.u_d - u))
        n_dot, e_dot = u * math.cos(psi), u * math.sin(psi)
        n, e = n + dt * n_dot, e + dt * e_dot
        if k == 1:
            out.append((i * dt, f.u_d, f.y_e, -n_dot))     # the second leg runs east: y_e' = -n'
        else:
            first.append((f.u_d, f.drift_settled))
    return out, first


def test_a_fast_leg_is_joined_at_the_capture_speed_and_then_taken_up_gently():
    leg_speed = 2.4
    u_c = capture_speed(leg_speed)
    samples, first = fly_corner(leg_speed)
    # from rest, until the drift estimate has settled, the first leg too is flown at u_c
    assert max(u_d for u_d, settled in first if not settled) <= u_c + 1e-9
    assert max(u_d for u_d, _ in first) == pytest.approx(leg_speed)
    side = math.copysign(1.0, samples[0][2])              # the side of the line the turn began on
    # the boat closes the line from the side it began on until the capture ends (y_e' turns)
    captured = next(i for i, s in enumerate(samples) if i > 0 and s[3] * side >= 0.0)
    # the whole turn and the capture: never above the capture speed
    assert max(u_d for _, u_d, _, _ in samples[:captured]) <= u_c + 1e-9
    # then the leg's speed again, but no faster than CAPTURE_ACCEL_M_S2 (about (2.4 - u_c) / 0.05 s)
    after = samples[captured:]
    assert after[-1][1] == pytest.approx(leg_speed)
    t_full = next(t for t, u_d, _, _ in after if u_d >= leg_speed - 1e-9)
    assert t_full - after[0][0] >= 0.9 * (leg_speed - u_c) / CAPTURE_ACCEL_M_S2
    assert abs(samples[captured][2]) < 1.0                # captured: on the line, not beside it
