"""Tables and plots of a fit: what was used, the parameters with their uncertainty, data
against the fitted model for each manoeuvre, and the validation summary."""
from __future__ import annotations

import os

import numpy as np

from sysid.data import Segment
from sysid.fit import FitResult, Problem
from sysid.model import PARAMETERS, parameter_values, steady_speed_m_s, vehicle_with
from vessel import Vehicle

STEADY_THROTTLES = (0.6, 0.7, 0.8, 0.9, 1.0)


def segment_lines(segs: list[Segment], notes: list[str]) -> list[str]:
    lines = [f"{len(segs)} manoeuvres used:"]
    lines += [f"  {s.label}: {s.duration_s:.1f} s" for s in segs]
    lines += [f"  note: {n}" for n in notes]
    return lines


def table(result: FitResult, base: Vehicle) -> str:
    """The fitted parameters beside the base file's, then the steady speeds they give."""
    before = parameter_values(base, result.condition)
    rows = [f"fit ({result.condition}, {len(result.segments)} manoeuvres, {result.nfev} model runs):",
            f"  {'parameter':<12} {'fitted':>11} {'s.e.':>9}   {'95 % interval':<24} {'base file':>10}  unit"]
    for n in result.free:
        lo, hi = result.interval[n]
        rows.append(f"  {n:<12} {result.values[n]:11.5g} {result.stderr[n]:9.3g}   "
                    f"[{lo:10.5g}, {hi:10.5g}] {before[n]:10.5g}  {PARAMETERS[n].unit}")
    rms = ", ".join(f"{k} {v:.3g}" for k, v in sorted(result.rms.items()))
    rows.append(f"  residual RMS (m/s, rad/s): {rms}")
    rows += [f"  note: {n}" for n in result.notes]
    fitted = vehicle_with(base, result.condition, result.values)
    rows.append("  steady speed, calm water (m/s): " + ", ".join(
        f"{c:.0%} {steady_speed_m_s(fitted, result.condition, c):.2f}" for c in STEADY_THROTTLES))
    return "\n".join(rows)


def validation_text(doc: dict, result: FitResult) -> str:
    rows = [f"usv-sysid validate: seed {doc['seed']}, condition {doc['condition']}",
            f"  {'parameter':<12} {'fitted':>11} {'true':>11} {'s.e.':>9}  95 % interval           covers"]
    for name, p in doc["parameters"].items():
        lo, hi = p["interval"]
        covers = "yes" if lo <= p["true"] <= hi else "NO"
        rows.append(f"  {name:<12} {p['fitted']:11.5g} {p['true']:11.5g} {p['stderr']:9.3g}  "
                    f"[{lo:9.5g}, {hi:9.5g}]  {covers}")
    h = doc["holdout"]
    rows.append(f"  steady speed 0.6-1.0, largest error: {doc['steady_speed_error_pct_max']:.2f} %")
    rows.append(f"  bollard thrust error: {doc['bollard_error_pct']:+.2f} %")
    rows.append(f"  held-out zig-zag peak yaw rate error: {h['zigzag_peak_yaw_rate_error_pct']:+.2f} %")
    rows.append(f"  held-out acceleration t90 error: {h['accel_t90_error_pct']:+.2f} %")
    rows += [f"  note: {n}" for n in result.notes]
    return "\n".join(rows)


def plot_fit(result: FitResult, base: Vehicle, directory: str) -> list[str]:
    """One figure per manoeuvre: the measured estimate against the fitted model's replay."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    os.makedirs(directory, exist_ok=True)
    problem = Problem(result.segments, base, result.condition, [], result.values)
    paths = []
    for k, (seg, pred) in enumerate(zip(result.segments, problem.simulate(result.values))):
        t = seg.s("t") - seg.s("t")[0]
        channels = [("u", "surge u (m/s)", 1.0), ("r", "yaw rate r (deg/s)", np.degrees(1.0)),
                    ("v", "sway v (m/s)", 1.0)]
        fig, axes = plt.subplots(4, 1, figsize=(9, 9), sharex=True)
        for ax, (c, label, scale) in zip(axes, channels):
            ax.plot(t, seg.s(c) * scale, lw=0.8, color="0.4", label="estimate (data)")
            ax.plot(t, pred[c] * scale, lw=1.2, color="C3", label="fitted model")
            if seg.rec.truth is not None:
                key = {"u": "u_m_s", "v": "v_m_s", "r": "r_rad_s"}[c]
                ax.plot(t, seg.rec.truth[key][seg.i0:seg.i1] * scale, lw=0.6, ls="--", color="C0",
                        label="truth (SITL)")
            ax.set_ylabel(label)
            ax.grid(alpha=0.3)
        axes[0].legend(loc="best", fontsize=8)
        axes[3].plot(t, seg.s("port"), label="port jet")
        axes[3].plot(t, seg.s("stbd"), label="starboard jet", ls="--")
        axes[3].set_ylabel("command")
        axes[3].set_xlabel("time from the manoeuvre's start (s)")
        axes[3].legend(loc="best", fontsize=8)
        axes[0].set_title(seg.label)
        path = os.path.join(directory, f"{k:02d}-{seg.kind}-{seg.throttle:.2f}.png")
        fig.tight_layout()
        fig.savefig(path, dpi=110)
        plt.close(fig)
        paths.append(path)
    return paths
