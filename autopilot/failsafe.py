"""Failsafe conditions and their actions (anchor: ArduPilot Rover).

Conditions checked every tick from the times of the last good inputs:

=========  ==================================================  ===========================
name       condition                                            action
=========  ==================================================  ===========================
rc         no valid RC frame for FS_RC_TIMEOUT (0.5 s) or the   FS_ACTION (HOLD) once it has
           receiver's failsafe flag; FS_THR_ENABLE, once RC     lasted FS_TIMEOUT (1.5 s)
           was seen (or ARMING_RC_REQ)
gcs        no GCS heartbeat for FS_GCS_TIMEOUT (5 s), once one  FS_ACTION once it has lasted
           was seen; FS_GCS_ENABLE (off by default)             FS_TIMEOUT
ekf        EKF unhealthy (FS_EKF_ENABLE)                        HOLD at once
imu        no IMU sample for FS_IMU_TIMEOUT (0.2 s)             HOLD at once
compass    no compass heading for FS_CMP_TIMEOUT (1 s)          HOLD at once
gps        no GPS fix for FS_GPS_TIMEOUT (0.75 s)              none (EKF dead-reckons; health)
loop       no tick for FS_LOOP_TIMEOUT (0.5 s): loop stalled    motors off this tick, HOLD
nan        a NaN/inf in the estimate or the controller output   idle output this tick, HOLD
task       a loop task raised                                   HOLD
motors     a motor-output write failed (Maestro unplugged)      HOLD
ahrs       no IMU sample with a valid attitude for              none (the EKF takes the boat
           FS_IMU_TIMEOUT (the MTi's filter not valid)          as level; health)
=========  ==================================================  ===========================

Only valid samples (``valid`` of the HAL values) count as "good inputs": a sensor that
sends only NaN or impossible values goes stale like one that sends nothing.

Actions apply only while armed and outside HOLD (in HOLD the motors already idle).
Recovery (as in Rover): when a condition clears, the failsafe clears and is logged, but
the vehicle stays in HOLD until the operator selects a mode again (RC switch moved, or a
mode command).  FS_ACTION 5 disarms.

A mode that needs a sensor or the motor output is refused while that failsafe is active
(``mode_blockers``): the navigated modes need the IMU, the compass and the jets, and the
safety pilot (RC) and ground station (GCS) when those failsafes are enabled; TEST (open
loop, full throttle) needs RC, GCS and the jets; MANUAL the jets.  RTL, the way home, is
not refused for RC or GCS loss.
"""
from __future__ import annotations

from dataclasses import dataclass

from autopilot.params import FS_ACTION_DISARM, FS_ACTION_HOLD, FS_ACTION_NONE, ParamRegistry
from autopilot.status import Mode

HOLD, DISARM, NONE = "HOLD", "DISARM", "none"
NAMES = ("rc", "gcs", "ekf", "imu", "compass", "gps", "loop", "nan", "task", "motors", "ahrs")
HEALTH_ONLY = ("gps", "ahrs")        # reported as "health" events: no action of their own
FAULT_HOLD_S = 1.0    # a one-off fault (stall, NaN, task error) stays reported this long
_NAVIGATION = ("imu", "compass", "motors")
MODE_NEEDS: dict[Mode, tuple[str, ...]] = {
    Mode.MANUAL: ("motors",),
    Mode.TEST: ("rc", "gcs", "motors"),
    Mode.AUTO: _NAVIGATION + ("rc", "gcs"),
    Mode.GUIDED: _NAVIGATION + ("rc", "gcs"),
    Mode.LOITER: _NAVIGATION + ("rc", "gcs"),
    Mode.RTL: _NAVIGATION,
}


def mode_blockers(mode: Mode, active: dict[str, bool]) -> tuple[str, ...]:
    """The active failsafes that refuse ``mode`` (empty: the mode may be entered)."""
    return tuple(name for name in MODE_NEEDS.get(mode, ()) if active[name])
_ACTION_OF_FS = {FS_ACTION_NONE: NONE, FS_ACTION_HOLD: HOLD, FS_ACTION_DISARM: DISARM}


@dataclass(frozen=True, slots=True)
class Transition:
    """A failsafe became active (``active=True``) or cleared; ``action`` is what to do now."""

    name: str
    active: bool
    action: str       # HOLD | DISARM | none
    detail: str


class FailsafeMonitor:
    """Tracks the time of the last good input of every kind and reports transitions."""

    def __init__(self, params: ParamRegistry, t0_s: float = 0.0) -> None:
        self.params = params
        self.t0_s = t0_s
        self.last_rc_s: float | None = None
        self.rc_flag = False
        self.last_gcs_s: float | None = None
        self.last_imu_s = t0_s
        self.last_compass_s = t0_s
        self.last_gps_s = t0_s
        self.last_attitude_s = t0_s
        self.ekf_healthy = True
        self.active: dict[str, bool] = dict.fromkeys(NAMES, False)
        self.counts: dict[str, int] = dict.fromkeys(NAMES, 0)
        self._faults: dict[str, tuple[float, str]] = {}   # name -> (last time, detail)
        self._rc_flag_since: float | None = None
        self._active_names: tuple[str, ...] = ()
        self._state: tuple[bool, ...] = (False,) * len(NAMES)
        self._bits = 0

    # ----------------------------------------------------------------- inputs
    def rc_frame(self, t_s: float, valid: bool, failsafe_flag: bool) -> None:
        if failsafe_flag and not self.rc_flag:
            self._rc_flag_since = t_s
        self.rc_flag = failsafe_flag
        if valid and not failsafe_flag:
            self.last_rc_s = t_s

    def gcs_heartbeat(self, t_s: float) -> None:
        self.last_gcs_s = t_s

    def fault(self, t_s: float, name: str, detail: str) -> None:
        """A fault found by the core (loop stall, NaN, task error, motor write); active for
        FAULT_HOLD_S after its last report."""
        self._faults[name] = (t_s, detail)

    def rc_present(self, now: float) -> bool:
        return self._rc_lost_since(now) is None and self.last_rc_s is not None

    def active_names(self) -> tuple[str, ...]:
        return self._active_names

    @property
    def bits(self) -> int:
        """Active failsafes as a bit mask, bit i = NAMES[i] (for the control log)."""
        return self._bits

    # ----------------------------------------------------------------- evaluation
    def _rc_lost_since(self, now: float) -> float | None:
        """When the RC was lost (the moment it started), or None while it is present."""
        if self.rc_flag:
            return self._rc_flag_since
        if self.last_rc_s is None:
            return self.t0_s if self.params.view["ARMING_RC_REQ"] != 0.0 else None
        lost_at = self.last_rc_s + self.params.view["FS_RC_TIMEOUT"]
        return lost_at if now > lost_at else None

    def _gcs_lost_since(self, now: float) -> float | None:
        view = self.params.view
        if view["FS_GCS_ENABLE"] == 0.0 or self.last_gcs_s is None:
            return None
        lost_at = self.last_gcs_s + view["FS_GCS_TIMEOUT"]
        return lost_at if now > lost_at else None

    def update(self, now: float) -> list[Transition]:
        """Evaluate every condition at ``now``; returns the transitions (usually none)."""
        get = self.params.view.__getitem__
        rc_since = self._rc_lost_since(now) if get("FS_THR_ENABLE") else None
        gcs_since = self._gcs_lost_since(now)
        delay_s = get("FS_TIMEOUT")
        faults = self._faults
        state = (
            rc_since is not None and now - rc_since >= delay_s,
            gcs_since is not None and now - gcs_since >= delay_s,
            not self.ekf_healthy,
            now - self.last_imu_s > get("FS_IMU_TIMEOUT"),
            now - self.last_compass_s > get("FS_CMP_TIMEOUT"),
            now - self.last_gps_s > get("FS_GPS_TIMEOUT"),
            "loop" in faults and now - faults["loop"][0] < FAULT_HOLD_S,
            "nan" in faults and now - faults["nan"][0] < FAULT_HOLD_S,
            "task" in faults and now - faults["task"][0] < FAULT_HOLD_S,
            "motors" in faults and now - faults["motors"][0] < FAULT_HOLD_S,
            now - self.last_attitude_s > get("FS_IMU_TIMEOUT"),
        )
        if state == self._state:      # the usual case: nothing changed
            return []
        return self._transitions(state)

    def _transitions(self, state: tuple[bool, ...]) -> list[Transition]:
        p = self.params
        fs_action = _ACTION_OF_FS[p.get_int("FS_ACTION")]
        sensor_action = HOLD if p.get_bool("FS_EKF_ENABLE") else NONE
        actions = {"rc": fs_action, "gcs": fs_action, "ekf": sensor_action, "imu": sensor_action,
                   "compass": sensor_action, "gps": NONE, "loop": HOLD, "nan": HOLD, "task": HOLD,
                   "motors": HOLD, "ahrs": NONE}
        details = {"rc": "receiver failsafe" if self.rc_flag else "no valid RC frame",
                   "gcs": "no GCS heartbeat", "ekf": "EKF unhealthy", "imu": "IMU stale",
                   "compass": "compass stale", "gps": "GPS stale, dead reckoning",
                   "ahrs": "no valid IMU attitude (MTi filter not valid), level assumed",
                   **{name: detail for name, (_, detail) in self._faults.items()}}
        transitions = []
        for name, is_active, was_active in zip(NAMES, state, self._state):
            if is_active == was_active:
                continue
            self.active[name] = is_active
            if is_active:
                self.counts[name] += 1
                transitions.append(Transition(name, True, actions[name], details[name]))
            else:
                transitions.append(Transition(name, False, NONE, "cleared"))
        self._state = state
        self._active_names = tuple(name for name in NAMES if self.active[name])
        self._bits = sum(1 << i for i, name in enumerate(NAMES) if self.active[name])
        return transitions
