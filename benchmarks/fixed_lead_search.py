"""Is there one fixed DOBS lead for the whole plant box?  (autopilot/control/dobs.py, docstring 5b)

    python benchmarks/fixed_lead_search.py [--workers 2]

A grid over the fixed lead (motor_lag_s, moment_time_constant_s) and the rate gains (k2,
k2_per_speed), the lag estimate off; for each, the least heading-loop delay margin and gain
margin (trials.margins) over jet lags 0.1/0.3/0.6 s x yaw inertia 0.7/1.5 x at lightship
1.5 m/s and full displacement 1.0 m/s.  Prints the ten best by delay margin.  (Several minutes.)
"""
from __future__ import annotations

import argparse
import itertools
import math
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from sim.plant import PlantVariation  # noqa: E402
from trials.margins import margins  # noqa: E402

CASES = [(c, U, lag, inertia) for c, U in (("lightship", 1.5), ("full", 1.0))
         for lag in (0.1, 0.3, 0.6) for inertia in (0.7, 1.5)]
GRID = {"k2": (2.0, 3.0, 4.0), "k2_per_speed": (1.5, 3.0, 4.5), "motor_lag_s": (0.4, 0.6),
        "moment_time_constant_s": (0.08, 0.12, 0.16)}


def worst(gains: dict) -> tuple[float, float, dict]:
    """(least delay margin s, least gain margin dB either way, gains); zeros if any case is unstable."""
    dm, gm = math.inf, math.inf
    for condition, U, lag, inertia in CASES:
        m = margins("dobs", PlantVariation(motor_lag_s=lag, inertia_scale=inertia), condition, U,
                    dict(gains, lag_dither_N=0.0))
        if not m["stable"]:
            return 0.0, 0.0, gains
        h = m["heading"]
        dm = min(dm, h["delay_margin_s"])
        gm = min(gm, -h["gain_margin_low_db"], h["gain_margin_high_db"])
    return dm, gm, gains


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--workers", type=int, default=2)
    a = ap.parse_args(argv)
    grid = [dict(zip(GRID, values)) for values in itertools.product(*GRID.values())]
    with ProcessPoolExecutor(max_workers=a.workers) as pool:
        results = sorted(pool.map(worst, grid), key=lambda r: r[0])
    for dm, gm, gains in results[-10:]:
        print(f"delay margin {1000 * dm:4.0f} ms  gain margin {gm:4.1f} dB  {gains}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
