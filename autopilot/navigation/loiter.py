"""Station keeping with two forward-only jets: bow into the drift, creep back when pushed out.

A catamaran with fixed forward-only waterjets cannot push sideways or backwards, and pivoting
on the spot to face the target every time it drifts off (Rover's loiter on a boat, ArduPilot
#7661) makes it spin: its tightest turns are circles of 3-5 m, so a point a few metres behind
it is never pointed at.  Left alone, this boat lies beam-on to the wind and drifts with the
current and the wind (in the trials' wind and a 0.2 m/s current, 0.24 m/s toward 346 deg).
What a coxswain does instead is to find which way the boat drifts, lie bow into it, and use
the throttle alone to hold the position along that line, steering a few degrees to one side
to ferry-glide across it.  So the keeper treats the loiter point P as a waypoint approached
from downstream at low speed, in three phases:

* ``sense`` -- the drift direction is not known yet (no drift estimate from the legs flown
  before, ``drift_ne`` of the navigator): jets idle until the boat has drifted
  ``sense_distance_m`` from where it stopped, or ``sense_time_s`` passed; the displacement is
  the drift (the jets pushed nothing), so psi_up = the bearing back along it.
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
  Pushed out beyond LOIT_RADIUS, the bearing back to P is where the drift came from:
  psi_up is pulled toward it and the same law creeps back (LOIT_SPEED at most), so the boat
  turns a little, never round.
* ``drift`` -- P is behind (a < -1 m, the boat overshot or is upstream of it): jets idle, the
  drift brings it back (to a > -0.2 m); the jets cannot back it up.

A heading change of more than 60 deg (psi_up far from the heading after ``sense``) is flown
in one direction, slowly (a heading 40 deg ahead of the bow, u_d = 0): with forward-only jets
a slow turn is a tight one.  psi_up learns only while the boat holds its heading (in a turn
the hull's own sway is not drift).

In calm water nothing pushes the boat: ``keep`` with u_d = 0 and the jets near idle.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from autopilot.navigation.guidance import TurnCommit
from hal.geodesy import wrap_pi

SENSE, KEEP, DRIFT = "sense", "keep", "drift"
SLOW_TURN = (math.radians(60.0), math.radians(30.0), math.radians(40.0))   # commit, release, carrot
ADAPT_HEADING_ERR_RAD = math.radians(20.0)     # psi_up learns only while the boat holds its heading
ADAPT_YAW_RATE_RAD_S = math.radians(3.0)
DRIFT_KNOWN_M_S = 0.05          # a drift estimate at least this strong gives psi_up at once
STOPPED_M_S = 0.25              # the sense phase measures from when the boat is this slow


@dataclass(frozen=True, slots=True)
class LoiterParams:
    radius_m: float = 2.0            # LOIT_RADIUS: pushed out beyond it -> creep back
    speed_max_m_s: float = 0.5       # LOIT_SPEED
    lookahead_m: float = 2.0         # Delta_l of the cross-line correction
    along_gain_1_s: float = 0.3      # k_a: creep speed per metre short of P
    tau_up_s: float = 40.0           # psi_up follows the held heading
    sway_gain_rad_m: float = 0.3     # k_v: psi_up turns against the sway over ground
    return_gain_1_s: float = 0.2     # psi_up pulled toward the bearing back to P when outside
    sense_distance_m: float = 1.0
    sense_time_s: float = 20.0
    behind_m: float = 1.0            # P this far behind: drift back with the jets idle ...
    behind_exit_m: float = 0.2       # ... until it is no more than this behind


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
        self._sense_from: tuple[float, float, float] | None = None   # n, e, t

    def start(self, point: tuple[float, float], n: float, e: float, psi: float,
              drift_ne: tuple[float, float]) -> None:
        self.point = point
        self.turn = TurnCommit(*SLOW_TURN)
        self._sense_from = None
        if math.hypot(*drift_ne) >= DRIFT_KNOWN_M_S:
            self.psi_up = math.atan2(-drift_ne[1], -drift_ne[0])
            self.phase = KEEP
        else:
            self.psi_up = psi
            self.phase = SENSE

    def update(self, t: float, n: float, e: float, psi: float, u: float, v: float, r: float,
               dt: float) -> None:
        p = self.p
        dn, de = self.point[0] - n, self.point[1] - e
        self.dist_m = dist = math.hypot(dn, de)
        if self.phase == SENSE:
            self._sense(t, n, e, u, v)
            if self.phase == SENSE:
                self.idle, self.psi_d, self.u_d = True, psi % (2.0 * math.pi), 0.0
                return
        c, s = math.cos(self.psi_up), math.sin(self.psi_up)
        along = dn * c + de * s                  # P ahead of the boat along psi_up
        cross = dn * s - de * c                  # boat to starboard of the line through P
        self.along_m, self.cross_m = along, cross
        behind = p.behind_exit_m if self.phase == DRIFT else p.behind_m
        if along < -behind and dist <= p.radius_m:
            self.phase = DRIFT
            self.idle, self.psi_d, self.u_d = True, self.psi_up % (2.0 * math.pi), 0.0
            return
        self.phase = KEEP
        self.idle = False
        psi_cmd = self.turn.heading(self.psi_up - math.atan(cross / p.lookahead_m), psi, r)
        self.u_d = 0.0 if self.turn.direction else min(p.speed_max_m_s, max(0.0, p.along_gain_1_s * along))
        if abs(wrap_pi(psi_cmd - psi)) < ADAPT_HEADING_ERR_RAD and abs(r) < ADAPT_YAW_RATE_RAD_S:
            rate = wrap_pi(psi - self.psi_up) / p.tau_up_s - p.sway_gain_rad_m * v
            if dist > p.radius_m:                # pushed out: the way back is upstream
                rate += p.return_gain_1_s * wrap_pi(math.atan2(de, dn) - self.psi_up)
            self.psi_up = wrap_pi(self.psi_up + dt * rate)
        self.psi_d = psi_cmd % (2.0 * math.pi)

    def _sense(self, t: float, n: float, e: float, u: float, v: float) -> None:
        p = self.p
        if self._sense_from is None:
            if math.hypot(u, v) < STOPPED_M_S:
                self._sense_from = (n, e, t)
            return
        n0, e0, t0 = self._sense_from
        moved = math.hypot(n - n0, e - e0)
        if moved >= p.sense_distance_m or (t - t0 >= p.sense_time_s and moved > 0.2):
            self.psi_up = math.atan2(e0 - e, n0 - n)      # back along the drift
            self.phase = KEEP
        elif t - t0 >= 3.0 * p.sense_time_s:              # no drift at all: keep as it lies
            self.phase = KEEP
