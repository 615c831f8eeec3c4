"""Our autopilot and ArduPilot Rover, side by side on the same plant (docs/peer.md).

    python benchmarks/peer.py --ardurover PATH [--seeds N] [--envelope-runs N] [--workers W]
                              [--params FILE] [--json PATH|-] [--out DIR] [--quick]
                              [--only scenarios|envelope]

Both autopilots fly the same plant (our simulator: ArduPilot through ``usv-sim physics``, the
JSON protocol, ours in process), the same seeds, the same environment (wind, current, tow,
payload) and the same mission items (``trials.navigation.plan``), and the metrics come from the
plant's truth through the same function (``trials.navigation.trace_metrics``; the speed hold's
through ``speed_hold_metrics`` here):

* survey (0.3 m/s cross-current), transit, loiter, rtl and launch (the payload released by the
  mission's DO_SET_SERVO), as ``usv-sim run`` defines them;
* speed-hold: the mass-drop-tow trial's plant and events (full displacement, the payload drops
  and is towed, 84 N at 1 m/s, at its event time), flown in AUTO along a straight leg at the
  trial's speed and heading by both; the speed error (mean |u - u_d|, true u) before and after;
  and by ours once more with a noiseless gyro and accelerometer (``IDEAL_IMU``), as ArduPilot's
  SITL IMU is: the rows ``speed-hold-ideal-imu`` set that beside ArduPilot's same speed-hold
  runs, and show what of ours is the gyro's noise and what the thrust limit;
* the envelope (``campaigns/envelope.toml``: currents 0-0.6 m/s from any direction, wind 0-8 m/s,
  speeds 1.0-2.5 m/s, lines 20-300 m), the same draws for both, summarised by
  ``trials.envelope.envelope_stats``.

Sensors (the fairness choice, docs/peer.md): both fly their own estimators with an ideal GPS --
ours with ``--plant gps-error-scale=0`` (our SITL's GPS error model off; its IMU and compass
noise stay), ArduPilot with its SITL GPS noise and glitches at zero (``SENSORS``: ArduPilot's
own SITL defaults, its IMU and compass noise-free) -- so that the comparison measures guidance
and control, not the receiver.

Prints one table (metric, ours, ArduPilot, ratio = ArduPilot / ours, the target) and, with
``--json``, the document of docs/peer.md ("The benchmark"); ``--out DIR`` writes
``DIR/peer.md``, ``DIR/peer.json`` and the envelope's distributions ``DIR/peer-envelope.png``,
stamped with the commit and the command.  Runs go to
``--workers`` processes (each ArduPilot run its own ardurover on free ports); ``--quick`` is a
short run for CI (one seed, a few envelope draws).  The exit status is 0 when every run flew
(the targets are reported, not enforced).
"""
from __future__ import annotations

import argparse
import concurrent.futures as cf
import json
import math
import os
import shlex
import statistics
import sys
import tempfile
import time
import tomllib
from dataclasses import replace
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from trials import envelope, navigation as nav, scenarios  # noqa: E402
from trials.run_request import positive_int  # noqa: E402
from trials.scenarios import RunOptions  # noqa: E402
from ardupilot.rover_sitl import rover_defaults  # noqa: E402

TUNED = ROOT / "benchmarks" / "ardupilot" / "wamv-twinjet-tuned.parm"
ENVELOPE_SPEC = ROOT / "campaigns" / "envelope.toml"
IDEAL_GPS = ("--plant", "gps-error-scale=0")
IDEAL_IMU = ("--plant", "imu-noise-scale=0")
SENSORS = {"SIM_GPS1_NOISE": 0, "SIM_GPS1_GLTCH_X": 0, "SIM_GPS1_GLTCH_Y": 0, "SIM_GPS1_GLTCH_Z": 0}
SPEED_HOLD_TRIAL = "mass-drop-tow"
SPEED_HOLD_LEG_M = 220.0        # the straight leg: the trial's after-window (to 160 s at 1 m/s) on it
NAV_ROWS = (                    # (scenario, metric) of the table, in order
    ("survey", "xtrack_rms_m"), ("survey", "xtrack_max_m"), ("survey", "turn_xtrack_max_m"),
    ("survey", "mission_time_s"), ("transit", "xtrack_rms_m"), ("transit", "turn_xtrack_max_m"),
    ("loiter", "loiter_p95_m"), ("rtl", "home_error_m"), ("rtl", "xtrack_rms_m"),
    ("launch", "release_error_m"), ("launch", "home_error_m"),
    ("speed-hold", "speed_error_before_mps"), ("speed-hold", "speed_error_after_mps"),
    ("speed-hold", "jet_at_limit_after_fraction"),
    ("speed-hold-ideal-imu", "speed_error_after_mps"), ("speed-hold-ideal-imu", "jet_at_limit_after_fraction"))
OURS_ONLY = {"speed-hold-ideal-imu": ("speed-hold", IDEAL_IMU)}   # kind -> (ArduPilot's runs, our extra options)
JET_LIMIT = 0.98                # a jet applied within 2 % of its full command is at its limit
SHARES = {("speed-hold", "jet_at_limit_after_fraction"),   # rows that are no error: no ratio
          ("speed-hold-ideal-imu", "jet_at_limit_after_fraction")}
TARGETS = {                     # the ratio ArduPilot / ours each row aims at (none: reported only)
    ("survey", "xtrack_rms_m"): 3.0, ("survey", "turn_xtrack_max_m"): 2.0,
    ("transit", "turn_xtrack_max_m"): 2.0, ("loiter", "loiter_p95_m"): 2.0,
    ("speed-hold", "speed_error_after_mps"): 2.0, ("rtl", "home_error_m"): 1.0}
QUICK = (1, 4)                  # --quick: seeds, envelope draws
ENVELOPE_TARGETS = {"xtrack_p95_m": ("<=", 0.4), "xtrack_max_m": ("<=", 1.5), "turn_p95_m": ("<=", 2.0),
                    "complete_fraction": (">=", 1.0)}


# ----------------------------------------------------------------------------- one run
def _speed(opt: RunOptions, sc) -> float:
    return opt.speed_m_s if opt.speed_m_s is not None else sc.speed_m_s


def rtl_speed_m_s() -> float:
    """The speed our RTL returns at (RTL_SPEED, else the waypoint speed: WP_SPEED, else
    CRUISE_SPEED): ArduPilot is given the same."""
    from autopilot.parameters import default_registry
    reg = default_registry()
    d = {name: reg.spec(name).default for name in ("RTL_SPEED", "WP_SPEED", "CRUISE_SPEED")}
    return d["RTL_SPEED"] or d["WP_SPEED"] or d["CRUISE_SPEED"]


def speed_hold_setup(opt: RunOptions):
    """(trial, its environment in trial time, the navigation scenario, the plan's steps)."""
    from autopilot.navigation import items as it
    from trials.missions import Step
    trial, env = scenarios.resolve(scenarios.SCENARIOS[SPEED_HOLD_TRIAL], opt)
    sc = nav.NavScenario("speed-hold", f"{trial.summary}; AUTO on a {SPEED_HOLD_LEG_M:g} m leg",
                         nav.NAV_SCENARIOS["transit"].duration_s, env.current, condition=trial.condition,
                         speed_m_s=trial.u_d_m_s, start_heading_deg=trial.psi_d_deg)
    h = math.radians(trial.psi_d_deg)
    steps = [Step(it.DO_CHANGE_SPEED, param1=1, param2=trial.u_d_m_s),
             Step(it.NAV_WAYPOINT, SPEED_HOLD_LEG_M * math.cos(h), SPEED_HOLD_LEG_M * math.sin(h))]
    return trial, env, sc, steps


def speed_hold_plant(opt: RunOptions, env, trial, offset_s: float):
    """dt -> the trial's simulator, its events at trial time + ``offset_s``."""
    from sim.simulator import Simulator
    from trials.stack import shifted_environment
    shifted = shifted_environment(env, offset_s)
    return lambda dt: Simulator(condition=trial.condition, env=shifted, seed=opt.seed, dt_s=dt,
                                psi0_rad=math.radians(trial.psi_d_deg), plant=opt.plant)


def speed_hold_metrics(tr, t_shift_s: float, trial, u_d_m_s: float) -> dict:
    """Mean |u - u_d| (true surge speed over ground, the leg's commanded speed) in the trial's
    windows before and after its event (trial time = trace time + ``t_shift_s``), and the
    fraction of the window after it with a jet at its limit (the plant's applied command at
    JET_LIMIT or more): a speed the boat has not the thrust for is no speed loop's to hold."""
    def window(w, values):
        e = [x for t, x in zip(tr.t, values) if w[0] <= t + t_shift_s <= w[1]]
        return round(statistics.fmean(e), 4) if e else None
    error = [abs(u - u_d_m_s) for u in tr.u]
    limited = [1.0 if max(p, s) >= JET_LIMIT else 0.0 for p, s in zip(tr.port, tr.stbd)]
    return {"speed_error_before_mps": window(trial.before, error),
            "speed_error_after_mps": window(trial.after, error),
            "jet_at_limit_after_fraction": window(trial.after, limited)}


def base_kind(kind: str) -> str:
    """The kind a row's runs are of: a kind flown by ours alone (``OURS_ONLY``) is its base's."""
    return OURS_ONLY[kind][0] if kind in OURS_ONLY else kind


def fly_ours(kind: str, opt: RunOptions) -> dict:
    """Our autopilot: a navigation scenario (``usv-sim run``) or the speed hold; its metrics."""
    if kind != "speed-hold":
        doc, _, _ = nav.run(kind, opt)
        return doc["metrics"]
    from ground.mission_file import write_wpl
    from hal.geodesy import LocalFrame
    from hal.sitl import ORIGIN_DANIA_BEACH
    from trials.missions import mission_items
    from trials.stack import preroll_s
    trial, env, sc, steps = speed_hold_setup(opt)
    offset = preroll_s(False)
    with tempfile.TemporaryDirectory(prefix="peer-") as tmp:
        path = Path(tmp, "speed-hold.waypoints")
        path.write_text(write_wpl(mission_items(LocalFrame(*ORIGIN_DANIA_BEACH), steps)))
        sim = speed_hold_plant(opt, env, trial, offset)(opt.dt_s)
        _, tr, _ = nav.run("transit", replace(opt, mission_file=str(path), condition=trial.condition),
                           plant=(sim, offset))
    return speed_hold_metrics(tr, 0.0, trial, trial.u_d_m_s)


def fly_ardupilot(kind: str, opt: RunOptions, binary: str, params: str) -> dict:
    """ArduPilot Rover (benchmarks/ardupilot/flights.py) on the same plant; its metrics."""
    from ardupilot.flights import fly
    if kind != "speed-hold":
        return fly(binary, kind, opt, [params], rtl_speed_m_s=rtl_speed_m_s(), params=SENSORS).metrics
    from hal.geodesy import LocalFrame
    from hal.sitl import ORIGIN_DANIA_BEACH
    from trials.missions import mission_items
    trial, env, sc, steps = speed_hold_setup(opt)
    p = nav.Plan(mission_items(LocalFrame(*ORIGIN_DANIA_BEACH), steps))
    f = fly(binary, "speed-hold", opt, [params], rtl_speed_m_s=rtl_speed_m_s(), params=SENSORS,
            plant=(speed_hold_plant(opt, env, trial, 0.0), 0.0), plan=p, sc=sc)
    return speed_hold_metrics(f.trace, f.info["t0_plant_s"], trial, trial.u_d_m_s)


def task(job: tuple) -> dict:
    """One run in a worker: (who, kind, label, argv) -> {"status", **metrics}."""
    who, kind, label, argv, binary, params = job
    wall0 = time.perf_counter()
    from trials.cli import parse_run
    scenario, opt = parse_run(argv)
    flown = "speed-hold" if base_kind(kind) == "speed-hold" else scenario   # the envelope: its survey
    drawn = conditions(scenario, opt, argv) if kind == "envelope" else {}
    attempts = 2 if who == "ardupilot" else 1        # a port taken between picking and binding
    for attempt in range(attempts):
        try:
            m = fly_ours(flown, opt) if who == "ours" else fly_ardupilot(flown, opt, binary, params)
            return {"who": who, "kind": kind, "label": label, "status": "ok",
                    "wall_time_s": round(time.perf_counter() - wall0, 1), **drawn, **m}
        except Exception as exc:          # a failed run is a record, the benchmark goes on
            error = f"{type(exc).__name__}: {exc}"
    return {"who": who, "kind": kind, "label": label, "status": "failed", "error": error[:2000],
            "wall_time_s": round(time.perf_counter() - wall0, 1), **drawn}


def conditions(scenario: str, opt: RunOptions, argv: tuple) -> dict:
    """An envelope draw's conditions as a campaign record names them (``trials.envelope.report``
    reads them: the water speed a line needs), and the ``usv-sim run`` command of the draw
    (ours flies it as it stands; ArduPilot flies the same draw on the same plant)."""
    sc, env = nav.resolve(scenario, opt)
    return {"command": shlex.join(("usv-sim", "run", *argv)),
            "speed_d_mps": opt.speed_m_s if opt.speed_m_s is not None else sc.speed_m_s,
            "current_speed_mps": env.current.speed_m_s if env.current else 0.0,
            "current_toward_deg": env.current.toward_deg if env.current else None,
            "wind_speed_mps": env.wind.speed_m_s if env.wind else 0.0,
            "wind_from_deg": env.wind.from_deg if env.wind else None}


def version_task(binary: str) -> str:
    import io
    from ardupilot.rover_sitl import Rover
    from trials.physics_server import PhysicsServer
    server = PhysicsServer(None, RunOptions(calm=True), port=0, rate_hz=100.0, moored=True, log=io.StringIO())
    try:
        with Rover(binary, server, []) as rover:
            rover.boot()
            return rover.firmware()
    finally:
        server.close()


# ----------------------------------------------------------------------------- the plan of runs
def envelope_argvs(runs: int) -> list[tuple[str, ...]]:
    """The envelope's draws (campaigns/envelope.toml, ``runs`` of them), each as the argv of
    ``usv-sim run``."""
    from trials.campaign_spec import from_table
    with open(ENVELOPE_SPEC, "rb") as f:
        table = tomllib.load(f)
    table["runs"] = runs
    return [tuple(r.argv) for r in from_table(table, str(ENVELOPE_SPEC)).expand()]


def jobs(seeds: int, envelope_runs: int, binary: str, params: str) -> list[tuple]:
    """Every run: each scenario of the table over ``seeds`` seeds (0: none) and ``envelope_runs``
    envelope draws (0: none), each flown by both."""
    out = []
    kinds = sorted({k for k, _ in NAV_ROWS}, key=lambda k: [k for k, _ in NAV_ROWS].index(k))
    for kind in kinds if seeds else ():
        for seed in range(seeds):
            scenario = "transit" if base_kind(kind) == "speed-hold" else kind
            extra = OURS_ONLY[kind][1] if kind in OURS_ONLY else ()
            argv = (scenario, "--seed", str(seed), *IDEAL_GPS, *extra)
            for who in ("ours",) if kind in OURS_ONLY else ("ardupilot", "ours"):
                out.append((who, kind, f"seed {seed}", argv, binary, params))
    for draw, argv in enumerate(envelope_argvs(envelope_runs) if envelope_runs else ()):
        for who in ("ardupilot", "ours"):
            out.append((who, "envelope", f"draw {draw}", (*argv, *IDEAL_GPS), binary, params))
    return out


# ----------------------------------------------------------------------------- the tables
def _mean(records: list[dict], metric: str) -> float | None:
    v = [r[metric] for r in records if r.get("status") == "ok" and isinstance(r.get(metric), (int, float))
         and not isinstance(r.get(metric), bool) and math.isfinite(r[metric])]
    return round(statistics.fmean(v), 4) if v else None


def build(records: list[dict], seeds: int, version: str, params: str, command: str, commit: str) -> dict:
    rows = []
    for kind, metric in NAV_ROWS:
        mine = [r for r in records if r["kind"] == kind and r["who"] == "ours"]
        theirs = [r for r in records if r["kind"] == base_kind(kind) and r["who"] == "ardupilot"]
        x, y = _mean(mine, metric), _mean(theirs, metric)
        ratio = round(y / x, 3) if x and y is not None and (kind, metric) not in SHARES else None
        target = TARGETS.get((kind, metric))
        rows.append({"scenario": kind, "metric": metric, "ours": x, "ardupilot": y, "ratio": ratio,
                     "seeds": list(range(seeds)), "target_ratio": target,
                     "met": None if target is None or ratio is None else ratio >= target,
                     "failed": {"ours": sum(r["status"] != "ok" for r in mine),
                                "ardupilot": sum(r["status"] != "ok" for r in theirs)}})
    drawn = {who: [r for r in records if r["kind"] == "envelope" and r["who"] == who] for who in ("ours", "ardupilot")}
    env = {who: envelope.envelope_stats(drawn[who]) for who in drawn}
    reports = {who: envelope.report(drawn[who]) for who in drawn}
    met = {k: (env["ours"][k] is not None and (env["ours"][k] <= v if op == "<=" else env["ours"][k] >= v))
           for k, (op, v) in ENVELOPE_TARGETS.items()}
    failed = [{k: r.get(k) for k in ("who", "kind", "label", "error")} for r in records if r["status"] != "ok"]
    return {"command": command, "commit": commit,
            "ardupilot": {"commit": version, "params": params},
            "sensors": {"ours": " ".join(IDEAL_GPS), "ours_ideal_imu": " ".join((*IDEAL_GPS, *IDEAL_IMU)),
                        "ardupilot": SENSORS},
            "rows": rows, "envelope": env, "envelope_report": reports,
            "envelope_draws": {who: draw_figures(drawn[who]) for who in drawn},
            "envelope_targets": {k: {"ours": f"{op} {v}", "met": met[k]} for k, (op, v) in ENVELOPE_TARGETS.items()},
            "failed": failed}


DRAW_FIGURES = {               # each draw's figure: the envelope target on its distribution, and its statistic
    "xtrack_rms_m": ("xtrack_p95_m", "p95"), "xtrack_max_m": ("xtrack_max_m", "worst"),
    "turn_xtrack_max_m": ("turn_p95_m", "p95")}


def draw_figures(records: list[dict]) -> list[dict]:
    """Each envelope draw's figures, in draw order: what the distributions are drawn from."""
    def draw(r: dict) -> int:
        return int(r["label"].split()[-1])
    return [{"draw": draw(r), "status": r["status"], "thrust_limited": envelope.thrust_limited(r),
             "mission_complete": r.get("mission_complete"), **{k: r.get(k) for k in DRAW_FIGURES}}
            for r in sorted(records, key=draw)]


def plot_envelope(doc: dict, path: str) -> None:
    """The envelope's distributions: for each figure of a draw (``DRAW_FIGURES``), the share of
    the draws at or below a value, both autopilots, the target of ours marked; titled with the
    command and commit of the document."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, len(DRAW_FIGURES), figsize=(4.2 * len(DRAW_FIGURES), 3.6))
    for ax, key in zip(axes, DRAW_FIGURES):
        for who, colour in (("ours", "tab:blue"), ("ardupilot", "tab:red")):
            v = sorted(d[key] for d in doc["envelope_draws"][who] if d["status"] == "ok"
                       and isinstance(d.get(key), (int, float)) and math.isfinite(d[key]))
            if v:
                ax.step(v, [(i + 1) / len(v) for i in range(len(v))], where="post", color=colour,
                        label=f"{'ours' if who == 'ours' else 'ArduPilot'} ({len(v)} draws)")
        target, statistic = DRAW_FIGURES[key]
        ax.axvline(ENVELOPE_TARGETS[target][1], color="grey", ls="--", lw=0.8, label=f"target of ours ({statistic})")
        ax.axhline(0.95, color="grey", ls=":", lw=0.8)
        ax.set(xscale="log", xlabel=f"{key} per draw", ylabel="share of draws at or below")
        ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7, loc="lower right")
    fig.suptitle(f"The current envelope, both autopilots: {doc['command']} at {doc['commit']}", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def _fmt(v) -> str:
    return "-" if v is None else f"{v:.3f}" if isinstance(v, float) else str(v)


WORST_LISTED = 3                # the envelope's worst draws listed per autopilot


def markdown(doc: dict) -> str:
    lines = [f"Made by `{doc['command']}` at commit `{doc['commit']}`; ArduPilot Rover "
             f"{doc['ardupilot']['commit']} with `{doc['ardupilot']['params']}`."]
    if any(r["ours"] is not None or r["ardupilot"] is not None for r in doc["rows"]):
        lines += ["", "| scenario | metric | ours | ArduPilot | ratio | target ratio |", "|---|---|---|---|---|---|"]
        for r in doc["rows"]:
            target = "-" if r["target_ratio"] is None else f">= {r['target_ratio']:g} ({'met' if r['met'] else 'not met'})"
            lines.append(f"| {r['scenario']} | `{r['metric']}` | {_fmt(r['ours'])} | {_fmt(r['ardupilot'])} | "
                         f"{_fmt(r['ratio'])} | {target} |")
    e = doc["envelope"]
    if e["ours"]["runs"] or e["ardupilot"]["runs"]:
        lines += envelope_markdown(doc)
    if doc["failed"]:
        lines += ["", f"Failed runs: {len(doc['failed'])}", ""]
        lines += [f"- {f['who']} {f['kind']} {f['label']}: {f['error']}" for f in doc["failed"][:20]]
    return "\n".join(lines) + "\n"


def envelope_markdown(doc: dict) -> list[str]:
    """The envelope's figures for both (all draws, and without the draws in which that autopilot's
    boat could not make the commanded speed), the thrust-limited and incomplete counts, and each
    autopilot's worst draws by cross-track with the command of the draw."""
    e, rep = doc["envelope"], doc.get("envelope_report") or {}
    lim = {who: (rep.get(who) or {}).get("not_thrust_limited") or {} for who in ("ours", "ardupilot")}
    lines = ["", f"Envelope ({e['ours']['runs']} draws each, the same draws; \"not limited\": without the "
             "draws that autopilot flew thrust-limited):", "",
             "| figure | ours | ArduPilot | ours, not limited | ArduPilot, not limited | target (ours) |",
             "|---|---|---|---|---|---|"]
    for k in envelope.FIELDS:
        t = doc["envelope_targets"].get(k)
        target = "-" if t is None else f"{t['ours']} ({'met' if t['met'] else 'not met'})"
        lines.append(f"| `{k}` | {_fmt(e['ours'][k])} | {_fmt(e['ardupilot'][k])} | "
                     f"{_fmt(lim['ours'].get(k))} | {_fmt(lim['ardupilot'].get(k))} | {target} |")
    if not rep:
        return lines
    counts = {who: (rep[who]["thrust_limited"]["runs"], len(rep[who]["incomplete"]), len(rep[who]["failed"]))
              for who in ("ours", "ardupilot")}
    lines += ["", "Thrust-limited / incomplete / failed draws: ours " + " / ".join(map(str, counts["ours"])) +
              ", ArduPilot " + " / ".join(map(str, counts["ardupilot"])) + "."]
    for who, name in (("ours", "ours"), ("ardupilot", "ArduPilot")):
        worst = rep[who]["worst_xtrack"][:WORST_LISTED]
        if worst:
            lines += ["", f"Worst draws by `xtrack_max_m`, {name}:", "",
                      "| xtrack rms | xtrack max | turn | speed err | water speed needed | draw |", "|---|---|---|---|---|---|"]
            lines += [f"| {_fmt(r['xtrack_rms_m'])} | {_fmt(r['xtrack_max_m'])} | {_fmt(r['turn_xtrack_max_m'])} | "
                      f"{_fmt(r['leg_speed_error_mps'])} | {_fmt(r['required_water_speed_mps'])} | `{r['command']}` |"
                      for r in worst]
    return lines


# ----------------------------------------------------------------------------- main
def run(binary: str, params: str, seeds: int, envelope_runs: int, workers: int, command: str) -> dict:
    """Fly every run (``jobs``) on ``workers`` processes and build the document; ``command``
    is the one it is stamped with (the binary's path left out)."""
    todo = jobs(seeds, envelope_runs, binary, params)
    print(f"peer: {len(todo)} runs on {workers} worker(s)", file=sys.stderr, flush=True)
    wall0 = time.monotonic()
    records = []
    with cf.ProcessPoolExecutor(max_workers=workers) as pool:
        version = pool.submit(version_task, binary)
        futures = [pool.submit(task, j) for j in todo]
        for k, fut in enumerate(cf.as_completed(futures), 1):
            r = fut.result()
            records.append(r)
            if k % 10 == 0 or k == len(futures) or r["status"] != "ok":
                said = "" if r["status"] == "ok" else f": {r['who']} {r['kind']} {r['label']} failed: {r['error'][:300]}"
                print(f"peer: {k}/{len(futures)} ({time.monotonic() - wall0:.0f} s){said}",
                      file=sys.stderr, flush=True)
        version = version.result()
    from trials.campaign import code_version
    rel = os.path.relpath(params, ROOT) if params.startswith(str(ROOT)) else params
    doc = build(records, seeds, version, rel, command, code_version())
    doc["wall_time_s"] = round(time.monotonic() - wall0, 1)
    return doc




def parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="benchmarks/peer.py", description=__doc__.split("\n\n")[0])
    ap.add_argument("--ardurover", default=os.environ.get("USV_ARDUROVER"), metavar="PATH",
                    help="ArduPilot Rover SITL binary, rover.parm beside it (default: $USV_ARDUROVER)")
    ap.add_argument("--params", default=str(TUNED.relative_to(ROOT)), metavar="FILE",
                    help="ArduPilot's parameters after rover.parm (default: the tuned file)")
    ap.add_argument("--seeds", type=positive_int, default=3, metavar="N", help="seeds 0..N-1 per scenario (3)")
    ap.add_argument("--envelope-runs", type=positive_int, default=100, metavar="N",
                    help="envelope draws, each flown by both (100)")
    ap.add_argument("--workers", type=positive_int, default=os.cpu_count() or 1, metavar="W",
                    help="worker processes (default: the CPUs)")
    ap.add_argument("--quick", action="store_true", help="1 seed, 4 envelope draws (CI)")
    ap.add_argument("--only", choices=("scenarios", "envelope"),
                    help="fly only the scenarios' table or only the envelope (a short envelope tier: "
                         "--only envelope --envelope-runs N)")
    ap.add_argument("--json", metavar="PATH|-", help="write the JSON document ('-': stdout, nothing else there)")
    ap.add_argument("--out", metavar="DIR", help="write DIR/peer.md and DIR/peer.json")
    return ap


def main(argv: list[str] | None = None) -> int:
    ap = parser()
    a = ap.parse_args(argv)
    if not a.ardurover:
        ap.error("--ardurover PATH (or USV_ARDUROVER) is required")
    try:
        rover_defaults(a.ardurover)
    except ValueError as exc:
        ap.error(str(exc))
    params = str((ROOT / a.params) if not os.path.isabs(a.params) else a.params)
    if not os.path.isfile(params):
        ap.error(f"--params {a.params}: no such file")
    seeds, runs = QUICK if a.quick else (a.seeds, a.envelope_runs)
    seeds, runs = (0 if a.only == "envelope" else seeds), (0 if a.only == "scenarios" else runs)
    command = shlex.join(["python", "benchmarks/peer.py", "--ardurover", "PATH",
                          *_rest(sys.argv[1:] if argv is None else argv)])
    doc = run(a.ardurover, params, seeds, runs, a.workers, command)
    text = markdown(doc)
    if a.json == "-":
        sys.stdout.write(json.dumps(doc, indent=2) + "\n")
    else:
        sys.stdout.write(text)
        if a.json:
            Path(a.json).write_text(json.dumps(doc, indent=2) + "\n")
    if a.out:
        os.makedirs(a.out, exist_ok=True)
        Path(a.out, "peer.md").write_text(text)
        Path(a.out, "peer.json").write_text(json.dumps(doc, indent=2) + "\n")
        written = ["peer.md", "peer.json"]
        if doc["envelope"]["ours"]["runs"] or doc["envelope"]["ardupilot"]["runs"]:
            plot_envelope(doc, str(Path(a.out, "peer-envelope.png")))
            written.append("peer-envelope.png")
        print(f"wrote {', '.join(f'{a.out}/{w}' for w in written)}", file=sys.stderr)
    return 0 if not doc["failed"] else 1


def _rest(args: list[str]) -> list[str]:
    """The command line without the binary's path (it is the machine's, not the method's)."""
    out, skip = [], False
    for arg in args:
        if skip:
            skip = False
        elif arg == "--ardurover":
            skip = True
        elif not arg.startswith("--ardurover="):
            out.append(arg)
    return out


if __name__ == "__main__":
    sys.exit(main())
