"""CPU time of the full stack per simulated 20 ms tick, for A/B comparisons on a busy host.

    python benchmarks/tick_cpu.py [--repeat N]

Wall-clock figures (``benchmarks/run.py``) swing with the host's load; CPU time
(``time.process_time``) much less.  Each repeat prints the full stack of ``benchmarks/run.py``
(mass-drop-tow in lockstep, control log on) in CPU us per tick and the factor it implies on one
idle core, and the CPU seconds of one ``usv-sim run mass-drop-tow`` (the trials layer, log off:
a campaign's run).  Compare two trees by alternating ``PYTHONPATH=A`` and ``PYTHONPATH=B`` runs.

On a shared host even CPU time swings (a neighbour's load slows the caches and the clock of the
core): the last line is the robust figure, the stack's CPU per tick summed over its
``SEGMENT_S`` segments, each at its least over the repeats (timeit's reasoning: interference only
ever adds, so the least of many is the closest to the code's own cost, and taking it per segment
keeps the scenario's mix of phases).
"""
from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks.run import scenario_stack   # noqa: E402
from usv_native import native_build         # noqa: E402
from trials import scenarios                # noqa: E402
from trials.run_request import positive_int  # noqa: E402
from trials.scenarios import RunOptions     # noqa: E402

TICK_S = 0.02
SEGMENT_S = 5.0           # the stack run is timed in segments this long (simulated)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=positive_int, default=2)
    a = parser.parse_args(argv)
    scenarios.run("accel", RunOptions(seed=0))     # imports and the plant's compiled kernel loaded
    least: list[float] = []                         # each segment's least CPU s over the repeats
    for _ in range(a.repeat):
        with tempfile.TemporaryDirectory() as log_dir:
            stack, sc = scenario_stack(log_dir, 0)
            t0 = stack.autopilot.status.t_s
            segments = segment_cpu_s(stack, t0, sc.duration_s)
            ticks = (sc.duration_s - t0) / TICK_S
            tick_us = sum(segments) / ticks * 1e6
            least = [min(x, y) for x, y in zip(least, segments)] if least else segments
            stack.close()
        cpu0 = time.process_time()
        scenarios.run("mass-drop-tow", RunOptions(seed=0))
        trial_s = time.process_time() - cpu0
        print(f"stack {tick_us:.1f} us/tick CPU ({TICK_S * 1e6 / tick_us:.1f}x)  "
              f"usv-sim run mass-drop-tow {trial_s:.2f} s CPU  "
              f"({'compiled' if native_build() else 'pure Python'})", flush=True)
    print(f"stack {sum(least) / ticks * 1e6:.1f} us/tick CPU, each {SEGMENT_S:g} s segment at its least "
          f"over {a.repeat} repeats", flush=True)
    return 0


def segment_cpu_s(stack, t0_s: float, end_s: float) -> list[float]:
    """CPU seconds of each SEGMENT_S stretch of the stack's run from ``t0_s`` to ``end_s``."""
    out, t = [], t0_s
    while t < end_s - 1e-9:
        t = min(end_s, t + SEGMENT_S)
        cpu0 = time.process_time()
        stack.run(t)
        out.append(time.process_time() - cpu0)
    return out


if __name__ == "__main__":
    sys.exit(main())
