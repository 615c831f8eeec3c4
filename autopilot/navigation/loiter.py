"""Station keeping with two forward-only jets: bow into the drift, creep back when pushed out.

A catamaran with fixed forward-only waterjets cannot push sideways or backwards, and pivoting
on the spot to face the target every time it drifts off (Rover's loiter on a boat, ArduPilot
#7661) makes it spin: its tightest turns are circles of 3-5 m, so a point a few metres behind
it is never pointed at.  Left alone, this boat lies beam-on to the wind and drifts with the
current and the wind (in the trials' wind and a 0.2 m/s current, 0.24 m/s toward 346 deg).
What a coxswain does instead is to find which way the boat drifts, lie bow into it, and use
the throttle alone to hold the position along that line, steering a few degrees to one side
to ferry-glide across it.  So the keeper treats the loiter point P as a waypoint approached
from downstream at low speed, in phases:

* ``sense`` -- first, jets idle: the boat slows down (arriving under way) and, once slow, its
  velocity over ground (the EKF's) is the drift -- the jets push nothing -- so
  ``sense_time_s`` of it, averaged, gives psi_up = the direction it comes from; a measurement
  whose second half is slower than its first (still slowing down) or turned back against it
  (arriving bow into the drift, the boat stops, then goes back with it: the two halves would
  average to no drift, and a current taken for calm water) is taken again.  (The drift
  the navigator learnt under way is the current and the leeway at speed; at rest the wind
  drift is another, so it is measured here.)
* ``keep`` -- on the line through P along psi_up (the upstream direction).  With (a, e) the
  along-line distance to P (a > 0: P ahead) and the cross-line error (e > 0: to starboard),
      psi_d = psi_up - atan(e / Delta_l),      u_d = clamp(k_a a, 0, LOIT_SPEED)
  u_d is the surge speed over ground, so the speed controller's integral action supplies the
  thrust that cancels the drift (the heading controller's, the yaw moment of the wind).  A
  heading offset eps from the true upstream direction while holding u = 0 makes the boat
  slide across the line at v = w sin(eps) (w: drift speed, v: sway over ground, which the
  jets cannot cause) -- the ferry glide the LOS term uses to bring e back to 0.  psi_up
  learns the upstream direction from two signals:
      psi_up' = -k_v v + wrap(psi - psi_up) / tau_up
  the sway turns the line's bow into the drift within ~1/(k_v w) s (a weathervane done by
  feedback), and following the heading the boat actually holds is an integral of e that takes
  the last offset out.  Linearised about the true upstream direction, with e' = v =
  w (psi_up - e/Delta_l), the integral term alone gives psi_up' = -e/(Delta_l tau_up) and
      e'' + (w/Delta_l) e' + w/(Delta_l tau_up) e = 0,
  damping sqrt(w tau_up / Delta_l)/2: tau_up = 2 Delta_l / w_min gives 0.7 for the weakest
  drift w_min that matters (0.1 m/s with Delta_l = 2 m -> 40 s); the sway term adds damping.
  Pushed out along the line, the same law creeps back (LOIT_SPEED at most); pushed across it,
  the LOS term steers back to the line: the boat turns a little, never round.
* ``drift`` -- P is behind (a < -1 m, the boat overshot or is upstream of it): the jets cannot
  back it up, the drift must bring it back (to a > -0.2 m): jets idle while the bow stays
  within 20 deg of psi_up, steered back to within 5 deg when it falls off further (idle for
  long, the wind would turn the boat beam-on; holding u = 0 would hold it where it is).  A boat arriving faster
  than 0.35 m/s and not pointing upstream also coasts with the jets idle until it is slower:
  turning it round under way would take a jet and carry it on past P.

A heading change of more than 60 deg (psi_up far from the heading after ``sense``) is flown
in one direction at the heading loop's full rate (a heading 90 deg ahead of the bow, u_d = 0).
The turn takes one jet, so the boat runs on at about 0.5 m/s whatever u_d says, and a slower
turn (a heading 40 deg ahead) runs as far and drifts for longer: on the loiter scenario, seeds
0-2, its loiter_p95_m was 6.2 m against 2.0 m (truth) and 4.0 m against 4.8 m (estimate;
both measured before the drift phase's farthest-point rule below).  psi_up learns only while the
boat holds its heading (in a turn the hull's own sway is not drift).

Where the drift does not bring the boat back (``drift`` for DRIFT_PATIENCE_S without getting
0.3 m nearer P than the farthest it has been since -- a boat still running on from a turn
first goes further: the drift has changed, or was misread), the keeper senses again.

* ``return`` (flown as ``calm``'s approach) -- P more than a turning circle's diameter behind
  (upstream) and the boat off the line (so not ``drift``): the drift does not bring it back
  across the line, the line's law would motor it on upstream (u_d from the cross error alone),
  and the held-heading integral, linearised about a boat downstream of P, has the wrong sign
  there: turning the line about P moves its upstream part away from the boat, which follows
  it round and away (it would circle far out).  So P is approached as in calm
  water, and the drift sensed again there.

* ``calm`` -- no drift to speak of (slower than DRIFT_MIN_M_S): nothing pushes the boat, and
  nothing would bring it back either.  The jets idle while the boat is within LOIT_RADIUS of P
  (Rover's loiter); beyond it, P is approached as a waypoint: turned to (the slow committed
  turn, u_d = 0), then crept to at u_d = min(LOIT_SPEED, k_a d, d / NAV_BRAKE_TC), the last the
  coasting law's speed that stops the idling boat at P (it slows as u' = -u / NAV_BRAKE_TC,
  so its stopping distance is u NAV_BRAKE_TC).  Turning takes a jet, so the boat turns on a
  circle of R = NAV_TURN_SPEED / NAV_TURN_RATE (4.3 m) whatever u_d says; a P inside the circle
  it would turn on (d < 2 R |sin(bearing off the bow)|) is circled for ever by pursuit, so the
  boat first runs out straight until it is not, then turns (a teardrop).  A P that needs such
  a loop (inside that circle, or behind the beam) and is nearer than R is not worth it: the boat
  stays idle, so in calm water it keeps within max(LOIT_RADIUS, R) of P.  Within half the radius, or once P has passed
  abeam after the boat pointed at it, the boat senses again (a wind may have risen).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from autopilot.navigation.guidance import TurnCommit
from autopilot.params import param
from hal.geodesy import wrap_pi

SENSE, KEEP, DRIFT, CALM = "sense", "keep", "drift", "calm"
SLOW_TURN = (math.radians(60.0), math.radians(30.0), math.radians(90.0))   # commit, release, carrot
ADAPT_HEADING_ERR_RAD = math.radians(20.0)     # psi_up learns only while the boat holds its heading
ADAPT_YAW_RATE_RAD_S = math.radians(3.0)
ADAPT_GLIDE_RAD = math.radians(10.0)
DRIFT_STEER_RAD = math.radians(20.0)     # drifting back: the heading is steered beyond this ...
DRIFT_SETTLED_RAD = math.radians(5.0)    # ... until within this
STOPPED_M_S = 0.25              # the sense phase measures from when the boat is this slow
COAST_M_S = 0.35                # faster than this, the keeper does not turn the boat yet
DRIFT_GLIDE_SHARE = 0.5         # the drift is measured once the speed falls, from the first half
DRIFT_STEADY_M_S = 0.005        # of the sense time to the second, less than this share of what a
# glide loses (u' = -u / NAV_BRAKE_TC) and this: so small that a glide faster than DRIFT_MIN_M_S
# shows, (1 - share) x its loss above it (chosen: the EKF's velocity, averaged over half the
# sense time, wanders less)
DRIFT_MIN_M_S = 0.08            # a drift slower than this is none (calm water; the EKF velocity is noisy)
DRIFT_PATIENCE_S = 20.0         # drifting back without getting DRIFT_PROGRESS_M nearer this long: sense again
DRIFT_PROGRESS_M = 0.3
CALM_AIMED_RAD = math.radians(30.0)   # calm approach: the boat points at P once within this
CALM_REACH = 2.2                # P closer than this x turn radius x |sin(bearing off the bow)| is
                                # inside the circle the boat turns on (2: exactly; margin for speed)
CALM_RUN_M_S = 0.4              # ... and the boat runs out at this speed until it is not


@dataclass(frozen=True, slots=True)
class LoitParameters:
    LOIT_RADIUS: float = param(2.0, 0.5, 50.0, "m", "loiter: pushed out beyond this, creep back")
    LOIT_SPEED: float = param(0.5, 0.1, 1.5, "m/s", "loiter: largest creep speed")


@dataclass(frozen=True, slots=True)
class LoiterParams:
    radius_m: float = 2.0            # LOIT_RADIUS: pushed out beyond it -> creep back
    speed_max_m_s: float = 0.5       # LOIT_SPEED
    lookahead_m: float = 2.0         # Delta_l of the cross-line correction
    along_gain_1_s: float = 0.3      # k_a: creep speed per metre short of P
    tau_up_s: float = 40.0           # psi_up follows the held heading
    sway_gain_rad_m: float = 0.3     # k_v: psi_up turns against the sway over ground
    sense_time_s: float = 4.0        # the drift is averaged this long
    behind_m: float = 1.0            # P this far behind: drift back with the jets idle ...
    behind_exit_m: float = 0.2       # ... until it is no more than this behind
    brake_tc_s: float = 10.0         # NAV_BRAKE_TC: the idling boat slows as u' = -u / this
    turn_radius_m: float = 4.3       # its tightest turn: NAV_TURN_SPEED / NAV_TURN_RATE


class StationKeeper:
    """Keeps the boat at one point (AUTO loiter items, LOITER, RTL and GUIDED arrival)."""

    def __init__(self, params: LoiterParams) -> None:
        self.p = params
        self.turn = TurnCommit(*SLOW_TURN)
        self.point = (0.0, 0.0)
        self.phase = SENSE
        self.psi_up = 0.0
        self.psi_d = self.u_d = 0.0
        self.idle = False                 # the jets should idle this tick
        self.dist_m = 0.0
        self.along_m = self.cross_m = 0.0
        self._sense_from: list | None = None     # t0, sums of v_n, v_e over both halves, count
        self._coasting = False
        self._steering = False
        self._drift_ref = (0.0, 0.0)      # t, along: the last progress while drifting back
        self._approach: list | None = None   # calm: approaching P ([aimed at it yet])

    def start(self, point: tuple[float, float], n: float, e: float, psi: float, u: float,
              drift_ne: tuple[float, float]) -> None:
        self.point = point
        self._coasting = False
        self.turn = TurnCommit(*SLOW_TURN)
        self._sense_from = None
        self._approach = None
        self.psi_up = psi
        self.phase = SENSE

    def update(self, t: float, n: float, e: float, psi: float, u: float, v: float, r: float,
               dt: float) -> None:
        p = self.p
        dn, de = self.point[0] - n, self.point[1] - e
        self.dist_m = dist = math.hypot(dn, de)
        if self.phase == SENSE:
            self._sense(t, n, e, u, v, psi)
            if self.phase == SENSE:
                self.idle, self.psi_d, self.u_d = True, psi % (2.0 * math.pi), 0.0
                return
        if self.phase == CALM:
            self._calm(n, e, psi, r, dn, de, dist)
            return
        c, s = math.cos(self.psi_up), math.sin(self.psi_up)
        along = dn * c + de * s                  # P ahead of the boat along psi_up
        cross = dn * s - de * c                  # boat to starboard of the line through P
        self.along_m, self.cross_m = along, cross
        behind = p.behind_exit_m if self.phase == DRIFT else p.behind_m
        if along < -behind and abs(cross) <= p.radius_m:
            if self.phase != DRIFT:
                self.phase, self._steering = DRIFT, False
                self._drift_ref = (t, along)
            elif along > self._drift_ref[1] + DRIFT_PROGRESS_M:
                self._drift_ref = (t, along)
            elif along < self._drift_ref[1]:     # carried further off (still turning, a gust):
                self._drift_ref = (self._drift_ref[0], along)   # progress counts from here
            elif t - self._drift_ref[0] > DRIFT_PATIENCE_S:
                self._resense()                  # the drift does not bring it back
                self.idle, self.psi_d, self.u_d = True, psi % (2.0 * math.pi), 0.0
                return
            # jets idle while the bow stays within DRIFT_STEER of psi_up; beyond, the heading is
            # steered back (u_d = 0) to within a few degrees, then idle again (idle for long, the
            # wind turns the boat beam-on, and a jet at full to turn it back runs it forward)
            err = abs(wrap_pi(self.psi_up - psi))
            self._steering = err > (DRIFT_SETTLED_RAD if self._steering else DRIFT_STEER_RAD)
            self.idle, self.psi_d, self.u_d = not self._steering, self.psi_up % (2.0 * math.pi), 0.0
            return
        if along < -2.0 * p.turn_radius_m:
            # far past P (upstream of it) and off the line (module docstring: ``return``)
            self._resense()
            self.phase = CALM
            self._calm(n, e, psi, r, dn, de, dist)
            return
        self.phase = KEEP
        self.idle = False
        glide = math.atan(cross / p.lookahead_m)
        psi_cmd = self.turn.heading(self.psi_up - glide, psi, r)
        if self._coasting and (u < COAST_M_S or abs(wrap_pi(psi_cmd - psi)) < math.radians(30.0)):
            self._coasting = False
        if self._coasting:
            # arrived under way and not pointing upstream: jets idle until it has slowed
            # down -- turning now would take a jet, and the boat would run on past P
            self.turn.direction = 0
            self.idle, self.psi_d, self.u_d = True, psi % (2.0 * math.pi), 0.0
            return
        speed = p.along_gain_1_s * along
        if abs(cross) > p.radius_m:            # far off the line: motor back to it, not glide
            speed = max(speed, p.along_gain_1_s * (abs(cross) - p.radius_m))
        self.u_d = 0.0 if self.turn.direction else min(p.speed_max_m_s, max(0.0, speed))
        if abs(wrap_pi(psi_cmd - psi)) < ADAPT_HEADING_ERR_RAD and abs(r) < ADAPT_YAW_RATE_RAD_S:
            rate = wrap_pi(psi - self.psi_up) / p.tau_up_s
            if abs(glide) < ADAPT_GLIDE_RAD:       # (a ferry glide's own sway is not drift)
                rate -= p.sway_gain_rad_m * v
            self.psi_up = wrap_pi(self.psi_up + dt * rate)
        self.psi_d = psi_cmd % (2.0 * math.pi)

    def _resense(self) -> None:
        self.phase, self._sense_from, self._approach = SENSE, None, None
        self.turn.direction = 0

    def _calm(self, n: float, e: float, psi: float, r: float, dn: float, de: float,
              dist: float) -> None:
        """No drift: idle within the radius, beyond it approach P as a waypoint, slowly."""
        p = self.p
        bearing = math.atan2(de, dn)
        off = wrap_pi(bearing - psi)
        self.along_m, self.cross_m = dist * math.cos(off), -dist * math.sin(off)
        loop = dist < CALM_REACH * p.turn_radius_m * abs(math.sin(off)) or abs(off) > 0.5 * math.pi
        if not self._approach:
            if dist <= (max(p.radius_m, p.turn_radius_m) if loop else p.radius_m):
                self.idle, self.psi_d, self.u_d = True, psi % (2.0 * math.pi), 0.0
                return
            self._approach = [False, psi]        # aimed at P yet, heading to run out on
        aimed = self._approach[0] = self._approach[0] or abs(off) < CALM_AIMED_RAD
        if dist < 0.5 * p.radius_m or (aimed and not self.turn.direction and abs(off) > 0.5 * math.pi):
            self._resense()                      # there (or passed it): sense the drift again
            self.idle, self.psi_d, self.u_d = True, psi % (2.0 * math.pi), 0.0
            return
        self.idle = False
        if not aimed and not self.turn.direction and dist < CALM_REACH * p.turn_radius_m * abs(math.sin(off)):
            # P inside the circle the boat turns on: turning now would circle it -- run out first
            self.psi_d, self.u_d = self._approach[1] % (2.0 * math.pi), min(p.speed_max_m_s, CALM_RUN_M_S)
            return
        psi_cmd = self.turn.heading(bearing, psi, r)
        self.u_d = 0.0 if self.turn.direction else min(
            p.speed_max_m_s, p.along_gain_1_s * dist, dist / p.brake_tc_s)
        self.psi_d = psi_cmd % (2.0 * math.pi)

    def _sense(self, t: float, n: float, e: float, u: float, v: float, psi: float) -> None:
        """Measure the drift: the velocity over ground of the idle boat, once it is steady (a
        boat still gliding on its own way slows down, u' = -u / NAV_BRAKE_TC; a drift does not)."""
        p = self.p
        c, s = math.cos(psi), math.sin(psi)
        vn, ve = u * c - v * s, u * s + v * c             # velocity over ground, north/east
        if self._sense_from is None:
            if math.hypot(vn, ve) < STOPPED_M_S:
                self._sense_from = [t, 0.0, 0.0, 0.0, 0.0, 0]   # t0, sums of both halves, n
            return
        w = self._sense_from
        half = 1 if t - w[0] >= 0.5 * p.sense_time_s else 0
        w[1 + 2 * half] += vn
        w[2 + 2 * half] += ve
        w[5] += 1
        if t - w[0] < p.sense_time_s:
            return
        k = 2.0 / max(2, w[5])
        first, second = (w[1] * k, w[2] * k), (w[3] * k, w[4] * k)
        s1, s2 = math.hypot(*first), math.hypot(*second)
        turned_back = (first[0] * second[0] + first[1] * second[1] < 0.0
                       and math.hypot(second[0] - first[0], second[1] - first[1]) > DRIFT_MIN_M_S)
        glide_loss = 1.0 - math.exp(-0.5 * p.sense_time_s / p.brake_tc_s)   # between the halves
        if s1 - s2 > DRIFT_GLIDE_SHARE * glide_loss * s1 + DRIFT_STEADY_M_S or turned_back:
            # still slowing down, or its own way dying out against the drift (arrived bow into
            # it, the boat stops, then goes back: the halves' mean would be no drift): measure again
            self._sense_from = [t, 0.0, 0.0, 0.0, 0.0, 0]
            return
        mean = (0.5 * (first[0] + second[0]), 0.5 * (first[1] + second[1]))
        self.psi_up = psi
        if math.hypot(*mean) < DRIFT_MIN_M_S:
            self.phase = CALM                                  # no drift to speak of
            return
        self.psi_up = math.atan2(-mean[1], -mean[0])          # into the drift
        self.phase = KEEP
