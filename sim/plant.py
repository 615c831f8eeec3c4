"""Plant variations: the simulated boat made unlike the vessel file (docs/scenarios.md, "Plant uncertainty").

A real WAM-V's jets, drag, inertia and thrust differ from ``vessel/wamv14.toml`` by tens of
percent, and its two jets never match.  A :class:`PlantVariation` changes the *simulated* boat
only; the controllers keep the vessel file's nominal model.  Keys (``usv-sim --plant KEY=VALUE``,
campaign ``[vary]`` keys ``plant.KEY``):

| key                 | field               | changes                                                 | range     |
|---------------------|---------------------|---------------------------------------------------------|-----------|
| `motor-lag`         | motor_lag_s         | the jets' first-order time constant, s (vessel: 0.2)    | 0..2      |
| `drag-scale`        | drag_scale          | all surge drag: Table II X_u and X_uu, eq. (17)         | 0.2..5    |
| `yaw-damping-scale` | yaw_damping_scale   | N_r and N_rr of Table III (eqs. 10-11)                  | 0.2..5    |
| `inertia-scale`     | inertia_scale       | the rigid-body yaw inertia I_z (eq. 7)                  | 0.2..5    |
| `added-mass-scale`  | added_mass_scale    | X_udot, Y_vdot, Y_rdot, N_vdot, N_rdot (eqs. 7-8)       | 0..5      |
| `thrust-scale`      | thrust_scale        | both jets' thrust curve T(c, u) (bollard 204 N x s)     | 0.2..2    |
| `jet-asymmetry`     | jet_asymmetry       | port thrust x (1 + a), starboard x (1 - a)              | -0.5..0.5 |
| `sensor-latency`    | sensor_latency_s    | GPS and compass delivered late by this, s (hal.sitl)    | 0..1      |
| `gps-error-scale`   | gps_error_scale     | the SITL GPS's position and velocity errors x this (hal.sitl; 0: an ideal receiver) | 0..5 |
| `imu-noise-scale`   | imu_noise_scale     | the SITL XSENS's gyro and accelerometer white noise x this (hal.sitl; 0: noiseless) | 0..5 |

The scales apply to every displacement condition (the payload events keep switching the
nominal coefficients, each scaled the same way).
"""
from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, fields, replace

from vessel import Hydro

# key -> (field, lowest, highest)
PLANT_KEYS: dict[str, tuple[str, float, float]] = {
    "motor-lag": ("motor_lag_s", 0.0, 2.0),
    "drag-scale": ("drag_scale", 0.2, 5.0),
    "yaw-damping-scale": ("yaw_damping_scale", 0.2, 5.0),
    "inertia-scale": ("inertia_scale", 0.2, 5.0),
    "added-mass-scale": ("added_mass_scale", 0.0, 5.0),
    "thrust-scale": ("thrust_scale", 0.2, 2.0),
    "jet-asymmetry": ("jet_asymmetry", -0.5, 0.5),
    "sensor-latency": ("sensor_latency_s", 0.0, 1.0),
    "gps-error-scale": ("gps_error_scale", 0.0, 5.0),
    "imu-noise-scale": ("imu_noise_scale", 0.0, 5.0),
}
_KEY_OF = {name: key for key, (name, _, _) in PLANT_KEYS.items()}


@dataclass(frozen=True, slots=True)
class PlantVariation:
    """How the simulated boat differs from the vessel file (defaults: not at all)."""

    motor_lag_s: float | None = None     # None: the vessel file's motor_time_constant_s
    drag_scale: float = 1.0
    yaw_damping_scale: float = 1.0
    inertia_scale: float = 1.0
    added_mass_scale: float = 1.0
    thrust_scale: float = 1.0
    jet_asymmetry: float = 0.0
    sensor_latency_s: float = 0.0
    gps_error_scale: float = 1.0
    imu_noise_scale: float = 1.0

    def __post_init__(self) -> None:
        for key, (name, lo, hi) in PLANT_KEYS.items():
            value = getattr(self, name)
            if value is None and name == "motor_lag_s":
                continue
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ValueError(f"plant option {key}: {value!r} is not a finite number")
            if not lo <= value <= hi:
                raise ValueError(f"plant option {key}={value:g} outside {lo:g}..{hi:g}")

    @classmethod
    def from_options(cls, options: Mapping[str, float]) -> PlantVariation:
        """From ``{KEY: VALUE}`` (the JSON document's ``"plant"``); ValueError naming a bad key or value."""
        unknown = sorted(set(options) - set(PLANT_KEYS))
        if unknown:
            raise ValueError(f"unknown plant option {unknown[0]!r}; known: {', '.join(PLANT_KEYS)}")
        values = {}
        for key, value in options.items():
            try:
                values[PLANT_KEYS[key][0]] = float(value)
            except (TypeError, ValueError):
                raise ValueError(f"plant option {key}: {value!r} is not a number") from None
        return cls(**values)

    def options(self) -> dict[str, float]:
        """``{KEY: VALUE}`` of what differs from the vessel file (``{}`` for the nominal plant)."""
        out = {}
        for f in fields(self):
            value = getattr(self, f.name)
            if value != f.default:
                out[_KEY_OF[f.name]] = value
        return out

    @property
    def nominal(self) -> bool:
        return not self.options()

    def jet_scales(self) -> tuple[float, float]:
        """Thrust factors of the port and starboard jets."""
        s, a = self.thrust_scale, self.jet_asymmetry
        return s * (1.0 + a), s * (1.0 - a)

    def motor_lag(self, vessel_tau_s: float) -> float:
        """The simulated jets' time constant, s."""
        return vessel_tau_s if self.motor_lag_s is None else self.motor_lag_s

    def hydro(self, hy: Hydro) -> Hydro:
        """One condition's coefficients with the drag, damping, inertia and added-mass scales applied."""
        if (self.drag_scale, self.yaw_damping_scale, self.inertia_scale, self.added_mass_scale) == (1.0, 1.0, 1.0, 1.0):
            return hy
        d, n, a = self.drag_scale, self.yaw_damping_scale, self.added_mass_scale
        return replace(hy, X_u=d * hy.X_u, X_uu=d * hy.X_uu, Nr_k=n * hy.Nr_k, N_rr=n * hy.N_rr,
                       I_z_kgm2=self.inertia_scale * hy.I_z_kgm2,
                       X_udot=a * hy.X_udot, Y_vdot=a * hy.Y_vdot, Y_rdot=a * hy.Y_rdot,
                       N_vdot=a * hy.N_vdot, N_rdot=a * hy.N_rdot)


def parse_plant_option(text: str) -> tuple[str, float]:
    """``KEY=VALUE`` -> (KEY, VALUE), checked; ValueError naming what is wrong."""
    key, eq, value = text.strip().partition("=")
    key = key.strip()
    if not eq:
        raise ValueError(f"plant option {text!r}: expected KEY=VALUE, e.g. motor-lag=0.4")
    if key not in PLANT_KEYS:
        raise ValueError(f"unknown plant option {key!r}; known: {', '.join(PLANT_KEYS)}")
    try:
        number = float(value)
    except ValueError:
        raise ValueError(f"plant option {key}: {value.strip()!r} is not a number") from None
    PlantVariation.from_options({key: number})          # range check
    return key, number


def parse_plant(texts: Iterable[str]) -> PlantVariation:
    """Repeated ``KEY=VALUE`` texts (``--plant``) -> PlantVariation; a key given twice is an error."""
    options: dict[str, float] = {}
    for text in texts:
        key, value = parse_plant_option(text)
        if key in options:
            raise ValueError(f"plant option {key} given twice")
        options[key] = value
    return PlantVariation.from_options(options)
