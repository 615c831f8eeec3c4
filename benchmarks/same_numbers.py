"""Same seed, same numbers across a code change: digests of full-precision trial traces.

    python benchmarks/same_numbers.py save REF.json     # on the code before the change
    python benchmarks/same_numbers.py check REF.json    # after it: exit 1 unless every case matches

A speed change must leave the simulation bit-identical.  Each case flies a scenario with the
whole stack and hashes every float of its trace (the simulator's true state at the control
rate) and its `usv-sim run` document (all but ``wall_time_s``).  The cases cover estimate and
truth feedback, wind, current and tow, a USB adapter unplugged, the open-loop manoeuvres and
navigation (AUTO survey, loiter).
"""
from __future__ import annotations

import argparse
import hashlib
import json
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from trials import navigation, scenarios  # noqa: E402
from trials.scenarios import RunOptions   # noqa: E402

CASES = (
    ("mass-drop-tow", {"seed": 0}),
    ("mass-drop-tow", {"seed": 3, "feedback": "truth"}),
    ("setpoint", {"seed": 1}),
    ("zigzag", {"seed": 0}),
    ("accel", {"seed": 2}),
    ("tow", {"seed": 0, "faults": ("gps-unplug@100:20",)}),
    ("survey", {"seed": 0}),
    ("loiter", {"seed": 1}),
)


def digest(obj) -> str:
    return hashlib.sha256(repr(obj).encode()).hexdigest()[:16]


def fly(name: str, options: dict) -> dict:
    opt = RunOptions(**options)
    if name in navigation.NAV_SCENARIOS:
        doc, trace, _ = navigation.run(name, opt)
    else:
        doc, trace = scenarios.run(name, opt)
    doc = {k: v for k, v in doc.items() if k != "wall_time_s"}
    return {"doc": digest(json.dumps(doc, sort_keys=True, default=str)), "trace": digest(vars(trace))}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("action", choices=("save", "check"))
    parser.add_argument("reference", type=Path, help="JSON file of the digests")
    a = parser.parse_args(argv)
    out = {}
    for name, options in CASES:
        t0 = time.perf_counter()
        key = f"{name} {json.dumps(options)}"
        out[key] = fly(name, options)
        print(f"{key}: {out[key]} ({time.perf_counter() - t0:.1f} s)", flush=True)
    if a.action == "save":
        a.reference.write_text(json.dumps(out, indent=1) + "\n")
        return 0
    reference = json.loads(a.reference.read_text())
    differ = [key for key in reference if reference[key] != out.get(key)]
    print("same numbers" if not differ else f"different numbers: {differ}")
    return 1 if differ else 0


if __name__ == "__main__":
    sys.exit(main())
