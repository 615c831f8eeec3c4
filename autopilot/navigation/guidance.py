"""Path following along straight legs: LOS, ALOS and ILOS, waypoint switching, turns.

Symbols (Fossen, *Handbook of Marine Craft Hydrodynamics and Motion Control*, 2nd ed., ch. 12,
and Fossen 2023, "An adaptive line-of-sight (ALOS) guidance law for path following of aircraft
and marine craft", IEEE TCST; MSS ``ALOSpsi.m`` / ``ILOSpsi.m``): the leg runs from waypoint
p_k to p_k+1 with path angle pi_h; (x_e, y_e) are the along- and cross-track errors of the
position in the path frame, y_e > 0 to starboard of the path; Delta is the lookahead distance;
beta is the crab angle (course chi = psi + beta), U the speed.

Laws (heading setpoints for the speed/heading controllers; each a short pure function):

* ``los``   psi_d = pi_h - atan(y_e / Delta)                                       (12.79)
  The plain law.  In a cross-drift w (current, wind leeway) it settles where the boat's
  crab is paid for by the LOS angle: y_e = Delta * w / U (0.3 m/s across at 1.5 m/s with
  Delta = 12.9 m: 2.6 m off the line).  Kept as the baseline.
* ``alos``  psi_d = pi_h - beta_hat - atan(y_e / Delta)                           (Fossen 2023)
  beta_hat adapts so that y_e -> 0.  Fossen's update is beta_hat' = gamma Delta y_e /
  sqrt(Delta^2 + y_e^2), for a constant crab.  A boat that slows into turns and speeds up
  out of them does not have a constant crab: beta = asin(w / U) is 48 deg at 0.4 m/s and
  11.5 deg at 1.5 m/s in the survey's 0.3 m/s cross-current.  What is constant is the drift
  across the path, w.  So the adaptive parameter here is w_hat (m/s) with
      beta_hat = asin(w_hat / U),   w_hat' = gamma_w Delta y_e / sqrt(Delta^2 + y_e^2)
  which is Fossen's law with gamma = gamma_w / (U cos beta) at constant speed (same stability
  proof: the cross-track kinematics are y_e' = U sin(psi - pi_h) + w, and at y_e = 0 the
  equilibrium is sin(beta) = w / U exactly).  w_hat is projected onto |w_hat| <= w_max.
* ``ilos``  psi_d = pi_h - atan((y_e + sigma y_int) / Delta),
            y_int' = Delta y_e / (Delta^2 + (y_e + sigma y_int)^2)                  (12.108)

Choosing Delta and gamma_w (module ``NAV_*`` parameters, defaults in autopilot/params.py).
Linearised on a straight leg, with the heading loop ideal, y_e'' + (U/Delta) y_e' +
U gamma_w/U ... more precisely, with beta_hat = w_hat/U:
      y_e' = w - w_hat - (U/Delta) y_e,    w_hat' = gamma_w y_e
      => y_e'' + (U/Delta) y_e' + gamma_w y_e = 0        (w constant)
  Natural frequency sqrt(gamma_w), damping (U/Delta) / (2 sqrt(gamma_w)).
  1. Delta from the turning dynamics.  The heading loop of the controllers is not ideal: DOBS
     shapes psi_d through a critically damped reference of omega_psi = 0.3 rad/s (rate 8 deg/s,
     acceleration 3 deg/s^2), BS/ABS respond about as slowly.  The LOS loop then has the open
     loop (U/Delta)/s * 1/(1 + s/omega_psi)^2, whose phase margin is
     90 deg - 2 atan(U / (Delta omega_psi)).  45 deg of margin (no weaving, ArduPilot #7955)
     needs U/Delta <= 0.41 omega_psi = 0.124 rad/s: Delta >= 12 m at 1.5 m/s.  Default 3 boat
     lengths (12.9 m; 1.5 m/s: margin 48 deg; 2.0 m/s: 35 deg).
  2. gamma_w from the current to be rejected.  Critical damping of the cross-track pair needs
     gamma_w = (U / (2 Delta))^2 = 3.4e-3 1/s^2 at 1.5 m/s; half of it keeps the pair real and
     slow enough not to chase gusts (time constant of the adaptation ~2 Delta/U = 17 s), while a
     0.3 m/s cross-drift is still learnt within a 100 m leg.  Default 2.0e-3 1/s^2.
  3. Warm start.  Each leg starts with w_hat from the drift vector learnt on the legs before
     (the component across the new path), so a lawnmower's alternating legs do not start with
     the crab of the previous one reversed (a 23 deg error, 5 m off the line with LOS alone).
     Adaptation is frozen while the boat is far off the line (turning onto it, |y_e| > 2 m) or
     slow (U < 0.3 m/s), where the linear model above does not hold.

Waypoint switching: the leg is done when the boat enters the acceptance circle, or crosses the
line through the waypoint square to the leg (it has been before it during this leg), or --
when the next leg turns -- at the wheel-over point d_wo before the waypoint, so the turn ends
on the next leg instead of overshooting it.

Turns with forward-only differential thrust.  The boat turns at most at the heading loop's
rate r_t (NAV_TURN_RATE), so its radius is U/r_t: 10.7 m at 1.5 m/s and 6 deg/s.  A turn of
angle dchi flown on an arc tangent to both legs cuts the corner by R (1/cos(dchi/2) - 1), so
the turn speed is the one whose radius cuts NAV_TURN_XTE metres: u_turn = r_t * NAV_TURN_XTE /
(1/cos(dchi/2) - 1), between NAV_SPEED_MIN and the leg speed; the boat decelerates to it at
NAV_DECEL before the wheel-over point d_wo = R tan(dchi/2) + u_turn * NAV_TURN_LAG (the heading
loop's delay).  Beyond 120 deg (a reversal) the boat slows to NAV_SPEED_MIN at the waypoint and
``TurnCommit`` flies the turn in one direction: a heading change of more than 135 deg is
committed to the side it started on and fed to the controller as a heading at most 90 deg
ahead, until less than 90 deg remains, so the controller's wrap never sees an ambiguous
+-180 deg and the boat neither dithers nor spins.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from hal.geodesy import wrap_pi

LAWS = ("los", "alos", "ilos")
DEFAULT_LAW = "alos"
COMMIT_RAD = math.radians(135.0)     # a heading change larger than this is committed to one side
RELEASE_RAD = math.radians(90.0)     # ... until less than this remains
CARROT_RAD = math.radians(90.0)      # heading fed to the controller while committed: psi +- this
REVERSAL_RAD = math.radians(120.0)   # a turn sharper than this is flown from (near) rest
ADAPT_MAX_HEADING_ERR_RAD = math.radians(15.0)   # the adaptation runs only on the commanded heading
ADAPT_MIN_SPEED_M_S = 0.3
SPEED_FLOOR_M_S = 0.3                # U in asin(w/U) never below this
DRIFT_MAX_YAW_RATE_RAD_S = math.radians(2.0)   # the drift estimate learns on straight runs only


@dataclass(frozen=True, slots=True)
class GuidanceParams:
    law: str = DEFAULT_LAW
    lookahead_m: float = 12.9         # Delta
    gamma_w: float = 2.0e-3           # ALOS drift adaptation gain, 1/s^2
    sigma: float = 0.5                # ILOS integral weight
    w_max_m_s: float = 1.0            # projection bound of the drift estimate
    drift_gain_1_s: float = 0.1       # drift estimate from the sway over ground (feedforward)
    turn_rate_rad_s: float = math.radians(6.0)
    turn_xte_m: float = 1.0
    turn_lag_s: float = 3.0
    speed_min_m_s: float = 0.3
    decel_m_s2: float = 0.15
    arrive_speed_m_s: float = 0.3     # speed at a waypoint where the boat stops


# ---------------------------------------------------------------------------- pure functions
def path_errors(n: float, e: float, an: float, ae: float, cos_p: float, sin_p: float) -> tuple[float, float]:
    """Along- and cross-track errors (x_e, y_e) of (n, e) on the path through (an, ae) at pi_h (12.54)."""
    dn, de = n - an, e - ae
    return dn * cos_p + de * sin_p, -dn * sin_p + de * cos_p


def los_heading(pi_h: float, y_e: float, lookahead_m: float) -> float:
    """Plain LOS: chi_d = pi_h - atan(y_e / Delta)  (12.79)."""
    return pi_h - math.atan(y_e / lookahead_m)


def alos_heading(pi_h: float, y_e: float, lookahead_m: float, w_hat: float, speed_m_s: float) -> float:
    """ALOS: psi_d = pi_h - beta_hat - atan(y_e / Delta), beta_hat = asin(w_hat / U)  (Fossen 2023)."""
    ratio = w_hat / max(speed_m_s, SPEED_FLOOR_M_S)
    beta_hat = math.asin(ratio if -0.95 < ratio < 0.95 else math.copysign(0.95, ratio))
    return pi_h - beta_hat - math.atan(y_e / lookahead_m)


def alos_drift_rate(y_e: float, lookahead_m: float, gamma_w: float) -> float:
    """w_hat' = gamma_w Delta y_e / sqrt(Delta^2 + y_e^2)  (Fossen 2023, in drift form)."""
    return gamma_w * lookahead_m * y_e / math.sqrt(lookahead_m * lookahead_m + y_e * y_e)


def ilos_heading(pi_h: float, y_e: float, lookahead_m: float, y_int: float, sigma: float) -> float:
    """ILOS: psi_d = pi_h - atan((y_e + sigma y_int) / Delta)  (12.108)."""
    return pi_h - math.atan((y_e + sigma * y_int) / lookahead_m)


def ilos_integral_rate(y_e: float, lookahead_m: float, y_int: float, sigma: float) -> float:
    """y_int' = Delta y_e / (Delta^2 + (y_e + sigma y_int)^2)  (12.109)."""
    s = y_e + sigma * y_int
    return lookahead_m * y_e / (lookahead_m * lookahead_m + s * s)


def drift_update(cn: float, ce: float, psi: float, u: float, v: float, r: float, dt: float,
                 gain_1_s: float) -> tuple[float, float]:
    """One step of the drift estimate c_hat (north, east m/s) from the sway over ground.

    The ground velocity is U_r h(psi) + c (h the bow direction, U_r the speed through the
    water): its component across the bow, the body sway over ground v, is c . n(psi) with
    n = (-sin psi, cos psi), the starboard normal.  So v measures the drift across the bow, and
    c_hat' = k (v - c_hat . n) n learns each component the boat's headings expose (straight
    running only: in a turn the hull's own sway would count as drift)."""
    if abs(r) > DRIFT_MAX_YAW_RATE_RAD_S or u < ADAPT_MIN_SPEED_M_S:
        return cn, ce
    nn, ne = -math.sin(psi), math.cos(psi)
    k = gain_1_s * dt * (v - (cn * nn + ce * ne))
    return cn + k * nn, ce + k * ne


def turn_speed(turn_rad: float, leg_speed_m_s: float, p: GuidanceParams) -> float:
    """Speed whose turn radius U/r_t cuts the corner of ``turn_rad`` by NAV_TURN_XTE metres."""
    if turn_rad >= REVERSAL_RAD:
        return min(leg_speed_m_s, p.speed_min_m_s)
    cut_per_radius = 1.0 / math.cos(0.5 * turn_rad) - 1.0
    if cut_per_radius <= 1e-9:
        return leg_speed_m_s
    u = p.turn_rate_rad_s * p.turn_xte_m / cut_per_radius
    return min(leg_speed_m_s, max(p.speed_min_m_s, u))


def wheel_over_m(turn_rad: float, u_turn_m_s: float, p: GuidanceParams) -> float:
    """Distance before the waypoint where the turn starts: R tan(dchi/2) + u_turn * lag."""
    if turn_rad >= REVERSAL_RAD:
        return 0.0
    radius = u_turn_m_s / p.turn_rate_rad_s
    return radius * math.tan(0.5 * turn_rad) + u_turn_m_s * p.turn_lag_s


def braking_speed(distance_m: float, final_m_s: float, decel_m_s2: float) -> float:
    """Largest speed from which the boat slows to ``final`` over ``distance`` at ``decel``."""
    return math.sqrt(final_m_s * final_m_s + 2.0 * decel_m_s2 * max(0.0, distance_m))


class TurnCommit:
    """A large heading change flown in one direction (module docstring: turns).

    While committed the controller gets a heading ``carrot`` ahead of the boat's: 90 deg makes
    it turn as fast as it can; a smaller carrot makes it turn slowly (a heading error eps held
    constant makes a heading loop of bandwidth omega turn at about omega eps / 2), which with
    forward-only jets also means slowly through the water, on a tighter circle."""

    __slots__ = ("direction", "commit", "release", "carrot")

    def __init__(self, commit_rad: float = COMMIT_RAD, release_rad: float = RELEASE_RAD,
                 carrot_rad: float = CARROT_RAD) -> None:
        self.direction = 0
        self.commit, self.release, self.carrot = commit_rad, release_rad, carrot_rad

    def heading(self, psi_d: float, psi: float, r: float) -> float:
        err = wrap_pi(psi_d - psi)
        if self.direction == 0:
            if abs(err) <= self.commit:
                return psi_d
            if abs(err) < math.pi - 0.05:
                self.direction = 1 if err > 0.0 else -1
            else:                       # dead astern: keep the way it is already turning
                self.direction = 1 if r >= 0.0 else -1
        remaining = (self.direction * (psi_d - psi)) % (2.0 * math.pi)
        if remaining < self.release:
            self.direction = 0
            return psi_d
        return psi + self.direction * min(remaining, self.carrot)


@dataclass(slots=True)
class Leg:
    """A straight leg and what happens at its end (precomputed once when it starts)."""

    an: float
    ae: float
    bn: float
    be: float
    speed_m_s: float
    radius_m: float
    pi_h: float
    cos_p: float
    sin_p: float
    length_m: float
    wheel_over_m: float        # 0: no anticipation (stop or reversal at the waypoint)
    end_speed_m_s: float       # speed at the wheel-over point / waypoint
    next_dest: tuple[float, float] | None


def make_leg(origin: tuple[float, float], dest: tuple[float, float], speed_m_s: float,
             radius_m: float, next_dest: tuple[float, float] | None, p: GuidanceParams) -> Leg:
    an, ae = origin
    bn, be = dest
    dn, de = bn - an, be - ae
    length = math.hypot(dn, de)
    pi_h = math.atan2(de, dn) if length > 1e-6 else 0.0
    wo, end_speed = 0.0, min(speed_m_s, p.arrive_speed_m_s)
    if next_dest is not None:
        nn, ne = next_dest[0] - bn, next_dest[1] - be
        next_length = math.hypot(nn, ne)
        if next_length > 1e-6:
            turn = abs(wrap_pi(math.atan2(ne, nn) - pi_h)) if length > 1e-6 else 0.0
            end_speed = turn_speed(turn, speed_m_s, p)
            wo = min(wheel_over_m(turn, end_speed, p), 0.5 * length, 0.5 * next_length)
    return Leg(an, ae, bn, be, speed_m_s, radius_m, pi_h, math.cos(pi_h), math.sin(pi_h), length,
               wo, end_speed, next_dest)


class PathFollower:
    """The law's state on the active leg; ``update`` gives psi_d, u_d and whether the leg is done.

    ``drift_ne`` is the drift vector learnt from earlier legs (ALOS warm start); the law state
    is reset on every leg.
    """

    def __init__(self, params: GuidanceParams) -> None:
        self.p = params
        self.leg: Leg | None = None
        self.turn = TurnCommit()
        self.drift_ne = (0.0, 0.0)
        self.w_hat = 0.0              # ALOS: drift across the path beyond the feedforward
        self.y_int = 0.0
        self.adapt_s = 0.0            # time the adaptation ran on this leg
        self._before_line = False
        self.x_e = self.y_e = self.dist_m = 0.0
        self.psi_d = self.u_d = 0.0

    def set_speed(self, speed_m_s: float) -> None:
        """A new leg speed (DO_CHANGE_SPEED, set_speed) on the leg being flown."""
        leg = self.leg
        if speed_m_s != leg.speed_m_s:
            self.leg = make_leg((leg.an, leg.ae), (leg.bn, leg.be), speed_m_s, leg.radius_m,
                                leg.next_dest, self.p)

    def set_leg(self, leg: Leg) -> None:
        self.leg = leg
        self.w_hat = 0.0
        p = self.p
        if p.law == "ilos":      # start the integral at the crab the drift estimate predicts
            dn, de = self.drift_ne
            across = -dn * leg.sin_p + de * leg.cos_p
            beta0 = math.asin(max(-0.95, min(0.95, across / max(leg.speed_m_s, SPEED_FLOOR_M_S))))
            self.y_int = p.lookahead_m * math.tan(beta0) / p.sigma
        else:
            self.y_int = 0.0
        self.adapt_s = 0.0
        self._before_line = False

    def update(self, n: float, e: float, psi: float, u: float, r: float, dt: float) -> bool:
        leg, p = self.leg, self.p
        x_e, y_e = path_errors(n, e, leg.an, leg.ae, leg.cos_p, leg.sin_p)
        self.x_e, self.y_e = x_e, y_e
        self.dist_m = math.hypot(leg.bn - n, leg.be - e)
        delta = p.lookahead_m
        if p.law == "alos":
            dn, de = self.drift_ne
            across = -dn * leg.sin_p + de * leg.cos_p + self.w_hat
            through_water = u - (dn * math.cos(psi) + de * math.sin(psi))
            psi_d = alos_heading(leg.pi_h, y_e, delta, across, through_water)
        elif p.law == "ilos":
            psi_d = ilos_heading(leg.pi_h, y_e, delta, self.y_int, p.sigma)
        else:
            psi_d = los_heading(leg.pi_h, y_e, delta)
        if leg.length_m < 1e-6 or (x_e >= leg.length_m and not self._before_line):
            # a duplicate waypoint, or one the leg began beyond: head for the point itself
            psi_d = math.atan2(leg.be - e, leg.bn - n) if self.dist_m > 1e-6 else psi
        psi_cmd = self.turn.heading(psi_d, psi, r)
        if self.turn.direction == 0 and abs(wrap_pi(psi_cmd - psi)) < ADAPT_MAX_HEADING_ERR_RAD \
                and u > ADAPT_MIN_SPEED_M_S:
            if p.law == "alos":
                w = self.w_hat + dt * alos_drift_rate(y_e, delta, p.gamma_w)
                self.w_hat = max(-p.w_max_m_s, min(p.w_max_m_s, w))
            elif p.law == "ilos":
                self.y_int += dt * ilos_integral_rate(y_e, delta, self.y_int, p.sigma)
            self.adapt_s += dt
        # speed: the leg's, braked toward the turn or the stop, and lower while far off heading
        to_go = leg.length_m - x_e - leg.wheel_over_m
        speed = min(leg.speed_m_s, braking_speed(to_go - u * 1.0, leg.end_speed_m_s, p.decel_m_s2))
        heading_err = abs(wrap_pi(psi_cmd - psi))
        if heading_err > math.radians(30.0):
            speed = min(speed, max(p.speed_min_m_s, leg.speed_m_s * math.cos(min(heading_err, 1.5))))
        self.psi_d = psi_cmd % (2.0 * math.pi)
        self.u_d = speed
        return self._leg_done(x_e, y_e)

    def _leg_done(self, x_e: float, y_e: float) -> bool:
        leg = self.leg
        if self.dist_m <= leg.radius_m:
            return True
        if x_e < leg.length_m:
            self._before_line = True
            if leg.wheel_over_m > 0.0 and leg.length_m - x_e <= leg.wheel_over_m \
                    and abs(y_e) <= leg.wheel_over_m + leg.radius_m:
                return True
            return False
        return self._before_line          # crossed the line square to the leg at the waypoint
