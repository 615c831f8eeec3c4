"""`usv-sim`: list, run and compare the paper's trials (contract: shared/SCENARIOS.md)."""
from __future__ import annotations

import argparse
import json
import sys

from hal.sitl_sensors import parse_fault
from sim.environment import CurrentSpec, WindSpec
from trials.scenarios import SCENARIOS, RunOptions, compare, run
from vessel import CONDITIONS

FEEDBACK = ("truth", "estimate")


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):          # one line on stderr, exit status 2
        self.exit(2, f"{self.prog}: error: {message}\n")


def _speed_at(kind: str, text: str, lo: float, hi: float):
    try:
        a, b = text.split("@")
        speed, deg = float(a), float(b)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{kind} {text!r}: expected M_S@DEG, e.g. 6.4@160") from None
    if not (lo <= speed <= hi) or not (0.0 <= deg <= 360.0):
        raise argparse.ArgumentTypeError(f"{kind} {text!r}: speed must be {lo}..{hi} m/s and direction 0..360 deg")
    return speed, deg


def _wind(text: str) -> WindSpec:
    return WindSpec(*_speed_at("wind", text, 0.0, 20.0))


def _current(text: str) -> CurrentSpec:
    return CurrentSpec(*_speed_at("current", text, 0.0, 2.0))


def _ranged(lo: float, hi: float, what: str):
    def parse(text: str) -> float:
        try:
            x = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{what} {text!r} is not a number") from None
        if not (lo <= x <= hi):
            raise argparse.ArgumentTypeError(f"{what} {x:g} outside {lo:g}..{hi:g}")
        return x
    return parse


def _fault(text: str) -> str:
    try:
        parse_fault(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
    return text


def _vessel_file(text: str) -> str:
    from vessel import load_vehicle
    try:
        load_vehicle(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
    return text


def _controller_names() -> list[str]:
    from autopilot.control import CONTROLLERS
    return list(CONTROLLERS)


def _controller(text: str) -> str:
    if text not in _controller_names():
        raise argparse.ArgumentTypeError(f"unknown controller {text!r}; choose from {', '.join(_controller_names())}")
    return text


def _controllers(text: str) -> list[str]:
    names = [c.strip() for c in text.split(",") if c.strip()]
    if not names:
        raise argparse.ArgumentTypeError("--controllers needs at least one name")
    return [_controller(c) for c in names]


def _common(p: argparse.ArgumentParser) -> None:
    p.add_argument("scenario", choices=list(SCENARIOS), metavar="SCENARIO", help=", ".join(SCENARIOS))
    p.add_argument("--json", metavar="PATH|-", help="write the JSON document ('-' = stdout, nothing else there)")
    p.add_argument("--plot", metavar="FILE.png", help="write a plot in the style of the paper's figures")
    p.add_argument("--speed", type=_ranged(0.0, 3.0, "--speed"), metavar="M_S")
    p.add_argument("--heading", type=_ranged(0.0, 360.0, "--heading"), metavar="DEG")
    p.add_argument("--event-time", type=_ranged(1.0, 1000.0, "--event-time"), metavar="S")
    p.add_argument("--tow-drag", type=_ranged(0.0, 300.0, "--tow-drag"), metavar="N_AT_1MPS")
    p.add_argument("--condition", choices=CONDITIONS)
    p.add_argument("--throttle", type=_ranged(0.0, 1.0, "--throttle"), default=1.0, metavar="0..1")
    p.add_argument("--wind", type=_wind, metavar="M_S@FROM_DEG")
    p.add_argument("--current", type=_current, metavar="M_S@TOWARD_DEG")
    p.add_argument("--calm", action="store_true", help="no wind, no current")
    p.add_argument("--feedback", choices=FEEDBACK, default="estimate")
    p.add_argument("--fault", type=_fault, action="append", default=[], metavar="KIND@T[:DURATION_S]")
    p.add_argument("--vessel", type=_vessel_file, metavar="FILE",
                   help="the controllers' nominal model from this vessel file (e.g. usv-sysid's); "
                        "the simulated boat stays the packaged one")


def _parser() -> argparse.ArgumentParser:
    ap = _Parser(prog="usv-sim", description="WAM-V USV14 simulator: the paper's trials as SITL scenarios")
    sub = ap.add_subparsers(dest="cmd", required=True, parser_class=_Parser)
    sub.add_parser("list", help="scenarios, controllers, displacement conditions")
    sub.add_parser("speed-table", help="steady accel-test speed for throttle 0.6-1.0 in each condition")
    r = sub.add_parser("run", help="fly one scenario")
    _common(r)
    r.add_argument("--controller", type=_controller, metavar="NAME")
    r.add_argument("--seed", type=int, default=0)
    c = sub.add_parser("compare", help="controllers side by side over seeds (Tables IV-VII)")
    _common(c)
    c.add_argument("--controllers", type=_controllers, default=["bs", "abs"], metavar="bs,abs,...")
    c.add_argument("--seeds", type=int, default=3)
    return ap


def _options(a) -> RunOptions:
    return RunOptions(seed=getattr(a, "seed", 0), speed_m_s=a.speed, heading_deg=a.heading, event_t_s=a.event_time,
                      tow_drag_N=a.tow_drag, condition=a.condition, throttle=a.throttle, wind=a.wind,
                      current=a.current, calm=a.calm, feedback=a.feedback, faults=tuple(a.fault),
                      controller=getattr(a, "controller", None), vessel_file=a.vessel)


def _emit(doc: dict, path: str | None, text: str) -> None:
    if path == "-":
        sys.stdout.write(json.dumps(doc, indent=2) + "\n")
        return
    print(text)
    if path:
        with open(path, "w") as f:
            json.dump(doc, f, indent=2)


def main(argv: list[str] | None = None) -> int:
    ap = _parser()
    a = ap.parse_args(argv)
    from trials import report
    if a.cmd == "list":
        print(report.listing())
        return 0
    if a.cmd == "speed-table":
        print(report.speed_table())
        return 0
    if a.cmd == "compare" and a.seeds < 1:
        ap.error("--seeds must be >= 1")
    opt = _options(a)
    if a.cmd == "run":
        doc, tr = run(a.scenario, opt)
        _emit(doc, a.json, report.run_text(doc))
        if a.plot:
            report.plot_run(doc, tr, a.plot)
    else:
        doc, traces = compare(a.scenario, a.controllers, a.seeds, opt)
        _emit(doc, a.json, report.compare_text(doc))
        if a.plot:
            report.plot_compare(doc, traces, a.plot)
    return 0


if __name__ == "__main__":
    sys.exit(main())
