"""Output-error fit of the vessel model to the logged manoeuvres (scipy.optimize.least_squares).

Each manoeuvre is replayed through the simulator (``sysid.model.replay``) in windows of
``WINDOW_S``, each started from the measured state under the logged jet commands (multiple
shooting: a replay that never restarts would integrate every gust the model does not know,
and the plant's straight run is unstable in yaw, so it would turn away from a noisy initial
yaw rate where the boat went straight).  The residuals are the measured minus the replayed
estimate, weighted by a nominal noise level per channel:

* acceleration and coast-down tests: surge speed u, with the heading, sway and yaw rate held
  to the measured ones (the surge row of the kernel driven by the boat's actual turning);
* zig-zag and turning tests: u, sway v and yaw rate r, all replayed.

Stages, as identification on the water is done: (1) the surge parameters from the surge
tests, (2) the yaw parameters from the yaw tests with the surge held, (3) all of them together
from every test, started from (1) and (2); the uncertainty comes from stage (3).  Stage (3) is
also where the bollard thrust is pinned: the straight runs see the jets only along the boat's
own curve of speed against throttle, where the bollard term T c and the fall-off k1 u sqrt(c),
k2 u|u| rise nearly together (stage (1) alone, from a .tlog: k1 ~0 against 8.3, the bollard
6-7 % low), while in a turn one jet at full command runs at the speed two reach at 0.6.  The water
current is fitted in every stage, as far as its runs tell it (the surge stage: along the lane
of reciprocal runs), the mean wind in (2) and (3): held at zero in the yaw stage, the current's
0.1 m/s of drift turning round the body axes in a turn was read as wind from the opposite side
(seed 0, full: wind_n -3.2 m/s against 6.0), and the joint stage then pulled the bollard
thrust 21 % off to answer it.  The yaw stage starts its wind from the best of a coarse grid of
winds (``wind_start``: calm and eight directions at two speeds, one model run each), not from
calm: the wind's cost has a minimum on each side, and from calm seed 2 found the wrong one.

Uncertainty: the residuals are correlated in time - a replay integrates the gusts the model
does not know, the navigation filter smooths its errors - so the plain Jacobian covariance
s^2 (J'J)^-1 would be far too optimistic.  The standard errors come from the Jacobian by the
delete-one-window jackknife (``_uncertainty``): the replay window, which restarts from the
measured state, is the unit of correlated data left out.  Intervals are 95 %: fitted +- t
standard errors, t of Student's distribution with (windows - 1) degrees of freedom.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import least_squares
from scipy.signal import savgol_filter
from scipy.stats import t as student_t

from sysid.data import SURGE_KINDS, YAW_KINDS, DataError, Segment
from sysid.model import GROUPS, PARAMETERS, environment_with, lagged, replay, vehicle_with
from vessel import Vehicle, hydro_for

SIGMA = {"u": 0.03, "v": 0.03, "r": 0.003}     # nominal 1-sigma of the estimate (m/s, rad/s)
CHANNELS = {"accel": ("u",), "coast": ("u",), "zigzag": ("u", "v", "r"), "turn": ("u", "v", "r")}
WINDOW_S = {"accel": 15.0, "coast": 15.0, "zigzag": 14.0, "turn": 14.0}   # replay windows
WIND_SECTOR_S = 2.0
MAX_NFEV = 40           # iterations' model runs per stage (not counting the Jacobians')


STRAIGHT_RUNS_NOTE = (
    "thrust from straight runs only: the bollard thrust and its fall-off with speed (k1, k2) are "
    "seen together along the boat's one curve of speed against throttle, so they come with wide "
    "intervals (the thrust at speed, which sets the steady speeds, is well fitted); fly the "
    "turning tests and fit yaw too: one jet at a command runs slower than two, which tells them apart")


class FitError(RuntimeError):
    """The fit did not converge, or the logs do not determine a parameter."""


@dataclass
class FitResult:
    condition: str
    free: list[str]
    values: dict[str, float]                  # every parameter: fitted or held
    stderr: dict[str, float]
    interval: dict[str, tuple[float, float]]
    correlation: np.ndarray
    held: dict[str, float]
    segments: list[Segment]
    rms: dict[str, float]                     # residual RMS per "kind channel"
    nfev: int
    message: str
    notes: list[str] = field(default_factory=list)

    @property
    def sources(self) -> list[str]:
        return sorted({s.rec.source for s in self.segments})


class Problem:
    """Residuals of the segments for the free parameters (in units of their scales)."""

    def __init__(self, segs: list[Segment], base: Vehicle, condition: str, free: list[str],
                 values: dict[str, float]):
        self.segs, self.base, self.condition = segs, base, condition
        self.free, self.start = list(free), dict(values)
        self.scale = np.array([PARAMETERS[n].scale for n in self.free])
        self.windows = [(k, w) for k, seg in enumerate(segs) for w in _windows(seg)]

    def values(self, x: np.ndarray) -> dict[str, float]:
        out = dict(self.start)
        for name, xi, s in zip(self.free, x, self.scale):
            out[name] = self.start[name] + xi * s
        return out

    def x_of(self, values: dict[str, float]) -> np.ndarray:
        return np.array([(values[n] - self.start[n]) / s for n, s in zip(self.free, self.scale)])

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        lo = [(PARAMETERS[n].lo - self.start[n]) / s for n, s in zip(self.free, self.scale)]
        hi = [(PARAMETERS[n].hi - self.start[n]) / s for n, s in zip(self.free, self.scale)]
        return np.array(lo), np.array(hi)

    def simulate(self, values: dict[str, float]) -> list[dict[str, np.ndarray]]:
        """The replayed u, v, r of every segment (NaN where no window predicts)."""
        vehicle = vehicle_with(self.base, self.condition, values)
        env = environment_with(values)
        tau = values["motor_tau_s"]
        out = []
        for seg in self.segs:
            dt = seg.rec.dt_s
            port, stbd = seg.s("port"), seg.s("stbd")
            lag_p, lag_s = lagged(port, tau, dt), lagged(stbd, tau, dt)
            meas = {c: seg.s(c) for c in ("psi", "u", "v", "r")}
            pred = {c: np.full(len(port), np.nan) for c in ("u", "v", "r")}
            for i0, i1 in _windows(seg):
                applied0 = (lag_p[i0 - 1], lag_s[i0 - 1]) if i0 > 0 else (0.0, 0.0)
                x0 = tuple(float(meas[c][i0]) for c in ("psi", "u", "v", "r"))
                forced = (tuple(meas[c][i0:i1 - 1] for c in ("psi", "v", "r"))
                          if seg.kind in SURGE_KINDS else None)
                y = replay(vehicle, self.condition, env, dt, port[i0:i1 - 1], stbd[i0:i1 - 1], x0,
                           applied0, forced)
                for j, c in enumerate(("u", "v", "r"), start=1):
                    pred[c][i0 + 1:i1] = y[:, j]
            out.append(pred)
        return out

    def residual_blocks(self, values: dict[str, float]) -> list[tuple[np.ndarray, np.ndarray]]:
        """Per segment: the (samples, channels) weighted residuals and each row's replay window;
        rows without a prediction (a window's first sample) are dropped."""
        blocks = []
        for seg, pred in zip(self.segs, self.simulate(values)):
            chans = CHANNELS[seg.kind]
            res = np.column_stack([(seg.s(c) - pred[c]) / SIGMA[c] for c in chans])
            window = np.zeros(len(res), dtype=int)
            for w, (i0, i1) in enumerate(_windows(seg)):
                window[i0:i1] = w
            keep = np.isfinite(res).all(axis=1)
            blocks.append((res[keep], window[keep]))
        return blocks

    def __call__(self, x: np.ndarray) -> np.ndarray:
        return np.concatenate([res.ravel() for res, _ in self.residual_blocks(self.values(x))])


def _windows(seg: Segment) -> list[tuple[int, int]]:
    n = seg.i1 - seg.i0
    if not math.isfinite(WINDOW_S[seg.kind]):
        return [(0, n)]
    w = max(2, int(round(WINDOW_S[seg.kind] / seg.rec.dt_s)))
    edges = list(range(0, n - w // 2, w)) + [n]
    return [(a, b) for a, b in zip(edges[:-1], edges[1:]) if b - a > 1]


def _solve(problem: Problem, label: str, tol: Tolerance) -> tuple[dict[str, float], object]:
    lo, hi = problem.bounds()
    x0 = np.clip(np.zeros(len(problem.free)), lo + 1e-9, hi - 1e-9)
    sol = least_squares(problem, x0, bounds=(lo, hi), method="trf", x_scale=1.0, diff_step=1e-4,
                        xtol=tol.xtol, ftol=tol.ftol, gtol=None, max_nfev=MAX_NFEV)
    if sol.status <= 0:
        raise FitError(f"{label}: the fit did not converge ({sol.message.rstrip('.')}; "
                       f"{sol.nfev} model runs, cost {sol.cost:.4g})")
    return problem.values(sol.x), sol


@dataclass(frozen=True, slots=True)
class Tolerance:
    """Convergence of a stage: the step below ``xtol`` (in units of each parameter's scale,
    e.g. 0.02 N/(m/s) of X_u, 1e-4 s of the lag) or the cost falling by less than ``ftol`` of
    itself in an iteration.  The defaults sit far below the standard errors of field data."""

    xtol: float = 1e-3
    ftol: float = 1e-4


def fit(segs: list[Segment], base: Vehicle, condition: str, groups: set[str],
        start: dict[str, float], notes: list[str] | None = None,
        tol: Tolerance = Tolerance()) -> FitResult:
    """Fit the parameter ``groups`` (drag, thrust, lag, yaw, sway, current) from ``start``
    (every parameter's value; those not fitted are held there)."""
    notes = list(notes or [])
    surge = [s for s in segs if s.kind in SURGE_KINDS]
    yaw = [s for s in segs if s.kind in YAW_KINDS]
    free_surge = [n for g in ("drag", "thrust", "lag") if g in groups for n in GROUPS[g]] if surge else []
    free_yaw = [n for g in ("yaw", "sway") if g in groups for n in GROUPS[g]] if yaw else []
    used = (surge if free_surge else []) + (yaw if free_yaw else [])
    if not used:
        raise DataError("nothing to fit: no manoeuvre in the logs serves the parameters asked for")
    if "thrust" in groups and free_surge and not any(s.kind in YAW_KINDS for s in used):
        notes.append(STRAIGHT_RUNS_NOTE)
    current = current_components(used, notes) if "current" in groups else []
    wind = wind_components(used, notes) if "wind" in groups else []
    values = dict(start)
    values.update(surge_initial(surge, base, condition, free_surge, values))
    # each stage fits the current its runs can tell: left out, the surge and yaw terms and the
    # wind would absorb its drift (0.1 m/s over ground turning round the body axes in a turn)
    surge_current = [c for c in current_components(surge, []) if c in current] if surge else []
    stages = [(label, stage_segs, own + nuisance) for label, stage_segs, own, nuisance in
              (("surge", surge, free_surge, surge_current), ("yaw", yaw, free_yaw, current + wind))
              if own]
    free_all = free_surge + free_yaw + current + wind
    if len(stages) != 1 or set(stages[0][2]) != set(free_all):
        stages.append(("joint", used, free_all))
    nfev = 0
    for label, stage_segs, free in stages:
        if label == "yaw" and wind:
            values, runs = wind_start(Problem(stage_segs, base, condition, free, values))
            nfev += runs
        problem = Problem(stage_segs, base, condition, free, values)
        values, sol = _solve(problem, f"{label} stage", tol)
        nfev += sol.nfev
    stderr, corr, rms, windows = _uncertainty(problem, sol)
    for name in free_all:
        if not math.isfinite(stderr[name]):
            raise FitError(f"{name} is not determined by these logs (singular Jacobian): fly the "
                           f"manoeuvres that excite it, or leave its group out of --fit")
    at_bound = [n for n in free_all if not PARAMETERS[n].lo + 1e-6 * PARAMETERS[n].scale
                < values[n] < PARAMETERS[n].hi - 1e-6 * PARAMETERS[n].scale]
    if at_bound:
        notes.append(f"at the edge of its physical range: {', '.join(at_bound)}")
    q = float(student_t.ppf(0.975, max(windows - 1, 1)))
    interval = {n: (values[n] - q * stderr[n], values[n] + q * stderr[n]) for n in free_all}
    held = {n: v for n, v in values.items() if n not in free_all}
    return FitResult(condition, free_all, values, stderr, interval, corr, held, used, rms,
                     nfev, sol.message, notes)


def current_components(segs: list[Segment], notes: list[str]) -> list[str]:
    """Which components of the water current the runs' headings can tell from drag: both when
    they cover two axes (turns do), the one along the axis of reciprocal runs, else none."""
    psi = np.concatenate([s.s("psi")[s.s("u") > 0.5] for s in segs])
    if not len(psi):
        return []
    one_way = abs(np.exp(1j * psi).mean())
    axis = np.exp(2j * psi).mean()
    if abs(axis) < 0.7:
        return list(GROUPS["current"])
    if one_way < 0.5:
        along = math.cos(0.5 * np.angle(axis))
        name, other = ("current_n", "east") if abs(along) >= math.sqrt(0.5) else ("current_e", "north")
        notes.append(f"current: only its component along the runs ({name}) is fitted; the {other} "
                     "component is held at zero (runs on one axis)")
        return [name]
    notes.append("current not fitted (held at zero): every run went the same way; fly reciprocal "
                 "runs (opposite headings) to tell current from drag")
    return []


def wind_components(segs: list[Segment], notes: list[str]) -> list[str]:
    """The mean wind is fitted when the yaw tests point the boat every way (each 45-degree
    sector for WIND_SECTOR_S at least: the turning tests do)."""
    psi = np.concatenate([s.s("psi")[s.s("u") > 0.5] for s in segs if s.kind in YAW_KINDS] or [[]])
    dt = segs[0].rec.dt_s if segs else 1.0
    sectors = np.bincount((np.mod(psi, 2.0 * math.pi) // (math.pi / 4.0)).astype(int), minlength=8)
    if len(psi) and (sectors[:8] * dt >= WIND_SECTOR_S).all():
        return list(GROUPS["wind"])
    notes.append("wind not fitted (held at zero): it needs turning tests (every heading); "
                 "fly the identification in calm weather")
    return []


WIND_START_SPEEDS_M_S = (3.0, 6.0)
WIND_START_DIRECTIONS = 8


def wind_start(problem: Problem) -> tuple[dict[str, float], int]:
    """The yaw stage's start for the mean wind: calm, or one of ``WIND_START_DIRECTIONS``
    directions at each of ``WIND_START_SPEEDS_M_S``, whichever fits the yaw tests best (one
    model run each).  The wind's cost is not convex in its direction: started calm, the yaw
    stage settled on a wind from the opposite side (seed 2: wind_n -4.2 m/s against +6.0),
    and the joint stage then put its surge force into the thrust and its fall-off.
    Returns the start and the number of model runs."""
    candidates = [(0.0, 0.0)] + [
        (speed * math.cos(a), speed * math.sin(a)) for speed in WIND_START_SPEEDS_M_S
        for a in np.arange(WIND_START_DIRECTIONS) * 2.0 * math.pi / WIND_START_DIRECTIONS]
    best, best_cost = problem.start, math.inf
    for wind_n, wind_e in candidates:
        values = dict(problem.start, wind_n=wind_n, wind_e=wind_e)
        cost = float(sum(np.sum(res ** 2) for res, _ in problem.residual_blocks(values)))
        if cost < best_cost:
            best, best_cost = values, cost
    return best, len(candidates)


SURGE_TERMS = ("T_jet_N", "k1", "k2", "X_uu", "X_u")


def surge_initial(segs: list[Segment], base: Vehicle, condition: str, free: list[str],
                  values: dict[str, float]) -> dict[str, float]:
    """Equation-error start for the surge terms: eq. (3)'s surge row along the straight runs,

        (m - X_udot) u_dot = sum_jets (T c - k1 u sqrt(c) - k2 u|u|) - X_uu u|u| - X_u u,

    linear in the terms, regressed on the smoothed speed and its derivative (Savitzky-Golay,
    1 s) with the lagged commands.  Only a start: differentiating noisy data biases it, the
    output-error stages then take over.  Returns {} when it has nothing to offer."""
    names = [n for n in SURGE_TERMS if n in free]
    if not names or not segs:
        return {}
    m11 = hydro_for(base, condition).m_kg - hydro_for(base, condition).X_udot
    rows, rhs = [], []
    for seg in segs:
        dt = seg.rec.dt_s
        n_win = max(5, int(round(1.0 / dt)) | 1)
        if seg.i1 - seg.i0 <= n_win:
            continue
        u = savgol_filter(seg.s("u"), n_win, 2)
        u_dot = savgol_filter(seg.s("u"), n_win, 2, deriv=1, delta=dt)
        jets = [lagged(seg.s(c), values["motor_tau_s"], dt) for c in ("port", "stbd")]
        on = [(c > 0.02).astype(float) for c in jets]
        terms = {"T_jet_N": sum(c * o for c, o in zip(jets, on)),
                 "k1": -sum(u * np.sqrt(np.clip(c, 0.0, None)) * o for c, o in zip(jets, on)),
                 "k2": -sum(u * np.abs(u) * o for o in on),
                 "X_uu": -u * np.abs(u), "X_u": -u}
        y = m11 * u_dot - sum(values[n] * terms[n] for n in SURGE_TERMS if n not in names)
        straight = np.abs(seg.s("r")) < 0.02
        rows.append(np.column_stack([terms[n][straight] for n in names]))
        rhs.append(y[straight])
    if not rows:
        return {}
    theta, *_ = np.linalg.lstsq(np.vstack(rows), np.concatenate(rhs), rcond=None)
    guess = dict(zip(names, theta.tolist()))
    if not all(PARAMETERS[n].lo < guess[n] < PARAMETERS[n].hi for n in names) or \
            guess.get("T_jet_N", 1.0) <= 0.0:
        return {}
    return guess


def _uncertainty(problem: Problem, sol) -> tuple[dict[str, float], np.ndarray, dict[str, float], int]:
    """Standard errors at the solution (delete-one-window jackknife), correlations, residual
    RMS and the number of windows.

    The residuals of one replay window share its start and the gusts and filter errors it
    integrates, so the window is the unit that is left out: theta_(-w) - theta ~
    (J'J - J_w'J_w)^-1 J_w' r_w (the linearised jackknife, CR3 of the cluster-robust family),
    V = (G-1)/G sum_w (d_w - mean d)(d_w - mean d)'."""
    J = sol.jac
    p = len(problem.free)
    A = J.T @ J
    row = 0
    rms: dict[str, list] = {}
    pieces = []
    for seg, (res, window) in zip(problem.segs, problem.residual_blocks(problem.values(sol.x))):
        n, m = res.shape
        Jb = J[row:row + n * m].reshape(n, m, p)
        row += n * m
        for w in np.unique(window):
            Jw = Jb[window == w].reshape(-1, p)
            pieces.append((Jw.T @ Jw, Jw.T @ res[window == w].ravel()))
        for j, c in enumerate(CHANNELS[seg.kind]):
            rms.setdefault(f"{seg.kind} {c}", []).append(res[:, j] * SIGMA[c])
    rms_out = {k: float(np.sqrt(np.mean(np.concatenate(v) ** 2))) for k, v in rms.items()}
    nan = dict.fromkeys(problem.free, math.nan), np.full((p, p), np.nan), rms_out, len(pieces)
    if len(pieces) < 2 or not np.isfinite(A).all() or np.linalg.cond(A) > 1e14:
        return nan
    try:
        d = np.array([np.linalg.solve(A - Aw, sw) for Aw, sw in pieces])
    except np.linalg.LinAlgError:          # one window alone determines a parameter
        return nan
    d -= d.mean(axis=0)
    G = len(pieces)
    cov = (G - 1) / G * (d.T @ d) * np.outer(problem.scale, problem.scale)
    se = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    corr = cov / np.outer(se, se) if (se > 0).all() else np.full_like(cov, np.nan)
    return dict(zip(problem.free, se.tolist())), corr, rms_out, G
