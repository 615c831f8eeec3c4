"""Results of the peer comparison (docs/peer.md): ArduPilot's tuning, step by step, and the
side-by-side table.

The tuning's figures are those benchmarks/ardupilot_tune.py wrote into the tuned parameter
file's header (each step: what it set, the figures it judged by, the command that measures
them again); they are read back from that file, so this part needs no ArduPilot binary.  The
side-by-side table flies benchmarks/peer.py and needs the binary (``benchmarks/docs.py
--ardurover PATH`` or ``USV_ARDUROVER``); without one it is left as it is.
"""
from __future__ import annotations

import json
import os
import re
import sys

from stamp import ROOT, table

# (seeds, envelope draws) of the table; none at the ci tier: the CI flies benchmarks/peer.py --quick
PEER_TIERS = {"full": (3, 100), "quick": (1, 4), "ci": None}
STEP = re.compile(r"^# - (?P<step>[\w-]+): set (?P<sets>.*)$")
JUDGED, MEASURED = "#     judged by: ", "#     measured by: "


def tuning_steps(path: str) -> tuple[list[str], list[dict]]:
    """(the header's lines before the steps, the steps: ``{"step", "sets", "judged", "measured"}``)
    of a parameter file written by benchmarks/ardupilot_tune.py."""
    intro, steps = [], []
    with open(path) as f:
        for line in f:
            line = line.rstrip("\n")
            if not line.startswith("#"):
                break
            m = STEP.match(line)
            if m:
                steps.append({"step": m["step"], "sets": m["sets"], "judged": None, "measured": None})
            elif line.startswith(JUDGED) and steps:
                steps[-1]["judged"] = json.loads(line[len(JUDGED):])
            elif line.startswith(MEASURED) and steps:
                steps[-1]["measured"] = line[len(MEASURED):]
            elif not steps:
                intro.append(line.lstrip("# ").rstrip())
    return intro, steps


def _cell(v) -> str:
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        return f"{v:.4g}"
    if isinstance(v, list):
        return "[" + ", ".join(_cell(x) for x in v) + "]"
    return str(v)


def _flat(d: dict, prefix: str = "") -> dict:
    out = {}
    for k, v in d.items():
        if isinstance(v, dict):
            out.update(_flat(v, f"{prefix}{k}."))
        else:
            out[prefix + k] = v
    return out


def _numeric(key: str) -> bool:
    try:
        float(key)
        return True
    except ValueError:
        return False


def _blocks(d: dict, title: str | None = None) -> list[str]:
    """Markdown of a step's figures: a table where the keys are the values tried (or the
    conditions measured), a line for lone figures."""
    dicts = all(isinstance(v, dict) for v in d.values())
    flat_values = dicts and all(not any(isinstance(x, dict) for x in v.values()) for v in d.values())
    if d and dicts and (all(_numeric(k) for k in d) or flat_values):
        rows = {k: _flat(v) for k, v in d.items()}
        cols = list(dict.fromkeys(c for r in rows.values() for c in r))
        head = f"*{title}* tried:\n\n" if title else ""
        return [head + table([title or "tried", *[f"`{c}`" for c in cols]],
                             [[k, *[_cell(r.get(c, "-")) for c in cols]] for k, r in rows.items()])]
    out, lone = [], {}
    for k, v in d.items():
        if isinstance(v, dict):
            out += _blocks(v, k)
        else:
            lone[k] = v
    if lone:
        out.insert(0, (f"*{title}*: " if title else "") + ", ".join(f"`{k}` {_cell(v)}" for k, v in lone.items()))
    return out


def tuning_markdown(path: str) -> str:
    intro, steps = tuning_steps(path)
    rel = os.path.relpath(path, ROOT)
    version = next((x for x in intro if x.startswith("ArduPilot:")), "ArduPilot: (not named)")
    parts = [f"From the header of `{rel}` ({version.split('.  ')[0]}), written by "
             f"`python benchmarks/ardupilot_tune.py --ardurover PATH --write {rel}`; a step's figures "
             "again: its `measured by` command."]
    for s in steps:
        parts.append(f"#### `{s['step']}`: {s['sets']}")
        parts += _blocks(s["judged"] or {})
        if s["measured"]:
            parts.append(f"Measured by `{s['measured']}`.")
    return "\n\n".join(parts)


def peer(ctx, fleet) -> None:
    """ArduPilot's tuning, step by step (from the tuned file), and, with an ArduPilot binary,
    the side-by-side table (benchmarks/peer.py)."""
    sys.path.insert(0, os.path.join(ROOT, "benchmarks"))
    import peer as bench
    ctx.snippet("peer-tuning.md", tuning_markdown(str(bench.TUNED)), "read from the tuned parameter file")
    binary = ctx.ardurover or os.environ.get("USV_ARDUROVER")
    if not binary:
        print("peer: no ArduPilot Rover binary (--ardurover PATH or USV_ARDUROVER): the side-by-side "
              "table is left as it is", flush=True)
        return
    if PEER_TIERS[ctx.tier] is None:
        print(f"peer: the {ctx.tier} tier flies no table (benchmarks/peer.py --quick does)", flush=True)
        return
    seeds, draws = PEER_TIERS[ctx.tier]
    doc = bench.run(binary, str(bench.TUNED), seeds, draws, fleet.workers, ctx.command())
    ctx.snippet("peer.md", bench.markdown(doc), f"seeds 0-{seeds - 1}, {draws} envelope draws each"
                if seeds > 1 else f"seed 0 only, {draws} envelope draws each")
    ctx.json("peer.json", doc)
    if draws:
        bench.plot_envelope(doc, ctx.figure_path("peer-envelope.png"))
