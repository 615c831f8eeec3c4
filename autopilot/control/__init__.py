"""Speed and heading controllers (Section VI of the paper, plus a PID baseline and our own).

    make_controller(name, model=None, **gains) -> Controller

``model`` defaults to the lightship nominal model of vessel/wamv14.toml (the paper's design
condition); ``gains`` are fields of the controller's gain dataclass.
"""
from __future__ import annotations

from autopilot.control.adaptive import AdaptiveBacksteppingController, AdaptiveGains
from autopilot.control.backstepping import BacksteppingController, BacksteppingGains
from autopilot.control.base import ControlInput, ControlOutput, Controller
from autopilot.control.dobs import DobsController, DobsGains
from autopilot.control.model import ControlModel
from autopilot.control.pid import PidController, PidGains
from autopilot.errors import ConfigError

CONTROLLERS: dict[str, str] = {
    "bs": "backstepping, eqs. (18)-(26), scale factors 0.5/0.05 (paper VI.A)",
    "abs": "adaptive backstepping: BS heading + MRAC surge, eqs. (29)-(37) (paper VI.B)",
    "pid": "ArduPilot-Rover-style speed PI + heading P -> turn-rate PID baseline",
    "dobs": "backstepping with reference models, surge disturbance observer, integral heading, yaw-priority allocation",
}
DEFAULT_CONTROLLER = "dobs"

_CLASSES = {
    "bs": (BacksteppingController, BacksteppingGains),
    "abs": (AdaptiveBacksteppingController, AdaptiveGains),
    "pid": (PidController, PidGains),
    "dobs": (DobsController, DobsGains),
}


def make_controller(name: str, model: ControlModel | None = None, **gains) -> Controller:
    """A fresh controller by name; unknown names or gains raise ConfigError naming them."""
    if name not in _CLASSES:
        raise ConfigError(f"unknown controller {name!r} (known: {', '.join(CONTROLLERS)})")
    cls, gains_cls = _CLASSES[name]
    known = gains_cls.__dataclass_fields__
    unknown = sorted(set(gains) - set(known))
    if unknown:
        raise ConfigError(f"controller {name!r}: unknown gain(s) {', '.join(unknown)} "
                          f"(known: {', '.join(known)})")
    return cls(model or ControlModel.from_vessel(), gains_cls(**gains))


__all__ = ["CONTROLLERS", "DEFAULT_CONTROLLER", "make_controller", "ControlModel",
           "ControlInput", "ControlOutput", "Controller"]
