"""The fitted vessel file: the base file (format of vessel/wamv14.toml) with the fitted numbers.

Each fitted number replaces its key in place, its comment saying it was fitted, with the
standard error and the 95 % interval; a ``[sysid.fits."KEY"]`` table per fitted key records
the same numbers machine-readably, with the coefficient actually fitted (for the Table III
factors and the radius of gyration: the physical coefficient behind them), the condition and
the logs.  Fitting another condition on top of a fitted file keeps the earlier records.

The file is checked with the vessel loader before it replaces the output, and written
atomically (``autopilot.params.write_atomic``): a crash leaves the old file or the new one.
"""
from __future__ import annotations

import json
import math
import os
import re
import tempfile
import tomllib

from autopilot.params import write_atomic
from sysid.fit import FitResult
from sysid.model import FACTOR_OF, PARAMETERS, factor_units
from vessel import Vehicle, load_vehicle

_HEADER = re.compile(r"^\s*\[([^\]]+)\]\s*(#.*)?$")


def file_entries(result: FitResult, base: Vehicle) -> dict[str, dict]:
    """Vessel-file key ("section.key") -> value, stderr, interval in the key's own units."""
    cond = result.condition
    units = factor_units(base, cond)
    mass = base.conditions[cond]["mass_kg"]
    out = {}
    for name in result.free:
        value, se = result.values[name], result.stderr[name]
        lo, hi = result.interval[name]
        if name in ("X_u", "X_uu"):
            key, f = f"conditions.{cond}.{name}", (lambda x: x)
        elif name == "T_jet_N":
            key, f = "waterjet.bollard_pull_total_N", (lambda x: 2.0 * x)
        elif name == "k1":
            key, f = "waterjet.advance_loss_linear_N_per_m_s", (lambda x: x)
        elif name == "k2":
            key, f = "waterjet.advance_loss_quadratic_N_per_m2_s2", (lambda x: x)
        elif name == "motor_tau_s":
            key, f = "waterjet.motor_time_constant_s", (lambda x: x)
        elif name in FACTOR_OF:
            unit = units[name]
            key, f = f"hydrodynamics.{FACTOR_OF[name][0]}", (lambda x, u=unit: x / u)
        elif name == "I_z":
            key, f = "inertia.yaw_radius_of_gyration_m", (lambda x: math.sqrt(max(x, 0.0) / mass))
        else:
            continue        # the current: a nuisance of the session, not vessel data
        ends = sorted((f(lo), f(hi)))
        slope = abs(f(value + 1e-6 * PARAMETERS[name].scale) - f(value)) / (1e-6 * PARAMETERS[name].scale)
        out[key] = {"value": f(value), "stderr": slope * se, "interval": ends, "coefficient": name,
                    "coefficient_unit": PARAMETERS[name].unit, "coefficient_value": value,
                    "coefficient_stderr": se}
    return out


def render(base_path: str, result: FitResult, base: Vehicle) -> str:
    """The text of the fitted vessel file."""
    text = open(base_path, encoding="utf-8").read()
    old = tomllib.loads(text).get("sysid", {}).get("fits", {})
    entries = file_entries(result, base)
    lines = _strip_sysid(text.splitlines())
    logs = result.sources
    for key, e in entries.items():
        section, name = key.rsplit(".", 1)
        lo, hi = e["interval"]
        comment = (f"# FITTED by usv-sysid ({result.condition}): s.e. {e['stderr']:.3g}, "
                   f"95 % [{lo:.6g}, {hi:.6g}]; see [sysid]")
        lines = _set_key(lines, section, name, f"{name} = {e['value']:.6g}", comment)
    records = dict(old)
    for key, e in entries.items():
        records[key] = dict(e, condition=result.condition, logs=logs)
    return "\n".join(lines).rstrip("\n") + "\n\n" + _sysid_block(records)


def write(path: str, base_path: str, result: FitResult, base: Vehicle) -> Vehicle:
    """Render, check with the vessel loader, replace ``path`` atomically; the vehicle read back."""
    text = render(base_path, result, base)
    directory = os.path.dirname(os.path.abspath(path))
    fd, probe = tempfile.mkstemp(prefix=".sysid-check-", suffix=".toml", dir=directory)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as stream:
            stream.write(text)
        load_vehicle(probe)         # the loader accepts it, or nothing is written
    finally:
        os.unlink(probe)
    write_atomic(path, text.encode("utf-8"))
    return load_vehicle(path)


def _strip_sysid(lines: list[str]) -> list[str]:
    """The lines without the [sysid...] tables (they are written anew at the end)."""
    out, skipping = [], False
    for line in lines:
        m = _HEADER.match(line)
        if m:
            skipping = m.group(1).strip().strip('"').startswith("sysid")
        if not skipping:
            out.append(line)
    return out


def _set_key(lines: list[str], section: str, name: str, assignment: str, comment: str) -> list[str]:
    """Replace ``name = ...`` in ``[section]`` (or add it at the section's end)."""
    key_re = re.compile(rf"^\s*{re.escape(name)}\s*=")
    current, last_in_section = None, None
    for i, line in enumerate(lines):
        m = _HEADER.match(line)
        if m:
            current = m.group(1).strip()
            if current == section:
                last_in_section = i
            continue
        if current == section:
            if key_re.match(line):
                lines[i] = f"{assignment:<33} {comment}"
                return lines
            if line.strip() and not line.lstrip().startswith("#"):
                last_in_section = i
    if last_in_section is None:
        return lines + ["", f"[{section}]", f"{assignment:<33} {comment}"]
    return lines[:last_in_section + 1] + [f"{assignment:<33} {comment}"] + lines[last_in_section + 1:]


def _sysid_block(records: dict[str, dict]) -> str:
    out = ["[sysid]",
           "# usv-sysid: one table per fitted key, in the key's units: value, standard error (1 s.e.),",
           "# 95 % interval; the coefficient fitted behind it (physical units), the condition of the",
           "# logs it came from, and the logs.",
           'tool = "usv-sysid"', ""]
    for key in sorted(records):
        r = records[key]
        out.append(f"[sysid.fits.{json.dumps(key)}]")
        for field in ("value", "stderr", "coefficient_value", "coefficient_stderr"):
            out.append(f"{field} = {float(r[field]):.6g}")
        out.append(f"interval = [{float(r['interval'][0]):.6g}, {float(r['interval'][1]):.6g}]")
        for field in ("coefficient", "coefficient_unit", "condition"):
            out.append(f"{field} = {json.dumps(str(r[field]))}")
        out.append("logs = [" + ", ".join(json.dumps(str(x)) for x in r["logs"]) + "]")
        out.append("")
    return "\n".join(out)
