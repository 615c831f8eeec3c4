"""Typed run-time parameters (ArduPilot style), persisted in MAVProxy's ``.parm`` format.

Every parameter has a type (float, int or bool), a default, bounds, units and a one-line
description.  Over MAVLink every value travels as a REAL32 float, so ``get`` always returns a
float.  ``set`` validates and raises :class:`ParameterError` naming the parameter and its
bounds; the old value is kept.

The ``.parm`` text format is the one of MAVProxy's ``param save`` / ``param load``: one
``NAME VALUE`` per line, ``#`` starts a comment (also at the end of a line), a comma may
separate name and value, values may be hex (``0x1F``).  ``save_parm`` writes atomically
(temporary file in the same directory, flush, fsync, rename, fsync of the directory), so a
crash at any moment leaves either the complete old file or the complete new one; the file
keeps its mode, and the temporary files a crash leaves are removed at the next start
(:func:`remove_stale_temporaries`).

Values must also agree with each other (:func:`consistency_problem`, checked on every change
and on every file or boot value set): each ``X_MIN <= X_TRIM <= X_MAX`` present with
``X_MIN < X_MAX`` (ArduPilot's rule for RCn_*: a switch or a throttle that rests at one end
has its trim there), a dead zone ``X_DZ`` under half of ``X_MAX - X_MIN``, distinct RC
channels, and no speed setpoint parameter (CRUISE_SPEED, WP_SPEED, RTL_SPEED) raised above
SPEED_MAX.  SPEED_MAX itself may be lowered below them, alone or in a file or set that gives
it: it is the operator's limit, and a setpoint parameter above it flies at SPEED_MAX (the
autopilot clamps every setpoint, from any source, and says so); a file saved after such a
change loads again.

Renamed parameters are migrated, not aliased: the single RC calibration of earlier versions
(RC_MIN, RC_TRIM, RC_MAX, RC_DZ) became per-channel RCn_MIN / RCn_TRIM / RCn_MAX / RCn_DZ
(ArduPilot's names).  A ``.parm`` file or a configuration that still has the old names
loads: each old value goes to every channel that the file does not set itself (RC_DZ, a
fraction of half travel, becomes counts: RC_DZ x (RCn_MAX - RCn_TRIM)); ``migrated`` says
what was translated, and the next save writes the new names only.  Over MAVLink only the
new names exist.
"""
from __future__ import annotations

import glob
import math
import os
import re
import stat
import tempfile
import types
from dataclasses import dataclass
from typing import Callable, Iterable, Iterator, Mapping

from autopilot.errors import ParameterError

NAME_MAX_CHARS = 16   # MAVLink param_id is char[16]
TMP_SUFFIX = ".tmp"   # write_atomic's temporary files: NAME.<random>.tmp
NAME_RE = re.compile(rf"[A-Z][A-Z0-9_]{{0,{NAME_MAX_CHARS - 1}}}")
KINDS = ("float", "int", "bool")
RANGE_SUFFIXES = ("_MIN", "_TRIM", "_MAX")         # X_MIN <= X_TRIM <= X_MAX, X_MIN < X_MAX
CHANNEL_PREFIX, MODE_CHANNEL = "RCMAP_", "MODE_CH"  # RC functions: one channel each
SPEED_SETPOINTS = ("CRUISE_SPEED", "WP_SPEED", "RTL_SPEED")   # not set above SPEED_MAX


@dataclass(frozen=True, slots=True)
class ParamSpec:
    name: str
    default: float
    lo: float
    hi: float
    kind: str = "float"        # "float" | "int" | "bool"
    units: str = ""
    description: str = ""
    choices: tuple[int, ...] = ()   # allowed values of an enumerated int (empty = any in bounds)
    reboot: bool = False            # takes effect at the next start only

    def __post_init__(self) -> None:
        if not (0 < len(self.name) <= NAME_MAX_CHARS) or self.name != self.name.upper():
            raise ValueError(f"parameter name {self.name!r}: 1..{NAME_MAX_CHARS} upper-case chars")
        if self.kind not in KINDS:
            raise ValueError(f"parameter {self.name}: kind {self.kind!r} not one of {KINDS}")
        if self.kind == "bool" and (self.lo, self.hi) != (0, 1):
            raise ValueError(f"parameter {self.name}: bool bounds must be 0..1")
        self.check(self.default)

    def bounds_text(self) -> str:
        if self.choices:
            return "one of " + ", ".join(str(c) for c in self.choices)
        return f"{self.lo:g}..{self.hi:g}"

    def check(self, value: float) -> float:
        """The value coerced to this parameter's type; ParameterError if it does not fit."""
        try:
            value = float(value)
        except (TypeError, ValueError):
            raise ParameterError(f"parameter {self.name}: value {value!r} is not a number") from None
        if not math.isfinite(value):
            raise ParameterError(f"parameter {self.name}: value {value} is not finite")
        if self.kind != "float":
            if value != round(value):
                raise ParameterError(f"parameter {self.name}: {value:g} is not an integer "
                                     f"(allowed {self.bounds_text()})")
            value = float(round(value))
        if not self.lo <= value <= self.hi or (self.choices and int(value) not in self.choices):
            raise ParameterError(f"parameter {self.name}: {value:g} outside "
                                 f"{self.bounds_text()}{' ' + self.units if self.units else ''}")
        return value


class ParamRegistry:
    """The vehicle's parameters, in a fixed order (the MAVLink param_index)."""

    def __init__(self, specs: Iterable[ParamSpec] = ()) -> None:
        self._specs: dict[str, ParamSpec] = {}
        self._values: dict[str, float] = {}
        self._order: list[str] = []
        self._listeners: list[Callable[[str, float], None]] = []
        self._validators: list[Callable[[str, float], None]] = []
        self._foreign: dict[str, float] = {}    # kept from a loaded file, not used here
        self.migrated: list[str] = []           # legacy names translated on load
        # live read-only view of the values: view[NAME] is ``get`` without a Python call (the tick)
        self.view: Mapping[str, float] = types.MappingProxyType(self._values)
        for spec in specs:
            self.register(spec)

    # ------------------------------------------------------------------ definition
    def register(self, spec: ParamSpec) -> None:
        if spec.name in self._specs:
            raise ValueError(f"parameter {spec.name} registered twice")
        self._specs[spec.name] = spec
        self._values[spec.name] = float(spec.default)
        self._order.append(spec.name)

    def on_change(self, listener: Callable[[str, float], None]) -> None:
        """Call ``listener(name, value)`` after every accepted change."""
        self._listeners.append(listener)

    def add_validator(self, validator: Callable[[str, float], None]) -> None:
        """``validator(name, value)`` may veto a change (raise ParameterError) before it is stored."""
        self._validators.append(validator)

    # ------------------------------------------------------------------ access
    def __len__(self) -> int:
        return len(self._order)

    def __contains__(self, name: object) -> bool:
        return name in self._specs

    def names(self) -> list[str]:
        return list(self._order)

    def spec(self, name: str) -> ParamSpec:
        try:
            return self._specs[name]
        except KeyError:
            raise ParameterError(f"unknown parameter {name!r}") from None

    def get(self, name: str) -> float:
        try:
            return self._values[name]
        except KeyError:
            raise ParameterError(f"unknown parameter {name!r}") from None

    def get_int(self, name: str) -> int:
        return int(self.get(name))

    def get_bool(self, name: str) -> bool:
        return self.get(name) != 0.0

    def index(self, name: str) -> int:
        self.spec(name)
        return self._order.index(name)

    def items(self) -> Iterator[tuple[str, float]]:
        return ((name, self._values[name]) for name in self._order)

    def set(self, name: str, value: float) -> float:
        """Validate and store; returns the stored value.  ParameterError keeps the old one."""
        checked = self.spec(name).check(value)
        if checked != self._values[name]:
            self._check_consistent({name: checked})
            self._store(name, checked)
        return checked

    def set_many(self, values: dict[str, float]) -> None:
        """All or nothing: every value, and the new set as a whole, is checked before any is
        stored."""
        checked = {name: self.spec(name).check(value) for name, value in values.items()}
        changed = {name: v for name, v in checked.items() if v != self._values[name]}
        self._check_consistent(changed, given=checked)
        for name, value in changed.items():
            self._store(name, value)

    def _check_consistent(self, changed: dict[str, float], given=()) -> None:
        """``changed`` values with the others; the rules of every name changed or ``given``
        (a file that states SPEED_MAX lowers it, even to the value it already has)."""
        problem = consistency_problem({**self._values, **changed}, {*changed, *given})
        if problem:
            raise ParameterError(problem)

    def _store(self, name: str, value: float) -> None:
        for validator in self._validators:
            validator(name, value)
        self._values[name] = value
        for listener in self._listeners:
            listener(name, value)

    # ------------------------------------------------------------------ .parm files
    def format_parm(self) -> str:
        lines = ["# usv-autopilot parameters (MAVProxy .parm format)"]
        for name, value in self.items():
            text = repr(value) if self._specs[name].kind == "float" else str(int(value))
            lines.append(f"{name:<{NAME_MAX_CHARS}} {text}")
        if self._foreign:
            lines.append("# kept from an earlier file, not used by this configuration")
            lines.extend(f"{name:<{NAME_MAX_CHARS}} {value!r}" for name, value in self._foreign.items())
        return "\n".join(lines) + "\n"

    def save_parm(self, path: str | os.PathLike) -> None:
        """Write every parameter atomically (temp file, fsync, rename, fsync dir)."""
        write_atomic(path, self.format_parm().encode("ascii"))

    def load_parm(self, path: str | os.PathLike,
                  keep_unknown: bool | Callable[[str], bool] = False) -> int:
        """Load a ``.parm`` file; all or nothing.  Returns the number of values applied.

        A malformed line, a name that is not a MAVLink parameter name (16 ASCII capitals,
        digits or '_'), a name given twice, an unknown name, a value out of bounds or not
        finite, or values that disagree (:func:`consistency_problem`) raise ParameterError
        naming the file (and line), and change nothing.  Unknown names accepted by
        ``keep_unknown`` (e.g. the gains of a controller not flown now) are kept as they
        are and written back by ``save_parm``, so switching controllers loses nothing.
        """
        with open(path, encoding="utf-8", errors="replace") as stream:
            text = stream.read()
        values, foreign, legacy, seen = {}, {}, {}, {}
        for line_no, raw in enumerate(text.splitlines(), start=1):
            where = f"{os.fspath(path)}:{line_no}"
            fields = raw.split("#")[0].replace(",", " ").split()
            if not fields:
                continue
            if len(fields) != 2:
                raise ParameterError(f"{where}: expected 'NAME VALUE', got {raw.strip()!r}")
            name, text_value = fields
            if not NAME_RE.fullmatch(name):
                raise ParameterError(f"{where}: {name!r} is not a parameter name (1-"
                                     f"{NAME_MAX_CHARS} ASCII capitals, digits or '_')")
            if name in seen:
                raise ParameterError(f"{where}: {name} given twice (first on line {seen[name]})")
            seen[name] = line_no
            if name in LEGACY_RC and f"RC1_{LEGACY_RC[name][0]}" in self._specs:
                try:
                    legacy[name] = _check_legacy(name, parse_parm_value(text_value))
                except ParameterError as exc:
                    raise ParameterError(f"{where}: {exc}") from None
                continue
            try:
                value = parse_parm_value(text_value)
                if name in self._specs:
                    values[name] = self._specs[name].check(value)
                elif keep_unknown is True or (callable(keep_unknown) and keep_unknown(name)):
                    if not math.isfinite(value):
                        raise ParameterError(f"parameter {name}: value {value} is not finite")
                    foreign[name] = value
                else:
                    raise ParameterError(f"unknown parameter {name!r}")
            except ParameterError as exc:
                raise ParameterError(f"{where}: {exc}") from None
        values, notes = migrate_legacy({**legacy, **values})
        try:
            self.set_many(values)
        except ParameterError as exc:
            raise ParameterError(f"{os.fspath(path)}: {exc}") from None
        self._foreign.update(foreign)
        self.migrated += [f"{os.fspath(path)}: {note}" for note in notes]
        return len(values)


# --------------------------------------------------------------------------- legacy names
RC_CHANNELS = 16
LEGACY_RC = {"RC_MIN": ("MIN", 0.0, 2047.0), "RC_TRIM": ("TRIM", 0.0, 2047.0),
             "RC_MAX": ("MAX", 0.0, 2047.0), "RC_DZ": ("DZ", 0.0, 0.5)}


def _check_legacy(name: str, value: float) -> float:
    _, lo, hi = LEGACY_RC[name]
    if not (math.isfinite(value) and lo <= value <= hi):
        raise ParameterError(f"parameter {name}: {value:g} outside {lo:g}..{hi:g}")
    return value


def migrate_legacy(values: dict[str, float]) -> tuple[dict[str, float], list[str]]:
    """``values`` with the legacy RC names translated (module docstring), and what was done."""
    if not any(name in values for name in LEGACY_RC):
        return values, []
    out = {name: value for name, value in values.items() if name not in LEGACY_RC}
    notes = []
    for old in ("RC_MIN", "RC_TRIM", "RC_MAX"):
        if old in values:
            suffix = LEGACY_RC[old][0]
            for ch in range(1, RC_CHANNELS + 1):
                out.setdefault(f"RC{ch}_{suffix}", float(round(_check_legacy(old, values[old]))))
            notes.append(f"{old} {values[old]:g} -> RC1..{RC_CHANNELS}_{suffix}")
    if "RC_DZ" in values:
        fraction = _check_legacy("RC_DZ", values["RC_DZ"])
        for ch in range(1, RC_CHANNELS + 1):
            half = out.get(f"RC{ch}_MAX", RC_DEFAULTS["MAX"]) - out.get(f"RC{ch}_TRIM", RC_DEFAULTS["TRIM"])
            out.setdefault(f"RC{ch}_DZ", float(max(0, round(fraction * half))))
        notes.append(f"RC_DZ {fraction:g} (fraction of half travel) -> RC1..{RC_CHANNELS}_DZ (counts)")
    return out, notes


def consistency_problem(values: Mapping[str, float], changed: Iterable[str]) -> str:
    """Why ``values`` (all parameters, after a change of the names ``changed``) do not agree
    with each other, or "" when they do.  Only rules touching a changed name are checked;
    each applies to whichever names exist (RC_MIN / RC_MAX, RC1_MIN / RC1_TRIM / RC1_MAX ...).
    """
    changed = set(changed)
    for stem in sorted({n.rsplit("_", 1)[0] for n in changed if n.endswith((*RANGE_SUFFIXES, "_DZ"))}):
        lo, trim, hi = (values.get(stem + suffix) for suffix in RANGE_SUFFIXES)
        if lo is None or hi is None:
            continue
        if not lo < hi:
            return f"{stem}_MIN {lo:g} must be below {stem}_MAX {hi:g}"
        if trim is not None and not lo <= trim <= hi:
            return f"{stem}_TRIM {trim:g} must lie within {stem}_MIN {lo:g} .. {stem}_MAX {hi:g}"
        dz = values.get(stem + "_DZ")
        if dz is not None and not 2 * dz < hi - lo:
            return f"{stem}_DZ {dz:g} must be under half of {stem}_MAX - {stem}_MIN ({hi - lo:g})"
    if any(n.startswith(CHANNEL_PREFIX) or n == MODE_CHANNEL for n in changed):
        owner: dict[float, str] = {}
        for name, channel in values.items():
            if name.startswith(CHANNEL_PREFIX) or name == MODE_CHANNEL:
                if channel in owner:
                    return f"{owner[channel]} and {name} both on RC channel {channel:g}"
                owner[channel] = name
    if "SPEED_MAX" in values and "SPEED_MAX" not in changed:    # lowering it: they fly at it
        for name in SPEED_SETPOINTS:
            if name in changed and values.get(name, 0.0) > values["SPEED_MAX"]:
                return (f"{name} {values[name]:g} m/s above SPEED_MAX {values['SPEED_MAX']:g}"
                        f" m/s (raise SPEED_MAX first)")
    return ""


def parse_parm_value(text: str) -> float:
    """A value as MAVProxy writes it: decimal, exponent or ``0x`` hex."""
    try:
        if text.lower().startswith("0x"):
            return float(int(text[2:], 16))
        return float(text)
    except ValueError:
        raise ParameterError(f"value {text!r} is not a number") from None


def write_atomic(path: str | os.PathLike, data: bytes) -> None:
    """Replace ``path`` by ``data`` so that readers only ever see the old or the new file.

    The file keeps its mode (a new one gets 0666 less the umask, as ``open`` would).
    """
    path = os.fspath(path)
    directory = os.path.dirname(os.path.abspath(path))
    try:
        mode = stat.S_IMODE(os.stat(path).st_mode)
    except FileNotFoundError:
        mode = 0o666 & ~_umask()
    fd, tmp_path = tempfile.mkstemp(prefix=os.path.basename(path) + ".", suffix=TMP_SUFFIX,
                                    dir=directory)
    try:
        with os.fdopen(fd, "wb") as tmp:
            os.fchmod(tmp.fileno(), mode)
            tmp.write(data)
            tmp.flush()
            os.fsync(tmp.fileno())
        os.replace(tmp_path, path)
    except BaseException:
        if os.path.exists(tmp_path):
            os.unlink(tmp_path)
        raise
    dir_fd = os.open(directory, os.O_RDONLY)
    try:
        os.fsync(dir_fd)
    finally:
        os.close(dir_fd)


def remove_stale_temporaries(path: str | os.PathLike) -> list[str]:
    """Remove the temporary files ``write_atomic(path, ...)`` leaves when killed mid-write.

    Call at start, before anything saves ``path`` (never while another process may).
    Returns the files removed.
    """
    path = os.fspath(path)
    pattern = os.path.join(glob.escape(os.path.dirname(os.path.abspath(path))),
                           glob.escape(os.path.basename(path)) + ".*" + TMP_SUFFIX)
    removed = []
    for stale in glob.glob(pattern):
        try:
            if os.path.isfile(stale) and not os.path.islink(stale):
                os.unlink(stale)
                removed.append(stale)
        except OSError:
            pass
    return removed


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def _p(name, default, lo, hi, kind="float", units="", description="", choices=(), reboot=False):
    return ParamSpec(name, default, lo, hi, kind, units, description, tuple(choices), reboot)


# Documented defaults.  Failsafe names and meanings follow ArduPilot Rover.
FS_ACTION_NONE, FS_ACTION_HOLD, FS_ACTION_DISARM = 0, 2, 5
# RC calibration defaults: a FrSky receiver (172..1811, 992 centre), dead zone 40 counts
# (25 us, about 5 % of half travel)
RC_DEFAULTS = {"MIN": 172, "TRIM": 992, "MAX": 1811, "DZ": 40}

VEHICLE_PARAMS: tuple[ParamSpec, ...] = (
    _p("LOOP_RATE_HZ", 50, 1, 200, "int", "Hz", "control loop rate", reboot=True),
    _p("CRUISE_SPEED", 1.0, 0.0, 3.0, units="m/s", description="AUTO surge speed setpoint"),
    _p("SPEED_MAX", 2.8, 0.1, 3.0, units="m/s", description="largest accepted speed setpoint"),
    _p("ARMING_CHECK", 1, 0, 1, "bool", description="run pre-arm checks (0 = skip, unsafe)"),
    _p("ARMING_RC_REQ", 1, 0, 1, "bool", description="RC must be present to arm"),
    _p("FS_ACTION", FS_ACTION_HOLD, 0, 5, "int", description="failsafe action: 0 none, 2 HOLD, "
       "5 disarm", choices=(FS_ACTION_NONE, FS_ACTION_HOLD, FS_ACTION_DISARM)),
    _p("FS_TIMEOUT", 1.5, 0.0, 30.0, units="s", description="RC/GCS loss lasts this long "
       "before FS_ACTION"),
    _p("FS_THR_ENABLE", 1, 0, 1, "bool", description="RC-loss failsafe enabled"),
    _p("FS_RC_TIMEOUT", 0.5, 0.05, 5.0, units="s", description="no valid RC frame this long = "
       "RC lost"),
    _p("FS_GCS_ENABLE", 0, 0, 1, "bool", description="ground-station heartbeat failsafe enabled"),
    _p("FS_GCS_TIMEOUT", 5.0, 1.0, 120.0, units="s", description="no GCS heartbeat this long = "
       "GCS lost"),
    _p("FS_EKF_ENABLE", 1, 0, 1, "bool", description="EKF unhealthy or sensor stale -> HOLD"),
    _p("FS_IMU_TIMEOUT", 0.2, 0.01, 5.0, units="s", description="IMU stale after this long"),
    _p("FS_CMP_TIMEOUT", 1.0, 0.05, 10.0, units="s", description="compass stale after this long"),
    _p("FS_GPS_TIMEOUT", 0.75, 0.1, 30.0, units="s", description="GPS stale after this long "
       "(EKF dead-reckons; health only)"),
    _p("FS_LOOP_TIMEOUT", 0.5, 0.05, 10.0, units="s", description="loop stalled this long -> "
       "motors off"),
    _p("RCMAP_THROTTLE", 3, 1, 16, "int", description="RC channel of throttle"),
    _p("RCMAP_STEER", 1, 1, 16, "int", description="RC channel of steering"),
    _p("MODE_CH", 5, 1, 16, "int", description="RC channel of the MANUAL/AUTO switch"),
    *(_p(f"RC{ch}_{suffix}", RC_DEFAULTS[suffix], 0, 2047, "int", "SBUS",
         f"channel {ch}: {text} (`usv-gcs rc calibrate`)")
      for ch in range(1, RC_CHANNELS + 1)
      for suffix, text in (("MIN", "value at the low end"), ("TRIM", "value at centre"),
                           ("MAX", "value at the high end"),
                           ("DZ", "dead zone about TRIM"))),
    _p("MAN_THR_MAX", 1.0, 0.0, 1.0, description="largest jet command in MANUAL"),
    _p("TEST_TYPE", 0, 0, 3, "int", description="TEST manoeuvre: 0 acceleration, 1 zig-zag, "
       "2 coast-down, 3 turn", choices=(0, 1, 2, 3)),
    _p("TEST_THR", 1.0, 0.0, 1.0, description="jet command of the TEST manoeuvres"),
    _p("TEST_DURATION", 60.0, 1.0, 600.0, units="s", description="TEST length (coast-down: the "
       "run-up), then HOLD"),
    _p("TEST_ZZ_HALF", 7.0, 0.5, 60.0, units="s", description="zig-zag: time per side"),
    _p("TEST_COAST", 40.0, 5.0, 300.0, units="s", description="coast-down: motors-off time "
       "after the run-up"),
    _p("TEST_TURN_DIR", 1, -1, 1, "int", description="turn: 1 to starboard (port jet), -1 to "
       "port", choices=(-1, 1)),
)

# Navigation (autopilot/navigation).  Rover's names where Rover has the parameter; NAV_* are
# ours (the guidance law and its turn handling, derived in autopilot/navigation/guidance.py).
DONE_HOLD, DONE_LOITER = 0, 1
FENCE_ACTION_REPORT, FENCE_ACTION_RTL, FENCE_ACTION_HOLD, FENCE_ACTION_LOITER = 0, 1, 2, 6
FENCE_TYPE_CIRCLE, FENCE_TYPE_POLYGON = 2, 4
GUIDANCE_LAWS = ("los", "alos", "ilos")      # NAV_GUIDANCE values 0, 1, 2

NAV_PARAMS: tuple[ParamSpec, ...] = (
    _p("WP_RADIUS", 2.0, 0.3, 100.0, units="m", description="waypoint acceptance radius"),
    _p("WP_SPEED", 0.0, 0.0, 3.0, units="m/s", description="AUTO leg speed (0: CRUISE_SPEED)"),
    _p("RTL_SPEED", 0.0, 0.0, 3.0, units="m/s", description="RTL speed (0: WP_SPEED)"),
    _p("RTL_DONE_BEHAVE", DONE_LOITER, 0, 1, "int", description="at home after RTL: 0 HOLD "
       "(jets idle), 1 loiter", choices=(DONE_HOLD, DONE_LOITER)),
    _p("MIS_DONE_BEHAVE", DONE_LOITER, 0, 1, "int", description="after the last mission item: 0 "
       "HOLD (jets idle), 1 loiter there", choices=(DONE_HOLD, DONE_LOITER)),
    _p("LOIT_RADIUS", 2.0, 0.5, 50.0, units="m", description="loiter: pushed out beyond this, "
       "creep back"),
    _p("LOIT_SPEED", 0.5, 0.1, 1.5, units="m/s", description="loiter: largest creep speed"),
    _p("FENCE_ENABLE", 0, 0, 1, "bool", description="geofence enabled"),
    _p("FENCE_ACTION", FENCE_ACTION_RTL, 0, 6, "int", description="on a breach: 0 report only, "
       "1 RTL (HOLD if RTL refused), 2 HOLD, 6 loiter (HOLD if refused)",
       choices=(FENCE_ACTION_REPORT, FENCE_ACTION_RTL, FENCE_ACTION_HOLD, FENCE_ACTION_LOITER)),
    _p("FENCE_MARGIN", 2.0, 0.0, 100.0, units="m", description="a breach clears this far back "
       "inside; GUIDED targets must be this far inside"),
    _p("FENCE_TYPE", FENCE_TYPE_CIRCLE | FENCE_TYPE_POLYGON, 0, 15, "int",
       description="fences used (bits): 2 circle FENCE_RADIUS about home, 4 uploaded polygons "
       "and circles"),
    _p("FENCE_RADIUS", 300.0, 10.0, 10000.0, units="m", description="circular fence about home"),
    _p("RALLY_INCL_HOME", 1, 0, 1, "bool", description="RTL may go home (else the nearest rally "
       "point only)"),
    _p("NAV_GUIDANCE", 1, 0, 2, "int", description="path-following law: 0 LOS, 1 ALOS, 2 ILOS",
       choices=(0, 1, 2)),
    _p("NAV_LOOKAHEAD", 1.2, 0.5, 20.0, units="boat lengths", description="LOS lookahead Delta at "
       "1.5 m/s (in proportion to the speed, at least one boat length)"),
    _p("NAV_ADAPT_GAIN", 1.0e-3, 0.0, 0.1, units="1/s^2", description="ALOS drift adaptation "
       "gain gamma_w"),
    _p("NAV_TURN_RATE", 8.0, 1.0, 20.0, units="deg/s", description="yaw rate of a heading step "
       "(the wheel-over point allows for it)"),
    _p("NAV_TURN_LAG", 6.7, 0.0, 30.0, units="s", description="lag of the heading loop to a ramp "
       "(the wheel-over point allows for it)"),
    _p("NAV_TURN_SPEED", 0.6, 0.1, 3.0, units="m/s", description="speed of turns sharper than "
       "20 deg"),
    _p("NAV_SPEED_MIN", 0.3, 0.1, 1.5, units="m/s", description="lowest speed of turns and "
       "reversals"),
    _p("NAV_BRAKE_TC", 10.0, 1.0, 60.0, units="s", description="the boat slows as du/dt = -u/this "
       "with its jets idle (braking into turns and stops)"),
)


def default_registry(extra: Iterable[ParamSpec] = ()) -> ParamRegistry:
    """The vehicle parameters plus ``extra`` (e.g. the controller gains)."""
    return ParamRegistry((*VEHICLE_PARAMS, *NAV_PARAMS, *extra))
