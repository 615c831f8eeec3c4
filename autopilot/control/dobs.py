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
   after allocation, through the motor lag T_m as estimated, 5):

       h*u_dot = tau_x + (m - Y_vdot)*v*r - D(u) + d_x                     (eq. 18, physical signs)
       tau_x = h*(u_r_dot - k_u*(u - u_r)) - (m - Y_vdot)*v*r + D(u) - d_x_hat

   With d_x_hat -> d_x, e_u_dot = -k_u e_u.  A first-order observer plus the proportional
   law is an integral controller whose integrator is fed the *delivered* force, so it
   cannot wind up while a jet is saturated (what the allocation takes is fed forward, 4).

3. Heading.  The plant the heading law has to hold (vessel/, linearised on a straight run
   at v = r = 0, jets at trim; sim.vessel.VesselDynamics.nu_r_dot by differences) is
   UNSTABLE in yaw, not merely neutral.  Table III's "linear" sway damping Y_v = Yv_k|v|
   vanishes at v = 0, so nothing damps sway there, and the sway force Y_r*U*r plus the
   Coriolis term -(m - X_udot)*u*r reach the yaw axis through the added-mass coupling
   (N_vdot, Y_rdot) of M.  The straight run's yaw-rate pole, r_dot = p*r + b*tau_z, has
   p > 0 growing with the speed U and with the displacement, and the true inertia seen by
   the law differs from the nominal by a factor beta (the condition's over the lightship's).
   Once |v| grows the |v|v damping makes the plant stable again -- hence a limit cycle
   rather than a divergence when the loop is too weak.  With the motor lag T_m in the
   loop, a rate gain k on r gives T_m s^2 + (1 - p T_m) s + (beta k - p) = 0: beta k must
   exceed p, and the lag eats the damping term 1 - p T_m.  The law:

       tau_z = (I_z - N_rdot)*(r_r_dot - k1*e_psi - k_r(U)*(r_hat - r_r)) - N_r*r_hat - d_z_hat
       k_r(U) = k2 + k2_per_speed*U          (the destabilising coupling grows with U)
       d_z_hat = (I_z - N_rdot)*k_i*int(e_psi dt),   e_psi = wrap(psi - psi_r)

   a. Rate gain scheduled on the measured speed, never on the payload: the growth of k_r
      with U follows the growth of p, so beta*k_r - p stays positive in every condition.
   b. Motor-lag lead.  The controller models the delivered jet commands (first-order lag
      T_m, from the commands it really sent), hence the delivered moment tau_m, and sends
      tau_cmd = tau_m + (T_m/T_c)*(tau_z - tau_m): the delivered moment then follows tau_z
      with T_c instead of T_m (a lead (T_m s + 1)/(T_c s + 1) on a noiseless state).
   c. Yaw-rate observer.  The gyro's white noise, times k_r*I*T_m/T_c, becomes moment
      noise: near full thrust (the tow) it clips the jets and the yaw-priority allocation
      gives up surge.  So the law uses r_hat, a complementary filter of the gyro and the
      modelled moment, r_hat_dot = tau_m/(I_z - N_rdot) + L*(r - r_hat): noise above L is
      cut while the modelled part passes without lag; what the model leaves out (p*r, beta,
      disturbances) is corrected at L.
   d. No Munk term.  Eq. (23)'s -(-X_udot + Y_vdot)*u*v is not compensated: the model's own
      eq. (8) scales the Y_vdot part of C_A by 1/200, so what is left is small and the
      integral absorbs it, while the unscaled term was positive v feedback on the state the
      EKF knows least.
   k1 and k_i set the slow heading poles (nominal cubic s^3 + k_r s^2 + k1 s + k_i).
   d_z_hat is bounded and held (conditional integration) while the moment it would grow
   exceeds what the jets can make.

4. Yaw-priority allocation (allocation.allocate_yaw_priority): when a jet would exceed
   0..1 the yaw moment is kept and surge is given up; ``saturated`` reports it.  Every tick's
   moment is kept, its noise too (3c): the heading plant is unstable (3), and the moment's
   fast part is the phase that holds it -- an allocation that dropped the moment's fast part
   at full thrust to keep surge would leave the loop a low-passed moment whenever the jets sit
   at full, and it limit-cycles (most at high speed, where p is largest).
   The cost: at full thrust (the tow into the wind) a jet near full cannot swing above full,
   so the allocation lowers the common mode on every tick a noise swing reaches the top, and a
   zero-mean moment noise becomes a steady loss of surge force.  The surge observer (2) sees
   the delivered force, so it does not wind up -- and for the same reason never makes that
   loss up: the boat would sit below its speed by the mean loss over h*k_u.  So the loss is
   fed forward: the surge force the allocation took (the request less what it allocated, on
   the ticks it changed the request), low-passed at the surge observer's bandwidth, is added
   to the next request.  It is bounded to [0, 2 T_jet_max - tau_x] -- it never asks for more
   than full thrust, so where the speed is out of reach it is zero and nothing winds up -- and
   it is exactly zero where nothing is clipped, so the unsaturated loop, its linearised
   margins (5f) and every trial that does not reach full thrust are unchanged.  With the
   common mode asked up to full, the allocation keeps the per-tick moment and takes only
   what the moment really needs on average, which at full thrust is the mean |tau_z| rather
   than |mean tau_z|: the speed still gives way when the mean moment (a gust on the bow)
   leaves the jets too little, by design.

5. The boat it was not tuned on.  Over the plant box of sim/plant.py (motor lag, surge drag,
   yaw damping, yaw inertia, thrust, jet asymmetry, sensor latency) the heading loop of 3
   meets:
   a. Inertia and thrust: beta and p move together, and less thrust takes loop gain.  The
      unstable plant needs a least gain as well as a greatest: the loop must keep a lower
      gain margin over the box, which the fixed gains of 3 are chosen to cover.
   b. The lag is what breaks it.  The lead of 3b cancels the lag it believes; jets slower
      than that take more phase at crossover than the loop has, and it limit-cycles.  No
      fixed lead covers the box (benchmarks/fixed_lead_search.py searches T_m, T_c, k2 and
      k2_per_speed): a lead built for slow jets multiplies the gyro noise in the moment, and
      the yaw-priority allocation gives up surge for the noise.
   So the lead (3b), the delivered-moment model of the rate observer (3c) and the surge
   observer (2) use an on-line estimate of T_m (lag.py):
   c. The estimate comes from the surge channel, where the plant is first order and stable
      (in yaw the unknown unstable pole p would be read as lag): a surge-force dither
      (lag_dither_N at dither_omega_rad_s), and two lock-ins on the commanded common-mode
      force and the measured surge acceleration (ControlInput.u_dot_m_s2, the IMU through
      the EKF; the EKF's speed carries too much GPS-velocity noise at the dither's
      frequency).  Their phase is atan(D_eff/(w h)) - atan(w T_m) - w dt/2 (lag.py, eq. 1),
      solved for T_m.
   d. In steady cruise only (speed references steady and met, jets not saturated), for
      lag_learn_s of cruise; then the dither stops and T_m holds.  A fast lag ends it
      early (lag.py: read fast and steady), because there the loop's margins do not depend
      on the estimate while the dither would still be in the nominal trials' windows.  The
      lag belongs to the jets: a reset keeps it, a new controller (a gain change) learns
      again.  lag_dither_N = 0 turns the estimate off (T_m stays motor_lag_s).
   e. Until then T_m = motor_lag_s from cruise speed up: the one lead chosen to keep the
      loop stable over the whole box before anything is learnt.  Slower, p is smaller and
      asks less of the lead, and the belief ramps down to low_speed_lag_s (the vessel
      file's lag) at low speed, so station keeping and manoeuvring fly as before.  T_c stays
      the same for every estimate: a T_c scaled with T_m would give up delay margin at slow
      jets.
   f. The estimate's accuracy, the linearised margins over the box (python -m
      trials.margins: the simulator and this controller differentiated about a straight
      run at v = r = 0, calm, 50 Hz, the least over the box's corners; loop broken at the
      jets' differential or common command) and the flown corners (benchmarks/robustness.py)
      are measured, not stated here: the documentation's Controllers page shows them,
      generated by benchmarks/docs.py.  Sensor latency is not in the linear model: the rate
      loop flies on the gyro and the accelerometers, which are not late; late GPS and
      compass reach only the slow loops through the EKF, and the flown runs cover it.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

from autopilot.control.allocation import allocate_yaw_priority
from autopilot.control.backstepping import shaped_acceleration
from autopilot.control.base import ControlInput, ControlOutput, Controller
from autopilot.control.model import ControlModel, surge_drag_N
from autopilot.control.lag import JET_THRUST_FALLOFF_N_S_M, JetLagEstimator, LagEstimatorConfig, LagSnapshot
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
    surge_observer_bw: float = 0.5         # bandwidth of the surge disturbance observer, 1/s
    surge_disturbance_limit_N: float = 250.0   # bound of the surge disturbance estimate
    heading_ref_omega: float = 0.3         # rad/s, critically damped heading reference
    heading_ref_rate_max_rad_s: float = math.radians(8.0)
    heading_ref_accel_max_rad_s2: float = math.radians(3.0)
    k1: float = 2.0                        # heading-error gain, 1/s^2 (radians)
    k2: float = 3.0                        # yaw-rate-error gain at rest, 1/s
    k2_per_speed: float = 3.0              # its growth with speed, 1/s per m/s: k_r = k2 + k2_per_speed*U
    k_i: float = 0.3                       # heading-error integral gain, 1/s^3
    yaw_disturbance_limit_Nm: float = 100.0   # bound of the integral yaw moment
    motor_lag_s: float = 0.5               # T_m believed at start (the safe one, docstring 5); then estimated
    moment_time_constant_s: float = 0.1    # T_c: the delivered moment follows tau_z this fast
    rate_observer_bw: float = 30.0         # L of the yaw-rate observer, 1/s
    lag_dither_N: float = 4.0              # surge-force dither of the T_m estimate (0: T_m stays motor_lag_s)
    dither_omega_rad_s: float = 3.0        # its frequency
    lag_average_s: float = 10.0            # lock-in averaging time
    lag_follow_s: float = 10.0             # the estimate follows the measured lag this slowly
    lag_learn_s: float = 60.0              # cruise time of the identification, then the dither stops
    low_speed_lag_s: float = 0.2           # T_m believed at start below 0.4 m/s (docstring 5e)
    lag_min_s: float = 0.1                 # lower bound of the estimate
    lag_max_s: float = 0.8                 # upper bound of the estimate

    def __post_init__(self) -> None:
        check_gains(self, positive=tuple(f for f in self.__dataclass_fields__
                                         if f not in ("motor_lag_s", "k2_per_speed", "lag_dither_N")),
                    non_negative=("motor_lag_s", "k2_per_speed", "lag_dither_N"))
        if not self.lag_min_s <= self.motor_lag_s <= self.lag_max_s:
            raise ParameterError(f"DobsGains.motor_lag_s must be within lag_min_s..lag_max_s "
                                 f"({self.lag_min_s!r}..{self.lag_max_s!r} s), got {self.motor_lag_s!r}")
        if self.surge_observer_bw * DT_MAX_S > 1.0:
            raise ParameterError(f"DobsGains.surge_observer_bw must be <= {1.0 / DT_MAX_S} 1/s "
                                 f"(explicit Euler at the longest step), got {self.surge_observer_bw!r}")
        if self.moment_time_constant_s > self.motor_lag_s > 0.0:
            raise ParameterError(f"DobsGains.moment_time_constant_s must be <= motor_lag_s "
                                 f"({self.motor_lag_s!r} s: a lead, not a lag), got {self.moment_time_constant_s!r}")


CRUISE_ACCEL_M_S2 = 0.02                  # the T_m estimate runs in steady cruise only:
CRUISE_TURN_RATE_RAD_S = math.radians(0.5)   # speed and heading references (nearly) steady,
CRUISE_SPEED_ERROR_M_S = 0.05                # the boat on its speed


class HeadingReference:
    """Rate/acceleration-limited, critically damped second-order filter of psi_d."""

    def __init__(self, gains: DobsGains) -> None:
        self.omega = gains.heading_ref_omega
        self.rate_max = gains.heading_ref_rate_max_rad_s
        self.accel_max = gains.heading_ref_accel_max_rad_s2
        self.psi = 0.0
        self.r = 0.0

    def snapshot(self) -> tuple[float, float]:
        return self.psi, self.r

    def restore(self, snapshot: tuple[float, float]) -> None:
        self.psi, self.r = snapshot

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


class YawRateObserver:
    """r_hat of r_dot = tau_m / I (module docstring 3c): gyro corrections at bandwidth L [1/s]."""

    def __init__(self, inertia_kgm2: float, bandwidth_1_s: float) -> None:
        self.inertia = inertia_kgm2
        self.bandwidth = bandwidth_1_s
        self.r_hat = 0.0

    def start(self, r_rad_s: float) -> None:
        self.r_hat = r_rad_s

    def correct(self, r_rad_s: float, dt_s: float) -> float:
        """Blend in the measured rate: r_hat += min(1, L*dt)*(r - r_hat); returns r_hat."""
        self.r_hat += min(1.0, self.bandwidth * dt_s) * (r_rad_s - self.r_hat)
        return self.r_hat

    def predict(self, tau_m_Nm: float, dt_s: float) -> None:
        """Integrate the modelled delivered moment over the coming step."""
        self.r_hat += dt_s * tau_m_Nm / self.inertia


def surge_force_dobs(model: ControlModel, u: float, v: float, r: float, u_r: float,
                     u_r_dot: float, k_u: float, drag_N: float, d_x_hat: float) -> float:
    """Surge law (module docstring, from eq. 19): h(u_r_dot - k_u(u - u_r)) - (m - Y_vdot)vr + D(u) - d_x  [N].

    ``drag_N`` is D(u) = surge_drag_N(model, u), computed once per tick by the caller."""
    return model.h_kg * (u_r_dot - k_u * (u - u_r)) - model.m_sway_kg * v * r + drag_N - d_x_hat


def yaw_moment_dobs(model: ControlModel, U: float, r_hat: float, e_psi: float, r_r: float,
                    r_r_dot: float, k1: float, k_r: float, d_z_hat: float) -> float:
    """Heading law (module docstring 3, from eq. 24): I(r_r_dot - k1 e - k_r(r_hat - r_r)) - N_r r_hat - d_z  [N*m]."""
    return (model.I_yaw_kgm2 * (r_r_dot - k1 * e_psi - k_r * (r_hat - r_r))
            - model.N_r_per_speed * U * r_hat - d_z_hat)


def lead_moment(tau_z_Nm: float, tau_m_Nm: float, motor_lag_s: float, time_constant_s: float) -> float:
    """Motor-lag lead (module docstring 3b): tau_m + (T_m/T_c)(tau_z - tau_m)  [N*m]."""
    return tau_m_Nm + max(1.0, motor_lag_s / time_constant_s) * (tau_z_Nm - tau_m_Nm)


class DobsSnapshot(NamedTuple):
    """What :meth:`DobsController.update` changes."""

    u_r: float | None
    jets: tuple[float, float] | None
    surge_loss_N: float
    d_z_hat: float
    surge_obs: tuple[float, float]
    heading_ref: tuple[float, float]
    r_hat: float
    lag: LagSnapshot


class DobsController(Controller):
    """Reference-model backstepping with surge/yaw disturbance observers, yaw-priority allocation."""

    name = "dobs"

    def __init__(self, model: ControlModel, gains: DobsGains | None = None) -> None:
        self.model = model
        self.gains = g = gains or DobsGains()
        self.surge_obs = DisturbanceObserver(model.h_kg, g.surge_observer_bw, g.surge_disturbance_limit_N)
        self.heading_ref = HeadingReference(g)
        self.rate_obs = YawRateObserver(model.I_yaw_kgm2, g.rate_observer_bw)
        self.moment_arm_m = 0.5 * model.B_m        # eq. (15): tau_z = (T_port - T_stbd) B/2
        config = LagEstimatorConfig(g.lag_dither_N, g.dither_omega_rad_s, g.lag_average_s,
                                    follow_s=g.lag_follow_s, learn_s=g.lag_learn_s,
                                    low_speed_lag_s=g.low_speed_lag_s, lag_min_s=g.lag_min_s,
                                    lag_max_s=g.lag_max_s)
        self.lag = JetLagEstimator(config, g.motor_lag_s, model.h_kg, self._drag_slope)
        self.reset()

    def reset(self) -> None:
        """Forget the references, integrators and observers; the jets' lag estimate is kept."""
        self.u_r: float | None = None   # speed reference state, set on the first update
        self.jets: tuple[float, float] | None = None   # delivered jet commands (after the motor lag)
        self.surge_loss_N = 0.0         # mean surge force the allocation takes at full thrust (docstring 4)
        self.d_z_hat = 0.0              # integral yaw moment = I*k_i*int(e_psi) [N*m]

    def snapshot(self) -> DobsSnapshot:
        return DobsSnapshot(self.u_r, self.jets, self.surge_loss_N, self.d_z_hat, self.surge_obs.snapshot(),
                            self.heading_ref.snapshot(), self.rate_obs.r_hat, self.lag.snapshot())

    def restore(self, snapshot: object) -> None:
        assert isinstance(snapshot, DobsSnapshot), "a snapshot of another kind of controller"
        self.u_r, self.jets, self.surge_loss_N, self.d_z_hat, surge_obs, heading_ref, self.rate_obs.r_hat, lag = snapshot
        self.surge_obs.restore(surge_obs)
        self.heading_ref.restore(heading_ref)
        self.lag.restore(lag)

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
            self.rate_obs.start(r)
        u_r_dot = shaped_acceleration(s.u_d_m_s, self.u_r, g.speed_ref_gain, g.speed_accel_max_m_s2)
        r_r_dot = self.heading_ref.step(s.psi_d_rad, dt)
        self.u_r += dt * u_r_dot
        e_psi = wrap_pi(s.psi_rad - self.heading_ref.psi)
        r_hat = self.rate_obs.correct(r, dt)

        d_x = self.surge_obs.estimate(u)
        d_z = self.d_z_hat
        U = math.hypot(u, v)
        drag = surge_drag_N(model, u)
        tau_x = surge_force_dobs(model, u, v, r, self.u_r, u_r_dot, g.k_u, drag, d_x)
        tau_z = yaw_moment_dobs(model, U, r_hat, e_psi, self.heading_ref.r, r_r_dot, g.k1,
                                g.k2 + g.k2_per_speed * U, d_z)
        T_j, arm = model.T_jet_max_N, self.moment_arm_m
        lag = self.lag.lag_s
        tau_cmd = tau_z if self.jets is None else lead_moment(
            tau_z, self._moment(*self.jets), lag, g.moment_time_constant_s)
        # the T_m estimate's steady cruise (docstring 5d), tested only while it learns
        cruise = (self.lag.learning and U >= self.lag.config.min_speed_m_s
                  and abs(u_r_dot) < CRUISE_ACCEL_M_S2
                  and abs(self.heading_ref.r) < CRUISE_TURN_RATE_RAD_S
                  and abs(u - self.u_r) < CRUISE_SPEED_ERROR_M_S)
        request = tau_x + self.lag.dither_N(cruise) + self.surge_loss_N
        port, stbd, saturated = allocate_yaw_priority(request, tau_cmd, model.B_m, T_j)
        loss = self._allocation_loss(request - T_j * (port + stbd) if saturated else 0.0, tau_x, dt)
        self.lag.update(x.u_dot_m_s2, T_j * (port + stbd), u, -(d_x + JET_THRUST_FALLOFF_N_S_M * u),
                        cruise and not saturated, dt)

        jet_p, jet_s = self._delivered(port, stbd, dt)
        self.rate_obs.predict(self._moment(jet_p, jet_s), dt)
        self.surge_obs.advance(T_j * (jet_p + jet_s) + model.m_sway_kg * v * r - drag, dt)
        if abs(tau_z) < T_j * arm or tau_z * e_psi > 0.0:     # anti-windup: conditional integration
            self.d_z_hat = clamp(d_z + model.I_yaw_kgm2 * g.k_i * e_psi * dt,
                                 -g.yaw_disturbance_limit_Nm, g.yaw_disturbance_limit_Nm)
        return ControlOutput(port, stbd, tau_x, tau_z, saturated, {
            "d_x_hat_N": d_x, "d_z_hat_Nm": d_z, "u_r_m_s": self.u_r,
            "psi_r_rad": self.heading_ref.psi, "r_hat_rad_s": r_hat, "tau_z_cmd_Nm": tau_cmd,
            "motor_lag_s": lag, "surge_loss_N": loss})

    def _allocation_loss(self, taken_N: float, tau_x_N: float, dt_s: float) -> float:
        """The mean surge force the yaw-priority allocation took (docstring 4): ``taken_N``, the
        request less the force allocated (0 on a tick it did not change), low-passed at the surge
        observer's bandwidth, within [0, 2 T_jet_max - tau_x] (never a request above full
        thrust); it is added to the next request  [N]."""
        T_j = self.model.T_jet_max_N
        a = min(1.0, self.gains.surge_observer_bw * dt_s)
        loss = self.surge_loss_N + a * (taken_N - self.surge_loss_N)
        self.surge_loss_N = clamp(loss, 0.0, max(0.0, 2.0 * T_j - tau_x_N))
        return self.surge_loss_N

    def _drag_slope(self, u_m_s: float) -> float:
        """dD/du of the nominal Table II fit, eq. (17)  [N/(m/s)]."""
        return (surge_drag_N(self.model, u_m_s + 0.05) - surge_drag_N(self.model, u_m_s - 0.05)) / 0.1

    def _moment(self, port: float, stbd: float) -> float:
        """Yaw moment of two jet commands, eqs. (1) and (15)  [N*m]."""
        return (port - stbd) * self.model.T_jet_max_N * self.moment_arm_m

    def _delivered(self, port: float, stbd: float, dt_s: float) -> tuple[float, float]:
        """Jet commands after the nominal first-order motor lag (what the observers should see)."""
        p, s = self.jets or (port, stbd)
        a = dt_s / (self.lag.lag_s + dt_s) if dt_s > 0.0 else 0.0
        self.jets = (p + a * (port - p), s + a * (stbd - s))
        return self.jets
