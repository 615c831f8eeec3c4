"""DOBS: backstepping with reference models and disturbance observers (the project's own).

Why neither paper controller gets speed AND heading right (Tables IV-VII): BS has no
integral action, so drag/mass/thrust-model errors leave a speed error, and (22) lowers
its speed setpoint whenever the heading is off; ABS removes the speed error by adapting
a drag model, but its heading law is the same non-integrating PD as BS, scaled by 0.05,
so a steady yaw moment (wind, current, an off-centre tow) leaves a heading error.  Both
clip each jet on its own, so a saturated jet steals yaw moment.

DOBS keeps the feedback-linearising structure of eqs. (19) and (24) on the same nominal
lightship model, at full scale (no 0.5 / 0.05 anti-chatter factors), and adds:

1. Reference models.  The speed setpoint is shaped by the tanh law of eq. (21) applied to
   a reference state u_r (not to the measured u), the heading setpoint by a rate- and
   acceleration-limited critically damped second-order filter (psi_r, r_r, r_r_dot), so the
   tracking laws see small errors and a step in psi_d does not saturate them.

2. Surge: a disturbance observer (observer.py) estimates the lumped force the model does
   not explain -- the thrust lost at speed (eq. 1 is a bollard model), payload mass, drag
   change, tow, wind, current -- from the force actually delivered (eq. 1 on the commands
   after allocation, through the nominal 0.2 s motor lag):

       h*u_dot = tau_x + (m - Y_vdot)*v*r - D(u) + d_x                     (eq. 18, physical signs)
       tau_x = h*(u_r_dot - k_u*(u - u_r)) - (m - Y_vdot)*v*r + D(u) - d_x_hat

   With d_x_hat -> d_x, e_u_dot = -k_u e_u.  A first-order observer plus the proportional
   law is an integral controller whose integrator is fed the *delivered* force, so it
   cannot wind up while a jet is saturated.

3. Heading: eq. (24) with the reference feed-forward and integral action,

       tau_z = (I_z - N_rdot)*(r_r_dot - k1*e_psi - k2*(r - r_r)) - (-X_udot + Y_vdot)*u*v
               - N_r*r - d_z_hat,      d_z_hat = (I_z - N_rdot)*k_i*int(e_psi dt)
       e_psi = wrap(psi - psi_r)

   so a steady yaw moment (wind, current, an off-centre tow) leaves no heading error.
   d_z_hat is bounded and held (conditional integration) while the moment it would grow
   exceeds what the jets can make.  The heading error poles (k1 = 1.2, k2 = 4.0,
   k_i = 0.15) are -3.7 and -0.16 +- 0.13j 1/s.  Why integral action and not a second
   observer: a yaw disturbance observer on the lightship inertia made the heading loop
   oscillate on the full-displacement boat (26 % more yaw inertia, the 0.2 s motor lag and
   the sway-yaw coupling), growing to full differential thrust at any gain tried; the
   strong rate damping k2 is what keeps the full-displacement boat steady.

4. Yaw-priority allocation (allocation.allocate_yaw_priority): when a jet would exceed
   0..1 the yaw moment is kept and surge is given up; ``saturated`` reports it.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from autopilot.control.allocation import allocate_yaw_priority
from autopilot.control.backstepping import shaped_acceleration
from autopilot.control.base import ControlInput, ControlOutput, Controller
from autopilot.control.model import ControlModel, surge_drag_N
from autopilot.control.observer import DisturbanceObserver
from autopilot.control.signals import DT_MAX_S, checked_state, clamp, idle_output, wrap_pi
from autopilot.control.validation import check_gains
from autopilot.errors import ParameterError


@dataclass(frozen=True)
class DobsGains:
    """Gains of the DOBS controller (tuned on the lightship model; see the module docstring)."""

    speed_accel_max_m_s2: float = 0.3      # reference-model acceleration limit, eq. (21) shape
    speed_ref_gain: float = 1.0            # reference-model gain k_a, 1/s
    k_u: float = 1.0                       # surge error gain, 1/s
    surge_observer_bw: float = 0.5         # 1/s
    surge_disturbance_limit_N: float = 250.0
    heading_ref_omega: float = 0.3         # rad/s, critically damped heading reference
    heading_ref_rate_max_rad_s: float = math.radians(8.0)
    heading_ref_accel_max_rad_s2: float = math.radians(3.0)
    k1: float = 1.2                        # heading-error gain, 1/s^2 (radians)
    k2: float = 4.0                        # yaw-rate-error gain, 1/s
    k_i: float = 0.15                      # heading-error integral gain, 1/s^3
    yaw_disturbance_limit_Nm: float = 100.0   # bound of the integral yaw moment
    motor_lag_s: float = 0.2               # nominal motor + jet spool-up time constant

    def __post_init__(self) -> None:
        check_gains(self, positive=tuple(f for f in self.__dataclass_fields__ if f != "motor_lag_s"),
                    non_negative=("motor_lag_s",))
        if self.surge_observer_bw * DT_MAX_S > 1.0:
            raise ParameterError(f"DobsGains.surge_observer_bw must be <= {1.0 / DT_MAX_S} 1/s "
                                 f"(explicit Euler at the longest step), got {self.surge_observer_bw!r}")


class HeadingReference:
    """Rate/acceleration-limited, critically damped second-order filter of psi_d."""

    def __init__(self, gains: DobsGains) -> None:
        self.omega = gains.heading_ref_omega
        self.rate_max = gains.heading_ref_rate_max_rad_s
        self.accel_max = gains.heading_ref_accel_max_rad_s2
        self.psi = 0.0
        self.r = 0.0

    def start(self, psi_rad: float, r_rad_s: float) -> None:
        self.psi = psi_rad
        self.r = clamp(r_rad_s, -self.rate_max, self.rate_max)

    def step(self, psi_d_rad: float, dt_s: float) -> float:
        """Advance by dt; returns the reference yaw acceleration r_r_dot actually taken."""
        w = self.omega
        accel = clamp(w * w * wrap_pi(psi_d_rad - self.psi) - 2.0 * w * self.r,
                      -self.accel_max, self.accel_max)
        r_new = clamp(self.r + dt_s * accel, -self.rate_max, self.rate_max)
        r_dot = (r_new - self.r) / dt_s if dt_s > 0.0 else 0.0
        self.r = r_new
        self.psi = wrap_pi(self.psi + dt_s * r_new)
        return r_dot


def surge_force_dobs(model: ControlModel, u: float, v: float, r: float, u_r: float,
                     u_r_dot: float, k_u: float, d_x_hat: float) -> float:
    """Surge law (module docstring, from eq. 19): h(u_r_dot - k_u(u - u_r)) - (m - Y_vdot)vr + D(u) - d_x  [N]."""
    return (model.h_kg * (u_r_dot - k_u * (u - u_r)) - model.m_sway_kg * v * r
            + surge_drag_N(model, u) - d_x_hat)


def yaw_moment_dobs(model: ControlModel, u: float, v: float, r: float, e_psi: float,
                    r_r: float, r_r_dot: float, k1: float, k2: float, d_z_hat: float) -> float:
    """Heading law (module docstring, from eq. 24) with reference and disturbance terms  [N*m]."""
    N_r = model.N_r_per_speed * math.hypot(u, v)
    return (model.I_yaw_kgm2 * (r_r_dot - k1 * e_psi - k2 * (r - r_r))
            - model.uv_coeff_kg * u * v - N_r * r - d_z_hat)


class DobsController(Controller):
    """Reference-model backstepping with surge/yaw disturbance observers, yaw-priority allocation."""

    name = "dobs"

    def __init__(self, model: ControlModel, gains: DobsGains | None = None) -> None:
        self.model = model
        self.gains = g = gains or DobsGains()
        self.surge_obs = DisturbanceObserver(model.h_kg, g.surge_observer_bw, g.surge_disturbance_limit_N)
        self.heading_ref = HeadingReference(g)
        self.reset()

    def reset(self) -> None:
        self.u_r = None                 # speed reference state, set on the first update
        self.jets = [0.0, 0.0]          # modelled delivered jet commands (after the motor lag)
        self.d_z_hat = 0.0              # integral yaw moment = I*k_i*int(e_psi) [N*m]

    def update(self, x: ControlInput) -> ControlOutput:
        s = checked_state(x)
        if s is None:
            return idle_output()
        g, model, dt = self.gains, self.model, s.dt_s
        u, v, r = s.u_m_s, s.v_m_s, s.r_rad_s
        if self.u_r is None:
            self.u_r = u
            self.surge_obs.start(u)
            self.heading_ref.start(s.psi_rad, r)
            self.jets = [None, None]
        u_r_dot = shaped_acceleration(s.u_d_m_s, self.u_r, g.speed_ref_gain, g.speed_accel_max_m_s2)
        r_r_dot = self.heading_ref.step(s.psi_d_rad, dt)
        self.u_r += dt * u_r_dot
        e_psi = wrap_pi(s.psi_rad - self.heading_ref.psi)

        d_x = self.surge_obs.estimate(u)
        d_z = self.d_z_hat
        tau_x = surge_force_dobs(model, u, v, r, self.u_r, u_r_dot, g.k_u, d_x)
        tau_z = yaw_moment_dobs(model, u, v, r, e_psi, self.heading_ref.r, r_r_dot, g.k1, g.k2, d_z)
        T_j, B = model.T_jet_max_N, model.B_m
        port, stbd, saturated = allocate_yaw_priority(tau_x, tau_z, B, T_j)

        jet_p, jet_s = self._delivered(port, stbd, dt)
        self.surge_obs.advance(T_j * (jet_p + jet_s) + model.m_sway_kg * v * r - surge_drag_N(model, u), dt)
        if abs(tau_z) < T_j * 0.5 * B or tau_z * e_psi > 0.0:     # anti-windup: conditional integration
            self.d_z_hat = clamp(d_z + model.I_yaw_kgm2 * g.k_i * e_psi * dt,
                                 -g.yaw_disturbance_limit_Nm, g.yaw_disturbance_limit_Nm)
        return ControlOutput(port, stbd, tau_x, tau_z, saturated, {
            "d_x_hat_N": d_x, "d_z_hat_Nm": d_z, "u_r_m_s": self.u_r,
            "psi_r_rad": self.heading_ref.psi})

    def _delivered(self, port: float, stbd: float, dt_s: float) -> tuple[float, float]:
        """Jet commands after the nominal first-order motor lag (what the observers should see)."""
        p, s = self.jets
        if p is None:
            p, s = port, stbd
        a = dt_s / (self.gains.motor_lag_s + dt_s) if dt_s > 0.0 else 0.0
        self.jets = [p + a * (port - p), s + a * (stbd - s)]
        return self.jets[0], self.jets[1]
