"""Navigation EKF: IMU-driven dead reckoning corrected by GPS position/velocity and the compass.

State (local north-east frame of ``hal.geodesy.LocalFrame``, body axes x fwd, y stbd):

    x = [north_m, east_m, psi_rad, u_m_s, v_m_s, r_rad_s, b_g_rad_s, b_ax_m_s2, b_ay_m_s2]

u, v are body-axis velocities over ground, r the yaw rate, b_g the gyro z bias and b_ax,
b_ay the accelerometer x/y biases.  The accelerometer biases are added to the minimum
state of the issue because an uncompensated bias of a few cm/s^2 integrates straight into
the surge speed between GPS velocity fixes; GPS velocity makes them observable.

Prediction (every control tick) uses the tick's IMU sample as the input (the autopilot hands
it the mean of the tick's samples, ``autopilot.inputs.tick_mean``): r = gyro_z - b_g,
u_dot = a_x - b_ax + v r and v_dot = a_y - b_ay - u r (the IMU measures a_x = u_dot - v r,
a_y = v_dot + u r plus gravity, removed with the MTi's roll and pitch), and the kinematics
of eq. (4)-(6).  Without a fresh IMU sample the rates are held constant and the covariance
grows with a white acceleration model.  filterpy's ExtendedKalmanFilter does the
covariance algebra (P = F P F' + Q and the Joseph-form update); F, Q and H are written with
scalar math into preallocated arrays, because this runs in the 50 Hz tick.

Updates: GPS position (lat/lon through the frame), GPS north/east velocity (relates to u,
v and psi), compass heading (innovation wrapped to [-pi, pi), heading state kept wrapped).
Each is gated by its Mahalanobis distance (see ``gate.InnovationGate``).

Known simplifications: measurements are applied at the filter's current time (no latency
compensation; the MTi-G's GPS and the compass are timestamped on arrival); no GPS antenna
lever arm; heading rate psi_dot = r (level vessel, as in the paper's 3-DOF model).  GPS
position error is correlated (Gauss-Markov, about a minute), so the filter's position
sigma is a lower bound of the true error; the GPS position noise is never less than
``gps_pos_sigma_floor_m`` so position fixes barely move heading and speed, which come from
the compass and GPS velocity.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from autopilot.estimation.covariance import CovarianceEkf
from autopilot.estimation.gate import Innovation, InnovationGate, Verdict
from autopilot.estimation.params import EkfParams
from autopilot.status import Estimate
from hal.geodesy import LocalFrame, wrap_pi
from hal.interfaces import CompassHeading, GpsFix, ImuSample

STATE_NAMES = ("north_m", "east_m", "psi_rad", "u_m_s", "v_m_s", "r_rad_s",
               "gyro_bias_rad_s", "accel_bias_x_m_s2", "accel_bias_y_m_s2")
N, E, PSI, U, V, R, BG, BAX, BAY = range(len(STATE_NAMES))
DIM_X = len(STATE_NAMES)
GRAVITY_M_S2 = 9.80665
Q_DT_TOLERANCE = 1e-3      # reuse the process noise of a step whose dt differs by < 0.1 %
MAX_PREDICT_STEPS = 200    # a longer gap (the process was stopped) is crossed in this many steps


def kinematic_acceleration(imu: ImuSample) -> tuple[float, float]:
    """Body-axis acceleration (a_x, a_y) from the specific force the accelerometer measures.

    f = a - g_b with g_b = g [-sin(theta), cos(theta) sin(phi), cos(theta) cos(phi)] in body
    axes (z down), so a_x = f_x - g sin(theta), a_y = f_y + g cos(theta) sin(phi).  Without a
    valid attitude from the IMU (its filter not converged) the boat is taken as level.
    """
    if not imu.orientation_ok:
        return imu.accel_x_m_s2, imu.accel_y_m_s2
    g = GRAVITY_M_S2
    return (imu.accel_x_m_s2 - g * math.sin(imu.pitch_rad),
            imu.accel_y_m_s2 + g * math.cos(imu.pitch_rad) * math.sin(imu.roll_rad))


def propagate_with_imu(xs: list[float], dt_s: float, r_m: float, a_x: float, a_y: float) -> list[float]:
    """One Euler step of eq. (4)-(6) with the IMU as input: eta_dot = J(psi) nu, psi_dot = r.

    ``r_m`` is the bias-corrected gyro rate, ``a_x``/``a_y`` the bias-corrected body
    accelerations: u_dot = a_x + v r, v_dot = a_y - u r.
    """
    n, e, psi, u, v, _, bg, bax, bay = xs
    c, s = math.cos(psi), math.sin(psi)
    return [n + dt_s * (u * c - v * s), e + dt_s * (u * s + v * c), wrap_pi(psi + dt_s * r_m),
            u + dt_s * (a_x + v * r_m), v + dt_s * (a_y - u * r_m), r_m, bg, bax, bay]


def propagate_constant_rates(xs: list[float], dt_s: float) -> list[float]:
    """One Euler step of eq. (4)-(6) holding u, v, r constant (no IMU)."""
    n, e, psi, u, v, r, bg, bax, bay = xs
    c, s = math.cos(psi), math.sin(psi)
    return [n + dt_s * (u * c - v * s), e + dt_s * (u * s + v * c), wrap_pi(psi + dt_s * r),
            u, v, r, bg, bax, bay]


def gps_velocity(psi: float, u: float, v: float) -> tuple[float, float]:
    """North/east velocity over ground from body velocities, eq. (6): [vN, vE] = R(psi) [u, v]."""
    c, s = math.cos(psi), math.sin(psi)
    return u * c - v * s, u * s + v * c


def _kinematics_jacobian(F: np.ndarray, dt_s: float, psi: float, u: float, v: float) -> None:
    """Rows north, east of the Jacobian of one Euler step of eq. (6) w.r.t. psi, u, v."""
    c, s = math.cos(psi), math.sin(psi)
    F[N, PSI] = -dt_s * (u * s + v * c)
    F[N, U] = dt_s * c
    F[N, V] = -dt_s * s
    F[E, PSI] = dt_s * (u * c - v * s)
    F[E, U] = dt_s * s
    F[E, V] = dt_s * c


def imu_step_jacobian(F: np.ndarray, dt_s: float, psi: float, u: float, v: float, r_m: float) -> None:
    """Write into F (identity elsewhere, F[R, R] = 0, F[R, BG] = -1) the Jacobian of
    ``propagate_with_imu`` w.r.t. the state, with r_m = gyro_z - b_g and a = f - b_a."""
    _kinematics_jacobian(F, dt_s, psi, u, v)
    F[PSI, BG] = -dt_s
    F[U, V] = dt_s * r_m
    F[U, BG] = -dt_s * v
    F[U, BAX] = -dt_s
    F[V, U] = -dt_s * r_m
    F[V, BG] = dt_s * u
    F[V, BAY] = -dt_s


def constant_rate_step_jacobian(F: np.ndarray, dt_s: float, psi: float, u: float, v: float) -> None:
    """Write into F (identity elsewhere) the Jacobian of ``propagate_constant_rates``."""
    _kinematics_jacobian(F, dt_s, psi, u, v)
    F[PSI, R] = dt_s


def gps_velocity_jacobian(H: np.ndarray, psi: float, u: float, v: float) -> None:
    """Write into the 2 x 9 H the Jacobian of ``gps_velocity`` w.r.t. (psi, u, v)."""
    c, s = math.cos(psi), math.sin(psi)
    H[0, PSI], H[0, U], H[0, V] = -u * s - v * c, c, -s
    H[1, PSI], H[1, U], H[1, V] = u * c - v * s, s, c


def _given(_x: np.ndarray, value: np.ndarray) -> np.ndarray:
    """HJacobian / Hx callback handing filterpy a value computed beforehand with scalar math."""
    return value


def _heading_residual(z: np.ndarray, hx: np.ndarray) -> np.ndarray:
    """Compass residual wrapped to [-pi, pi), so 359 deg vs 1 deg is a 2 deg innovation."""
    y = z - hx
    y[0, 0] = wrap_pi(float(y[0, 0]))
    return y


@dataclass(slots=True)
class EkfCounters:
    predicts: int = 0
    stale_predicts: int = 0     # steps without a fresh IMU sample
    gps_no_fix: int = 0         # fixes flagged invalid by the receiver
    gps_no_velocity: int = 0    # fixes without a velocity (position fused alone)
    imu_no_attitude: int = 0    # IMU samples without a valid attitude (level assumed)
    bad_inputs: int = 0         # non-finite or malformed measurements, ignored
    last_error: str = ""


class NavigationEkf:
    """The navigation filter.  ``predict`` every control tick, ``update_*`` as data arrive."""

    def __init__(self, frame: LocalFrame, params: EkfParams | None = None) -> None:
        if not isinstance(frame, LocalFrame):
            raise TypeError(f"frame must be a hal.geodesy.LocalFrame, not {type(frame).__name__}")
        params = EkfParams() if params is None else params
        if not isinstance(params, EkfParams):
            raise TypeError(f"params must be EkfParams, not {type(params).__name__}")
        self.frame = frame
        self.params = params
        p = params
        kf = CovarianceEkf(DIM_X, 1)
        kf.P = np.diag(np.array([p.init_pos_sigma_m, p.init_pos_sigma_m, p.init_psi_sigma_rad,
                                 p.init_vel_sigma_m_s, p.init_vel_sigma_m_s, p.init_r_sigma_rad_s,
                                 p.init_gyro_bias_sigma_rad_s, p.init_accel_bias_sigma_m_s2,
                                 p.init_accel_bias_sigma_m_s2]) ** 2)
        self._kf = kf
        self._init_var = np.diag(kf.P).copy()
        self._x_next = np.zeros((DIM_X, 1))
        self._F_imu = np.eye(DIM_X)
        self._F_imu[R, R] = 0.0
        self._F_imu[R, BG] = -1.0
        self._F_stale = np.eye(DIM_X)
        self._Q_imu = np.zeros((DIM_X, DIM_X))
        self._Q_stale = np.zeros((DIM_X, DIM_X))
        self._q_imu_dt_s = self._q_stale_dt_s = -1.0      # dt the cached Q matrices were built for
        # stacked GPS model, rows: north, east (position), north, east (velocity)
        self._H_gps = np.zeros((4, DIM_X))
        self._H_gps[0, N] = self._H_gps[1, E] = 1.0
        self._z_gps = np.zeros((4, 1))
        self._hx_gps = np.zeros((4, 1))
        self._R_gps = np.diag([1.0, 1.0, p.gps_vel_sigma_m_s ** 2, p.gps_vel_sigma_m_s ** 2])
        self._H_psi = np.zeros((1, DIM_X))
        self._H_psi[0, PSI] = 1.0
        self._R_psi = np.array([[p.compass_sigma_rad ** 2]])
        self._z_psi = np.zeros((1, 1))
        self._hx_psi = np.zeros((1, 1))
        self.gps_pos_gate = InnovationGate("gps_pos", p.gps_pos_gate_chi2, p.gps_reset_count,
                                           p.gps_reset_after_s)
        self.gps_vel_gate = InnovationGate("gps_vel", p.gps_vel_gate_chi2, p.gps_reset_count,
                                           p.gps_reset_after_s)
        # no forced reset for the compass: a frozen compass repeating one value must not win
        self.compass_gate = InnovationGate("compass", p.compass_gate_chi2)
        self.counters = EkfCounters()
        self.last_innovation: Innovation | None = None
        self.innovations: dict[str, Innovation] = {}
        self.t_s: float | None = None
        self._imu: ImuSample | None = None      # latest good IMU sample
        self._imu_accel = (0.0, 0.0)            # its kinematic_acceleration (a_x, a_y), m/s^2
        self._last_imu_t_s = -math.inf
        self._last_gps_t_s = -math.inf
        self.converged = False

    # ------------------------------------------------------------------ inspection
    @property
    def x(self) -> np.ndarray:
        """Copy of the state vector, shape (9,), order STATE_NAMES."""
        return self._kf.x[:, 0].copy()

    @x.setter
    def x(self, value) -> None:
        arr = _checked_array("x", value, (DIM_X,))
        arr[PSI] = wrap_pi(float(arr[PSI]))
        self._kf.x = arr.reshape(DIM_X, 1)

    @property
    def P(self) -> np.ndarray:
        """Copy of the state covariance, shape (9, 9)."""
        return self._kf.P.copy()

    @P.setter
    def P(self, value) -> None:
        arr = _checked_array("P", value, (DIM_X, DIM_X))
        if not np.allclose(arr, arr.T) or np.any(np.diag(arr) < 0.0):
            raise ValueError("P must be symmetric with a non-negative diagonal")
        self._kf.P = arr

    @property
    def pos_sigma_m(self) -> float:
        """Horizontal position sigma, sqrt(P_nn + P_ee)."""
        P = self._kf.P
        return math.sqrt(P[N, N] + P[E, E])

    @property
    def psi_sigma_rad(self) -> float:
        return math.sqrt(self._kf.P[PSI, PSI])

    @property
    def imu_ok(self) -> bool:
        return self.t_s is not None and self.t_s - self._last_imu_t_s <= self.params.imu_timeout_s

    @property
    def gps_ok(self) -> bool:
        """An accepted GPS position within ``gps_timeout_s``; False means dead reckoning."""
        return self.t_s is not None and self.t_s - self._last_gps_t_s <= self.params.gps_timeout_s

    @property
    def healthy(self) -> bool:
        """Converged, and position and heading sigmas inside their limits.

        A stale IMU is not unhealthy by itself: the filter dead-reckons on constant rates
        while its covariance grows (so a long gap ends here); the autopilot's IMU failsafe
        (FS_IMU_TIMEOUT) judges the IMU.  ``imu_ok`` says whether it is fresh."""
        return self._healthy(self.pos_sigma_m, self.psi_sigma_rad)

    def _healthy(self, pos_sigma_m: float, psi_sigma_rad: float) -> bool:
        p = self.params
        return (self.converged and pos_sigma_m <= p.max_pos_sigma_m
                and psi_sigma_rad <= p.max_psi_sigma_rad)

    def surge_acceleration(self) -> float:
        """du/dt over ground from the latest IMU sample, bias removed: a_x - b_ax + v r  [m/s^2]
        (NaN before the first sample or when the IMU is stale)."""
        imu = self._imu
        if imu is None or not self.imu_ok:
            return math.nan
        _, _, _, _, v, r, _, bax, _ = self._kf.x[:, 0].tolist()
        return self._imu_accel[0] - bax + v * r

    def estimate(self, t_s: float | None = None) -> Estimate:
        """The navigation solution, stamped ``t_s`` (default: the filter's time)."""
        n, e, psi, u, v, r, bg, _, _ = self._kf.x[:, 0].tolist()
        stamp = self.t_s if t_s is None else t_s
        P = self._kf.P
        pos_sigma_m, psi_sigma_rad = math.sqrt(P.item(N, N) + P.item(E, E)), math.sqrt(P.item(PSI, PSI))
        return Estimate(0.0 if stamp is None else stamp, n, e, psi, u, v, r, bg,
                        pos_sigma_m, psi_sigma_rad, self._healthy(pos_sigma_m, psi_sigma_rad),
                        self.gps_ok, self.frame)

    # ------------------------------------------------------------------ prediction
    def predict(self, t_s: float, imu: ImuSample | None) -> None:
        """Propagate the state to ``t_s`` with the latest IMU sample.

        ``imu`` None means no new sample this tick: the last one holds while it is younger
        than ``imu_timeout_s``; after that the IMU is stale, u, v and r are held constant and
        the covariance grows (white-acceleration model).  Intervals longer than
        ``max_step_s`` are split into sub-steps, at most ``MAX_PREDICT_STEPS`` of them: a gap of
        hours (a process stopped and resumed) costs the next tick no more than 10 s of
        sub-steps do, and by then the IMU is stale and the covariance past healthy.  Bad input
        never raises: a non-finite time or IMU value, or a time before the filter's (a
        non-monotonic caller), is counted in ``counters`` and ignored.
        """
        if imu is not None:
            if not _imu_finite(imu):
                self._bad_input(f"IMU sample at t={imu.t_s} has a non-finite value")
            elif imu.t_s >= self._last_imu_t_s:
                self._imu, self._last_imu_t_s = imu, imu.t_s
                self._imu_accel = kinematic_acceleration(imu)
                if not imu.orientation_ok:
                    self.counters.imu_no_attitude += 1
        if not math.isfinite(t_s):
            self._bad_input(f"predict: t_s={t_s!r} is not finite")
            return
        if self.t_s is None:
            self.t_s = t_s
        dt_s = t_s - self.t_s
        if dt_s < 0.0:
            self._bad_input(f"predict: t_s={t_s} is before the filter time {self.t_s} (clock not monotonic)")
            return
        if dt_s == 0.0:
            return
        imu_input = self._imu if t_s - self._last_imu_t_s <= self.params.imu_timeout_s else None
        steps = min(MAX_PREDICT_STEPS, max(1, math.ceil(dt_s / self.params.max_step_s - 1e-9)))
        h_s = dt_s / steps
        for _ in range(steps):
            if imu_input is None:
                self._predict_stale(h_s)
            else:
                self._predict_imu(h_s, imu_input.gyro_z_rad_s, *self._imu_accel)
        self.t_s = t_s

    def _predict_imu(self, dt: float, gyro_z: float, a_x: float, a_y: float) -> None:
        """One step driven by the IMU's yaw rate and kinematic acceleration (bias not removed)."""
        xs = self._kf.x[:, 0].tolist()
        _, _, psi, u, v, _, bg, bax, bay = xs
        r_m = gyro_z - bg
        self._x_next[:, 0] = propagate_with_imu(xs, dt, r_m, a_x - bax, a_y - bay)
        F = self._F_imu
        imu_step_jacobian(F, dt, psi, u, v, r_m)
        if abs(dt - self._q_imu_dt_s) > Q_DT_TOLERANCE * dt:
            self._fill_q_imu(dt)
        self._kf.F, self._kf.Q = F, self._Q_imu
        self._kf.predict(u=self._x_next)
        self.counters.predicts += 1

    def _predict_stale(self, dt: float) -> None:
        xs = self._kf.x[:, 0].tolist()
        _, _, psi, u, v, _, _, _, _ = xs
        self._x_next[:, 0] = propagate_constant_rates(xs, dt)
        F = self._F_stale
        constant_rate_step_jacobian(F, dt, psi, u, v)
        if abs(dt - self._q_stale_dt_s) > Q_DT_TOLERANCE * dt:
            self._fill_q_stale(dt)
        self._kf.F, self._kf.Q = F, self._Q_stale
        self._kf.predict(u=self._x_next)
        self.counters.predicts += 1
        self.counters.stale_predicts += 1

    def _fill_q_imu(self, dt: float) -> None:
        """Process noise of one IMU-driven step of ``dt`` seconds."""
        p, Q = self.params, self._Q_imu
        var_g = p.gyro_noise_rad_s ** 2          # one gyro sample drives both r and psi
        Q[N, N] = Q[E, E] = p.pos_walk_m_rt_s ** 2 * dt
        Q[PSI, PSI] = var_g * dt * dt
        Q[PSI, R] = Q[R, PSI] = var_g * dt
        Q[R, R] = var_g
        Q[U, U] = Q[V, V] = p.accel_noise_m_s2 ** 2 * dt
        self._fill_q_biases(Q, dt)
        self._q_imu_dt_s = dt

    def _fill_q_stale(self, dt: float) -> None:
        """Process noise of one constant-rate step: white accelerations drive u, v and r."""
        p, Q = self.params, self._Q_stale
        q_r = p.stale_yaw_accel_rad_s2 ** 2     # r is a random walk, psi its integral
        Q[N, N] = Q[E, E] = p.pos_walk_m_rt_s ** 2 * dt
        Q[PSI, PSI] = q_r * dt ** 3 / 3.0
        Q[PSI, R] = Q[R, PSI] = q_r * dt * dt / 2.0
        Q[R, R] = q_r * dt
        Q[U, U] = Q[V, V] = p.stale_accel_m_s2 ** 2 * dt
        self._fill_q_biases(Q, dt)
        self._q_stale_dt_s = dt

    def _fill_q_biases(self, Q: np.ndarray, dt: float) -> None:
        p = self.params
        Q[BG, BG] = p.gyro_bias_walk_rad_s_rt_s ** 2 * dt
        Q[BAX, BAX] = Q[BAY, BAY] = p.accel_bias_walk_m_s2_rt_s ** 2 * dt

    # ------------------------------------------------------------------ updates
    def update_gps(self, fix: GpsFix) -> bool:
        """Fuse a GPS fix; True if its position was accepted (False: no fix, bad or gated out).

        Position and velocity are gated separately, so a position glitch does not throw away
        a good velocity.  Velocity is used only once the heading is initialised, and only
        when the receiver gave one (``fix.vel_ok``).
        """
        if not fix.fix_ok:
            self.counters.gps_no_fix += 1
            return False
        if not fix.valid:
            self._bad_input(f"GPS fix at t={fix.t_s} has a non-finite or out-of-range value")
            return False
        if not fix.vel_ok:
            self.counters.gps_no_velocity += 1
        north_m, east_m, _ = self.frame.to_ned(fix.lat_deg, fix.lon_deg, fix.alt_m)
        sigma_m = max(fix.hacc_m, self.params.gps_pos_sigma_floor_m)
        pos_ok = self._gate_position(fix.t_s, north_m, east_m, sigma_m)
        vel_ok = (fix.vel_ok and self.compass_gate.initialised
                  and self._gate_velocity(fix.t_s, fix.vel_north_m_s, fix.vel_east_m_s))
        if pos_ok or vel_ok:
            rows = slice(0 if pos_ok else 2, 4 if vel_ok else 2)
            z = self._z_gps
            z[0, 0], z[1, 0], z[2, 0], z[3, 0] = north_m, east_m, fix.vel_north_m_s, fix.vel_east_m_s
            self._update(z[rows], self._R_gps[rows, rows], self._H_gps[rows], self._hx_gps[rows])
        if pos_ok:
            self._last_gps_t_s = max(self._last_gps_t_s, self.t_s if self.t_s is not None else fix.t_s)
        self._check_converged()
        return pos_ok

    def update_compass(self, heading: CompassHeading) -> bool:
        """Fuse a compass heading; True if accepted (False: non-finite or gated out)."""
        if not (math.isfinite(heading.t_s) and math.isfinite(heading.heading_rad)):
            self._bad_input(f"compass heading at t={heading.t_s} is not finite")
            return False
        kf = self._kf
        psi = float(kf.x[PSI, 0])
        y = wrap_pi(heading.heading_rad - psi)
        nis = y * y / (kf.P[PSI, PSI] + self._R_psi[0, 0])
        verdict = self._gate(self.compass_gate, heading.t_s, (y,), nis, (PSI,))
        if verdict is Verdict.REJECT:
            return False
        self._z_psi[0, 0], self._hx_psi[0, 0] = heading.heading_rad, psi
        self._update(self._z_psi, self._R_psi, self._H_psi, self._hx_psi, _heading_residual)
        kf.x[PSI, 0] = wrap_pi(float(kf.x[PSI, 0]))
        self._check_converged()
        return True

    def _update(self, z: np.ndarray, R: np.ndarray, H: np.ndarray, hx: np.ndarray,
                residual=np.subtract) -> None:
        """filterpy's EKF update with the model evaluated beforehand (H, h(x)) and noise R.

        R is handed over as the filter's own ``R`` (filterpy's default) rather than as an
        override: the same matrices, without filterpy re-checking whether it is a scalar.
        filterpy keeps a copy of z, not z itself, so z and hx may be reused buffers."""
        kf = self._kf
        kf.R = R
        kf.update(z, _given, _given, args=(H,), hx_args=(hx,), residual=residual)

    def _gate_position(self, t_s: float, north_m: float, east_m: float, sigma_m: float) -> bool:
        """Gate the GPS position; fill rows 0-1 of the stacked GPS model (z = [n, e])."""
        kf = self._kf
        n, e = float(kf.x[N, 0]), float(kf.x[E, 0])
        var = sigma_m * sigma_m
        y0, y1 = north_m - n, east_m - e
        P = kf.P
        nis = _nis2(y0, y1, P[N, N] + var, P[N, E], P[E, E] + var)
        if self._gate(self.gps_pos_gate, t_s, (y0, y1), nis, (N, E)) is Verdict.REJECT:
            return False
        self._hx_gps[0, 0], self._hx_gps[1, 0] = n, e
        self._R_gps[0, 0] = self._R_gps[1, 1] = var
        return True

    def _gate_velocity(self, t_s: float, vel_north_m_s: float, vel_east_m_s: float) -> bool:
        """Gate the GPS velocity; fill rows 2-3 of the stacked GPS model (z = R(psi) [u, v])."""
        kf = self._kf
        psi, u, v = float(kf.x[PSI, 0]), float(kf.x[U, 0]), float(kf.x[V, 0])
        h0, h1 = gps_velocity(psi, u, v)
        H = self._H_gps[2:4]
        gps_velocity_jacobian(H, psi, u, v)
        S = H @ kf.P @ H.T + self._R_gps[2:4, 2:4]
        y0, y1 = vel_north_m_s - h0, vel_east_m_s - h1
        nis = _nis2(y0, y1, S[0, 0], S[0, 1], S[1, 1])
        if self._gate(self.gps_vel_gate, t_s, (y0, y1), nis, (U, V)) is Verdict.REJECT:
            return False
        self._hx_gps[2, 0], self._hx_gps[3, 0] = h0, h1
        return True

    def _gate(self, gate: InnovationGate, t_s: float, residual: tuple[float, ...], nis: float,
              measured: tuple[int, ...]) -> Verdict:
        verdict = gate.check(nis, t_s)
        record = Innovation(gate.kind, t_s, residual, nis, verdict)
        self.last_innovation = record
        self.innovations[gate.kind] = record
        if verdict is Verdict.RESET:
            self._forget(measured)
        return verdict

    def _forget(self, states: tuple[int, ...]) -> None:
        """Re-initialise the covariance of ``states`` (uncorrelated, initial variance)."""
        P = self._kf.P
        for i in states:
            P[i, :] = 0.0
            P[:, i] = 0.0
            P[i, i] = self._init_var[i]

    def _check_converged(self) -> None:
        p = self.params
        if (not self.converged and self.gps_pos_gate.initialised and self.compass_gate.initialised
                and self.pos_sigma_m <= p.converge_pos_sigma_m and self.psi_sigma_rad <= p.converge_psi_sigma_rad):
            self.converged = True

    def _bad_input(self, reason: str) -> None:
        self.counters.bad_inputs += 1
        self.counters.last_error = reason


def _nis2(y0: float, y1: float, s00: float, s01: float, s11: float) -> float:
    """Mahalanobis distance squared y' S^-1 y of a 2-vector (S symmetric 2x2)."""
    det = s00 * s11 - s01 * s01
    return (y0 * y0 * s11 - 2.0 * y0 * y1 * s01 + y1 * y1 * s00) / det


def _imu_finite(imu: ImuSample) -> bool:
    """All values the filter uses are finite (a NaN or inf anywhere makes the sum non-finite);
    the attitude only when the IMU says it is valid (the range checks are the HAL's)."""
    total = imu.t_s + imu.gyro_z_rad_s + imu.accel_x_m_s2 + imu.accel_y_m_s2
    if imu.orientation_ok:
        total += imu.roll_rad + imu.pitch_rad
    return math.isfinite(total)


def _checked_array(name: str, value, shape: tuple[int, ...]) -> np.ndarray:
    arr = np.array(value, dtype=float)
    if arr.shape != shape and not (name == "x" and arr.shape == (DIM_X, 1)):
        raise ValueError(f"{name} must have shape {shape}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} contains non-finite values")
    return arr.reshape(shape)
