"""Printing a benchmark's figures: a table (each figure with its target, if any) and the JSON document."""
from __future__ import annotations

import json
import sys


def emit(figures: dict, json_path: str | None, width: int = 22) -> None:
    """The table on stdout (stderr when the JSON document goes to stdout, ``json_path == "-"``)."""
    targets, met = figures.get("targets", {}), figures.get("met", {})
    table = sys.stderr if json_path == "-" else sys.stdout
    for key, value in figures.items():
        if key not in ("targets", "met"):
            mark = "" if key not in met else ("  ok" if met[key] else f"  MISSED (target {targets[key]})")
            print(f"{key:{width}} {value}{mark}", file=table)
    write_json(figures, json_path)


def write_json(figures: dict, path: str | None) -> None:
    """The figures as JSON: to standard output for "-", to the file ``path``, or nowhere."""
    if path == "-":
        json.dump(figures, sys.stdout, indent=2)
        print()
    elif path:
        with open(path, "w") as stream:
            json.dump(figures, stream, indent=2)
