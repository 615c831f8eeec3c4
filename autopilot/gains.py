"""Controller gains as run-time parameters (``BS_K1``, ``ABS_GAMMA``, ``DOBS_K2``, ...).

The numeric fields of the configured controller's gain dataclass become parameters named
``<CONTROLLER>_<FIELD>`` (upper case, unit suffixes dropped); fields whose name would not
fit MAVLink's 16 characters, and non-numeric fields, stay settable through
``[control].gains`` only.  Bounds are 0 .. 100 x the default (at least 0..1); the gain
dataclass's own checks also apply (a change it rejects raises ParameterError and keeps the
old value).  A change rebuilds the controller with the new gains (integrators and
adaptive estimates restart, as on entering AUTO).
"""
from __future__ import annotations

import dataclasses
import math
import re

from autopilot import control
from autopilot.control.base import Controller
from autopilot.errors import ConfigError, ParameterError
from autopilot.params import NAME_MAX_CHARS, ParamRegistry, ParamSpec

_UNIT_SUFFIX = re.compile(r"_(m_s2|m_s|rad_s2|rad_s|nm|n|s|deg|rad)$")


def is_gain_name(name: str) -> bool:
    """A gain parameter of any known controller (kept in a file while another one flies)."""
    return any(name.startswith(f"{controller.upper()}_") for controller in control.CONTROLLERS)


def param_name(controller_name: str, field_name: str) -> str:
    return f"{controller_name}_{_UNIT_SUFFIX.sub('', field_name.lower())}".upper()


def gain_fields(controller: Controller) -> dict[str, str]:
    """Parameter name -> gain field, for the gains that fit a parameter."""
    gains = controller.gains
    names = {}
    for f in dataclasses.fields(gains):
        value = getattr(gains, f.name)
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            continue
        name = param_name(controller.name, f.name)
        if len(name) <= NAME_MAX_CHARS and name not in names:
            names[name] = f.name
    return names


def gain_specs(controller: Controller) -> list[ParamSpec]:
    gains = controller.gains
    specs = []
    for name, field_name in gain_fields(controller).items():
        default = float(getattr(gains, field_name))
        kind = "int" if isinstance(getattr(gains, field_name), int) else "float"
        lo, hi = (0.0, max(100.0 * default, 1.0)) if default >= 0 else (100.0 * default, 0.0)
        specs.append(ParamSpec(name, default, lo, hi, kind,
                               description=f"{controller.name} gain {field_name}"))
    return specs


class GainBinding:
    """Keeps ``holder.controller`` built from the gain parameters of ``params``."""

    def __init__(self, holder, params: ParamRegistry) -> None:
        self.holder = holder
        self.params = params
        self.fields = {name: field for name, field in gain_fields(holder.controller).items()
                       if name in params}
        params.add_validator(self._validate)
        params.on_change(self._changed)
        if self.gains_from_params() != holder.controller.gains:   # e.g. a saved parameter file
            self.rebuild()

    def gains_from_params(self, **override: float):
        gains = self.holder.controller.gains
        values = {field: self.params.get(name) for name, field in self.fields.items()}
        values.update(override)
        values = {field: int(v) if isinstance(getattr(gains, field), int) else v
                  for field, v in values.items()}
        return dataclasses.replace(gains, **values)

    def _validate(self, name: str, value: float) -> None:
        if name in self.fields:
            try:
                self.gains_from_params(**{self.fields[name]: value})
            except (ParameterError, ValueError, TypeError) as exc:
                raise ParameterError(f"parameter {name}: {exc}") from None

    def _changed(self, name: str, _value: float) -> None:
        if name in self.fields:
            self.rebuild()

    def rebuild(self) -> Controller:
        old = self.holder.controller
        gains = self.gains_from_params()
        fields = {f.name: getattr(gains, f.name) for f in dataclasses.fields(gains)}
        try:
            self.holder.controller = control.make_controller(old.name, model=old.model, **fields)
        except ConfigError as exc:
            raise ParameterError(str(exc)) from None
        return self.holder.controller
