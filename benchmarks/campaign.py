"""Campaign wall times on Dask (issue 11; the README quotes them).

    python benchmarks/campaign.py [--json PATH|-] [--runs N] [--skip-full]

scaling_ratio     wall time of the same N-run spec (the first N draws of
                  campaigns/mass-drop-tow-1000.toml, N = 100) on a LocalCluster of 2 workers
                  over its wall time on 1 worker (target <= 0.55)
full_wall_s       wall time of the whole 1000-run campaign on one worker per core (target <= 600)
Each time runs from starting the cluster to the last record on disk, as `usv-sim campaign`
does.  With ``--json -`` the JSON document goes to standard output and the table to stderr.
"""
from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from benchmarks.figures import emit  # noqa: E402
from trials.campaign import dask_client, fly  # noqa: E402
from trials.campaign_spec import from_table, load  # noqa: E402
from trials.campaign_store import Store  # noqa: E402

SPEC = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "campaigns",
                    "mass-drop-tow-1000.toml")
TARGETS = {"scaling_ratio": 0.55, "full_wall_s": 600.0}


def campaign_wall_s(table: dict, workers: int | None) -> tuple[float, int]:
    """(wall seconds, failed runs) of a whole campaign into a fresh directory."""
    runs = from_table(table, SPEC).expand()
    with tempfile.TemporaryDirectory() as out:
        store = Store(out)
        meta = store.open(table, len(runs))
        wall0 = time.perf_counter()
        with dask_client(None, workers) as client:
            session = fly(runs, store, meta, client, stream=open(os.devnull, "w"))
        return time.perf_counter() - wall0, session["failed"]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", metavar="PATH|-", help="write the JSON document here")
    parser.add_argument("--runs", type=int, default=100, help="runs of the scaling spec")
    parser.add_argument("--skip-full", action="store_true", help="leave out the 1000-run campaign")
    args = parser.parse_args(argv)
    table = load(SPEC).table
    small = dict(table, runs=args.runs)
    one, failed1 = campaign_wall_s(small, 1)
    two, failed2 = campaign_wall_s(small, 2)
    figures = {"runs": args.runs, "one_worker_s": round(one, 1), "two_workers_s": round(two, 1),
               "scaling_ratio": round(two / one, 3), "failed": failed1 + failed2, "cores": len(os.sched_getaffinity(0)),
               "load_average_1min": round(os.getloadavg()[0], 2)}
    if not args.skip_full:
        full, failed = campaign_wall_s(table, None)
        figures.update(full_runs=table["runs"], full_wall_s=round(full, 1), full_failed=failed,
                       load_average_1min=round(os.getloadavg()[0], 2))
    figures["targets"] = TARGETS
    figures["met"] = {k: figures[k] <= v for k, v in TARGETS.items() if k in figures}
    emit(figures, args.json, 18)
    return 0


if __name__ == "__main__":
    sys.exit(main())
