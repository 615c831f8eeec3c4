"""The pilot's inputs: the RC transmitter (channel map, calibration, mode switch) and the
ground station's sticks.

Channels (1-based, as printed on the transmitter) are ArduPilot Rover's: RCMAP_ROLL steers,
RCMAP_THROTTLE is the throttle; RCMAP_PITCH and RCMAP_YAW name the channels of Rover's pitch
and lateral inputs, which this boat (no lateral thrust) reads nothing from, and are kept so
that a ground station's RC calibration knows every stick.  Each channel has its own
calibration RCn_MIN / RCn_TRIM / RCn_MAX / RCn_DZ (microseconds, as the receiver's frames:
``hal.sbus``) and RCn_REVERSED.  Parameters that do not make a valid map (two functions on one
channel ...) are refused by the registry; a map the driver still rejects keeps the previous
one, says why, and fails the pre-arm check.

The mode switch (MODE_CH) is Rover's six-position switch: its pulse, against the fixed widths
1230 / 1360 / 1490 / 1620 / 1749 us, selects MODE1 .. MODE6 when it moves (and, at the first
frame, only a mode the sticks drive: a boat does not start a mission because its switch was
left up), once the new position has held for RC_SWITCH_DEBOUNCE_S: SBUS has no checksum, and
a channel value garbled in one frame must not change the mode.

The sticks MANUAL flies on (precedence): the RC's whenever the RC is present and a stick is off
its trim (the safety pilot takes over by touching a stick, and keeps it while holding it);
otherwise the ground station's (MANUAL_CONTROL, RC override) while fresh, i.e. within
RC_OVERRIDE_TIME of the last (then they count as centred: jets idle); otherwise the RC's
(centred).  After the RC has taken over, ground-station sticks count again only once they have
come back to neutral (throttle idle, steering centred), so that a joystick left pushed does not
drive the boat the moment the safety pilot lets go.
"""
from __future__ import annotations

import bisect
import dataclasses
import math
from dataclasses import dataclass
from typing import Any, Callable, Mapping

from autopilot.control.signals import clamp
from autopilot.errors import ParameterError
from autopilot.modes import MODE_CLASSES, mode_class
from autopilot.modes.base import ModeRequest
from autopilot.modes.loiter import Loiter
from autopilot.modes.manual import Manual
from autopilot.params import param
from hal.interfaces import RcFrame
from hal.sbus import FRSKY, PULSE_MAX_US, PULSE_MIN_US, RcCalibration, RcChannelMap, counts_to_us

RC_CHANNELS = 16
RC_SWITCH_DEBOUNCE_S = 0.2   # a new mode-switch position counts once held this long (Rover's)
RC_DZ_US = 25                # chosen: about 5 % of half travel
SWITCH_POSITIONS = 6
SWITCH_EDGES_US = (1230, 1360, 1490, 1620, 1749)    # upper pulse of positions 1..5 (Rover's)
GCS_NEUTRAL_STEERING = 0.05  # ground-station steering this close to centre counts as centred
SELECTABLE_MODES = {m.number: m.name for m in MODE_CLASSES if m.user_selectable}
# MODE1..6 defaults: the switch's low half MANUAL, its high half AUTO (FrSky's centre, 1494 us,
# is in the high half, as it was with the two-position switch of earlier versions)
MODE_DEFAULTS = (Manual.number,) * 3 + (next(m.number for m in MODE_CLASSES if m.flies_mission),) * 3


@dataclass(frozen=True, slots=True)
class RcParameters:
    RCMAP_ROLL: int = param(1, 1, RC_CHANNELS, description="RC channel of steering (Rover's roll input)")
    RCMAP_PITCH: int = param(2, 1, RC_CHANNELS, description="RC channel of Rover's pitch input (unused: "
                             "calibrated, read by nothing)")
    RCMAP_THROTTLE: int = param(3, 1, RC_CHANNELS, description="RC channel of throttle")
    RCMAP_YAW: int = param(4, 1, RC_CHANNELS, description="RC channel of Rover's lateral input (unused: "
                           "no lateral thrust)")
    MODE_CH: int = param(5, 1, RC_CHANNELS, description="RC channel of the mode switch (MODE1..6)")
    MODE1: int = param(MODE_DEFAULTS[0], 0, 255, description="mode of switch position 1 (pulse <= 1230 us)",
                       choices=SELECTABLE_MODES)
    MODE2: int = param(MODE_DEFAULTS[1], 0, 255, description="mode of switch position 2 (1231..1360 us)",
                       choices=SELECTABLE_MODES)
    MODE3: int = param(MODE_DEFAULTS[2], 0, 255, description="mode of switch position 3 (1361..1490 us)",
                       choices=SELECTABLE_MODES)
    MODE4: int = param(MODE_DEFAULTS[3], 0, 255, description="mode of switch position 4 (1491..1620 us)",
                       choices=SELECTABLE_MODES)
    MODE5: int = param(MODE_DEFAULTS[4], 0, 255, description="mode of switch position 5 (1621..1749 us)",
                       choices=SELECTABLE_MODES)
    MODE6: int = param(MODE_DEFAULTS[5], 0, 255, description="mode of switch position 6 (>= 1750 us)",
                       choices=SELECTABLE_MODES)
    RC_OVERRIDE_TIME: float = param(1.0, 0.1, 10.0, "s", "ground-station sticks (MANUAL_CONTROL, RC "
                                    "override) count as centred this long after the last")


_CALIBRATION = (("MIN", FRSKY.min, "pulse at the low end"), ("TRIM", FRSKY.trim, "pulse at centre"),
                ("MAX", FRSKY.max, "pulse at the high end"), ("DZ", RC_DZ_US, "dead zone about TRIM"))
RcCalibrationParameters: Any = dataclasses.make_dataclass(
    "RcCalibrationParameters",
    [field for ch in range(1, RC_CHANNELS + 1) for field in [
        *((f"RC{ch}_{suffix}", int, param(default, 0 if suffix == "DZ" else PULSE_MIN_US,
                                          200 if suffix == "DZ" else PULSE_MAX_US, "us",
                                          f"channel {ch}: {text} (`usv-gcs rc calibrate`)"))
          for suffix, default, text in _CALIBRATION),
        (f"RC{ch}_REVERSED", bool, param(False, 0, 1, description=f"channel {ch}: reversed"))]],
    frozen=True, slots=True)


def switch_position(pulse_us: int) -> int | None:
    """Position 1..6 of a six-position switch at ``pulse_us`` (None: not a valid pulse)."""
    if not PULSE_MIN_US < pulse_us < PULSE_MAX_US:
        return None
    return bisect.bisect_left(SWITCH_EDGES_US, pulse_us) + 1     # the first edge at or above it


class PilotInput:
    """The latest valid RC frame, the channel map, the mode switch and the GCS sticks."""

    def __init__(self, params: Any, event: Callable[[str, str], None]) -> None:
        self._event = event
        self.frame: RcFrame | None = None          # latest valid frame
        self.params_ok = True
        self._rc = RcParameters()
        self._cal: Any = None
        self._map: RcChannelMap | None = None
        self._map_good = RcChannelMap()
        self._switch: int | None = None            # settled switch position
        self._switch_moved: tuple[int, float] | None = None   # new position, since t_s
        self._gcs = (0.0, 0.0, -math.inf)         # throttle, steering, t_s
        self._gcs_blocked = False                 # the RC took over: GCS sticks wait for neutral
        params.bind(RcParameters, self._set_rc)
        params.bind(RcCalibrationParameters, self._set_cal)

    def _set_rc(self, p: RcParameters) -> None:
        self._rc, self._map = p, None

    def _set_cal(self, p: Any) -> None:
        self._cal, self._map = p, None

    def rc_map(self) -> RcChannelMap:
        """Channel assignment and per-channel calibration from RCMAP_*/MODE_CH/RCn_*."""
        if self._map is None:
            rc, cal = self._rc, self._cal
            try:
                calibration = tuple(RcCalibration(*(getattr(cal, f"RC{ch}_{suffix}") for suffix
                                                    in ("MIN", "TRIM", "MAX", "DZ", "REVERSED")))
                                    for ch in range(1, RC_CHANNELS + 1))
                self._map = RcChannelMap(rc.RCMAP_THROTTLE, rc.RCMAP_ROLL, rc.MODE_CH, calibration)
                self.params_ok = True
            except ValueError as exc:   # keep the previous assignment, say why
                self._event("param", f"RC parameters rejected: {exc}")
                self._map = self._map_good
                self.params_ok = False
            self._map_good = self._map
        return self._map

    def params_valid(self) -> bool:
        """The RC parameters make a valid channel map (the pre-arm check)."""
        self.rc_map()
        return self.params_ok

    # ------------------------------------------------------------------ inputs
    def take(self, frame: RcFrame) -> None:
        """A frame from the receiver (the last valid one is kept)."""
        if not frame.frame_lost and not frame.failsafe and len(frame.channels) >= RC_CHANNELS:
            self.frame = frame

    def gcs_sticks(self, throttle: float, steering: float, now: float,
                   source: str = "gcs") -> tuple[bool, str]:
        """Ground-station sticks (-1..1); see the module's precedence rule."""
        if not (math.isfinite(throttle) and math.isfinite(steering)):
            return False, "stick values must be finite"
        throttle, steering = clamp(throttle, -1.0, 1.0), clamp(steering, -1.0, 1.0)
        if self._gcs_blocked and throttle <= 0.0 and abs(steering) <= GCS_NEUTRAL_STEERING:
            self._gcs_blocked = False
        self._gcs = (throttle, steering, now)
        return True, f"sticks from {source}"

    def sticks(self, now: float, rc_present: bool) -> tuple[float, float]:
        """Throttle and steering -1..1 by the precedence rule (each RC channel's dead zone applied)."""
        rc = None
        if self.frame is not None and rc_present:
            rc_map = self.rc_map()
            rc = rc_map.throttle_of(self.frame), rc_map.steering_of(self.frame)
            if rc != (0.0, 0.0):
                self._gcs_blocked = True
                return rc
        throttle, steering, t_s = self._gcs
        if now - t_s <= self._rc.RC_OVERRIDE_TIME and not self._gcs_blocked:
            return throttle, steering
        return rc if rc is not None else (0.0, 0.0)

    def switch_moved(self, rc_present: bool) -> int | None:
        """The mode (MODEn) of a switch position newly settled, else None; at the first frame
        only a mode the sticks drive."""
        frame = self.frame
        if frame is None or not rc_present:
            return None
        position = switch_position(self.rc_map().switch_us(frame))
        if position is None or position == self._switch:
            self._switch_moved = None
            return None
        if self._switch_moved is None or self._switch_moved[0] != position:
            self._switch_moved = (position, frame.t_s)
        if frame.t_s - self._switch_moved[1] < RC_SWITCH_DEBOUNCE_S - 1e-9:
            return None
        self._switch_moved = None
        first = self._switch is None
        self._switch = position
        number = getattr(self._rc, f"MODE{position}")
        cls = mode_class(number)
        return number if not first or (cls is not None and cls.manual_input) else None


def switch_request(number: int | None, mission_problem: Callable[[], str]) -> ModeRequest | None:
    """The mode a newly settled switch position asks for (its MODEn), or, for a mode that flies
    the mission when the mission cannot be flown (``mission_problem`` says why not), LOITER
    where the boat is -- a boat whose operator flips to "auto" should not drift off, nor be left
    in MANUAL with the sticks centred."""
    if number is None:
        return None
    cls = mode_class(number)
    if cls is not None and cls.flies_mission:
        why = mission_problem()
        if why:
            return ModeRequest(Loiter.number, "RC switch",
                               note=f"RC switch {cls.name}: {why} -> LOITER where the boat is")
    return ModeRequest(number, "RC switch")


# --------------------------------------------------------------------------- legacy names
US_PER_COUNT = 0.625          # SBUS: 1600 counts span 1000 us (``hal.sbus.counts_to_us``)


# name -> (the RCn_ suffix it maps to, lowest, highest) of what earlier versions saved
LEGACY_RANGES: dict[str, tuple[str, float, float]] = {
    "RC_MIN": ("MIN", 0.0, 2047.0), "RC_TRIM": ("TRIM", 0.0, 2047.0),
    "RC_MAX": ("MAX", 0.0, 2047.0), "RC_DZ": ("DZ", 0.0, 0.5),
    "RCMAP_STEER": ("", 1.0, float(RC_CHANNELS)),
    **{f"RC{ch}_{suffix}": (suffix, 0.0, float(max(PULSE_MAX_US, 2047)))
       for ch in range(1, RC_CHANNELS + 1) for suffix in ("MIN", "TRIM", "MAX", "DZ")}}


class LegacyRcMigration:
    """What earlier versions saved, loaded as today's parameters:

    * the single RC calibration (RC_MIN, RC_TRIM, RC_MAX in SBUS counts, RC_DZ a fraction of
      half travel) goes to every channel that a file does not set itself;
    * RCMAP_STEER became RCMAP_ROLL (Rover's name for the steering channel);
    * RCn_MIN / RCn_TRIM / RCn_MAX / RCn_DZ were SBUS counts and are microseconds now: a
      channel any of whose MIN / TRIM / MAX is below 800 (no pulse is: ArduPilot's lower bound)
      was saved in counts, and its four values are converted (DZ: x 0.625 us a count).  A file
      that gives a channel's counts without its low end (only MAX ...) cannot be told apart from
      microseconds and is read as microseconds."""

    names = frozenset(LEGACY_RANGES)
    _SINGLE = ("RC_MIN", "RC_TRIM", "RC_MAX")

    def check(self, name: str, value: float) -> float:
        _, lo, hi = LEGACY_RANGES[name]
        if not (math.isfinite(value) and lo <= value <= hi):
            raise ParameterError(f"parameter {name}: {value:g} outside {lo:g}..{hi:g}")
        return value

    def apply(self, values: dict[str, float],
              defaults: Mapping[str, float]) -> tuple[dict[str, float], list[str]]:
        out = {name: value for name, value in values.items()
               if name not in self.names or name.startswith("RC") and name[2].isdigit()}
        notes = []
        counted = [ch for ch in range(1, RC_CHANNELS + 1)
                   if any(values.get(f"RC{ch}_{s}", PULSE_MIN_US) < PULSE_MIN_US for s in ("MIN", "TRIM", "MAX"))]
        for ch in counted:
            for suffix in ("MIN", "TRIM", "MAX", "DZ"):
                name = f"RC{ch}_{suffix}"
                if name in out:
                    out[name] = float(round(out[name] * US_PER_COUNT) if suffix == "DZ"
                                      else counts_to_us(int(round(out[name]))))
        if counted:
            notes.append(f"RC{','.join(map(str, counted))}_MIN/TRIM/MAX/DZ: SBUS counts -> microseconds")
        if "RCMAP_STEER" in values:
            out.setdefault("RCMAP_ROLL", float(round(self.check("RCMAP_STEER", values["RCMAP_STEER"]))))
            notes.append(f"RCMAP_STEER {values['RCMAP_STEER']:g} -> RCMAP_ROLL")
        for old in self._SINGLE:
            if old in values:
                suffix = LEGACY_RANGES[old][0]
                pulse = float(counts_to_us(int(round(self.check(old, values[old])))))
                for ch in range(1, RC_CHANNELS + 1):
                    out.setdefault(f"RC{ch}_{suffix}", pulse)
                notes.append(f"{old} {values[old]:g} (SBUS counts) -> RC1..{RC_CHANNELS}_{suffix} "
                             f"{pulse:g} us")
        if "RC_DZ" in values:
            fraction = self.check("RC_DZ", values["RC_DZ"])
            for ch in range(1, RC_CHANNELS + 1):
                half = (out.get(f"RC{ch}_MAX", defaults[f"RC{ch}_MAX"])
                        - out.get(f"RC{ch}_TRIM", defaults[f"RC{ch}_TRIM"]))
                out.setdefault(f"RC{ch}_DZ", float(max(0, round(fraction * half))))
            notes.append(f"RC_DZ {fraction:g} (fraction of half travel) -> RC1..{RC_CHANNELS}_DZ (us)")
        return out, notes
