"""``usv-gcs``: a small operator ground station on pymavlink.

Connection (``--connect``, default ``udpin:0.0.0.0:14550``, where ``usv-sitl`` sends):
any endpoint of ``ground.transport`` (``udpin:HOST:PORT``, ``udpout:HOST:PORT``,
``serial:/dev/ttyUSB0:57600``).  ``--signing-key FILE`` signs with the vehicle's key.

Commands (``--cmd "mode AUTO; speed 1.0; heading 150"`` runs them and exits; without
``--cmd`` they are read line by line from the console):

    status                       one status line (mode, armed, speed, heading, setpoints,
                                 failsafes, link quality)
    watch [S]                    status lines every second for S seconds (default 10)
    arm [force] | disarm [force]
    mode MANUAL|HOLD|LOITER|AUTO|RTL|GUIDED|TEST
    test accel|coast|zigzag|turn [THROTTLE] [DURATION_S] [port]
                                 an identification manoeuvre (usv-sysid): sets its TEST_*
                                 parameters, streams what the fit needs at 10 Hz, selects TEST
                                 confirming its risk (open loop, up to full throttle; "mode
                                 TEST" alone is refused)
    speed M_S                    speed setpoint (DO_CHANGE_SPEED)
    heading DEG                  heading setpoint, true (CONDITION_YAW, absolute)
    mission load FILE            upload the mission of FILE (QGC WPL 110 .waypoints or a
                                 QGroundControl .plan); waits for the vehicle's verdict
    mission start [N]            fly the mission (MISSION_START; from item N)
    mission status               current item, total, state, last item reached
    mission wait S               wait up to S seconds for the mission to complete, then print
                                 its status (fails when it has not completed by then)
    mission current N            continue the mission at item N (DO_SET_MISSION_CURRENT)
    mission download [FILE]      print the vehicle's mission, or save it (.plan or WPL)
    mission clear
    fence load FILE              upload the fence of FILE (.plan geoFence, QGC WPL 110 fence
                                 items, or MAVProxy's LAT LON point list)
    fence enable | fence disable (DO_FENCE_ENABLE)
    fence download [FILE] | fence clear
    rally load FILE | rally download [FILE] | rally clear
    rtl | loiter                 mode RTL / LOITER
    goto LAT LON [SPEED]         GUIDED: go there (at SPEED m/s) and loiter (DO_REPOSITION)
    home here | home LAT LON     move home, RTL's target (DO_SET_HOME)
    param get NAME | param set NAME VALUE | param show [PREFIX]
    param save FILE | param load FILE      (.parm, as MAVProxy: "NAME VALUE" lines)
    calibrate accel              the simple accelerometer calibration (as QGroundControl's
                                 "Calibrate Accelerometer", simple): the boat disarmed, afloat,
                                 level and still for a few seconds; prints the vehicle's
                                 progress and the offsets it stored (INS_ACCOFFS_X/Y/Z)
    rc calibrate [S]             RC calibration: move every stick and switch to both ends
                                 within S seconds (default 20), then centre the sticks
                                 (throttle where it rests); sets RCn_MIN/TRIM/MAX of the
                                 channels that moved (the vehicle persists them)
    drive                        keyboard manual drive (MANUAL_CONTROL at 10 Hz):
                                 w/s throttle +/-, a/d steering -/+, space centre, q quit
    wait S                       keep the link alive for S seconds
Exit status: 0 when every command succeeded, 1 otherwise, 2 for bad usage / no vehicle.
"""
from __future__ import annotations

import argparse
import math
import select
import shlex
import sys
import time
from pathlib import Path

from autopilot.accel_offsets import OFFSET_NAMES
from autopilot.modes.test import test_settings
from autopilot.navigation import items as nav
from autopilot.params import parse_parm_value

from . import item_check, mission_file, modes, signing, telemetry
from .commands import CONFIRM_MAGIC, SIMPLE_ACCEL_CAL
from .dialect import GCS_COMPONENT_ID, GCS_SYSTEM_ID, STATUSTEXT_LEN, mavlink2 as mav
from .mission import item_float_message, item_from_message, item_int_message, result_name
from .transport import Channel, parse_endpoint

DEFAULT_CONNECT = "udpin:0.0.0.0:14550"
COMMAND_TRIES = 3
COMMAND_TIMEOUT_S = 1.0
PARAM_TIMEOUT_S = 2.0
MISSION_TIMEOUT_S = 3.0        # no request or ack for this long: the count is sent again
REASON_WAIT_S = 0.3            # after a refusal, time for the vehicle's STATUSTEXT reason
MODE_SEEN_WAIT_S = 2.5         # after an accepted mode change: its HEARTBEAT (1 Hz) to show it
MISSION_TYPES = {"mission": nav.MISSION_TYPE_MISSION, "fence": nav.MISSION_TYPE_FENCE,
                 "rally": nav.MISSION_TYPE_RALLY}
DRIVE_RATE_HZ = 10.0
DRIVE_STEP = 0.1
# `test`: what usv-sysid reads from a .tlog, message -> rate, Hz.  The jet commands at the loop's
# 50 Hz: the fit times each command step from them (at 10 Hz, +-0.05 s, a 0.2 s motor lag came
# out 0.12-0.13 s; at 50 Hz 0.17-0.18 s); the states at 10 Hz (all of them at 50 Hz moved the
# bollard thrust by under 0.1 point).  About 3.6 kB/s: a 57600-baud radio carries it, a tlog_dir on the
# vehicle records it without the radio.
IDENTIFICATION_STREAMS = {mav.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: 10.0, mav.MAVLINK_MSG_ID_ATTITUDE: 10.0,
                          mav.MAVLINK_MSG_ID_SERVO_OUTPUT_RAW: 50.0, mav.MAVLINK_MSG_ID_VFR_HUD: 10.0}
RC_CALIBRATE_S = 20.0
RC_CALIBRATE_HZ = 10.0
RC_MIN_TRAVEL = 125      # us a channel must move to be calibrated (full travel ~1000)
RC_NO_VALUE = 65535      # RC_CHANNELS: channel not sent
ACCEL_CAL_TIMEOUT_S = 30.0   # for the final COMMAND_ACK of an accelerometer calibration under way


class GcsError(Exception):
    """A command the vehicle refused or did not answer; the message says which."""


class GroundStation:
    """Link to one vehicle: tracks its state and sends commands with retries."""

    def __init__(self, connect: str, key: bytes | None = None, out=None):
        self.channel = Channel(parse_endpoint(connect), GCS_SYSTEM_ID, GCS_COMPONENT_ID)
        if key is not None:
            signing.enable(self.channel.mav, key, 0, time.time())
        self.out = sys.stdout if out is None else out      # the stdout of the call, not of the import
        self.target = (1, 1)
        self.last: dict[str, object] = {}          # newest message of each type
        self.values: dict[str, float] = {}         # NAMED_VALUE_FLOAT
        self.params: dict[str, float] = {}
        self.param_count = 0
        self.lost_packets = 0
        self.packets = 0
        self._seq: int | None = None
        self.reached: int | None = None             # last MISSION_ITEM_REACHED.seq
        self.batteries: dict[int, object] = {}      # BATTERY_STATUS by id (bank)
        self._next_heartbeat_s = 0.0
        self._chunks: dict[int, list[str]] = {}    # STATUSTEXT id -> texts so far

    # ------------------------------------------------------------------ link
    def pump(self, duration_s: float = 0.0) -> list:
        """Receive for ``duration_s`` (at least one read); our heartbeat at 1 Hz."""
        got = []
        deadline = time.monotonic() + duration_s
        while True:
            now = time.monotonic()
            if now >= self._next_heartbeat_s:
                self._next_heartbeat_s = now + 1.0
                self.channel.send(mav.MAVLink_heartbeat_message(
                    mav.MAV_TYPE_GCS, mav.MAV_AUTOPILOT_INVALID, 0, 0, mav.MAV_STATE_ACTIVE, 3))
            for msg in self.channel.receive():
                self._track(msg)
                got.append(msg)
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                return got
            sock = getattr(self.channel.transport, "_sock", None)
            if sock is not None:
                select.select([sock], [], [], min(remaining, 0.05))
            else:
                time.sleep(min(remaining, 0.01))

    def _track(self, msg) -> None:
        kind = msg.get_type()
        if kind == "HEARTBEAT" and msg.type == mav.MAV_TYPE_GCS:
            return
        if msg.get_srcComponent() == self.target[1] and msg.get_srcSystem() == self.target[0]:
            seq = msg.get_seq()
            if self._seq is not None:
                self.lost_packets += (seq - self._seq - 1) % 256
            self._seq = seq
            self.packets += 1
        if kind == "HEARTBEAT":
            self.target = (msg.get_srcSystem(), msg.get_srcComponent())
        elif kind == "NAMED_VALUE_FLOAT":
            self.values[msg.name] = msg.value
        elif kind == "PARAM_VALUE":
            self.params[msg.param_id] = msg.param_value
            self.param_count = msg.param_count
        elif kind == "STATUSTEXT":
            self._statustext(msg)
        elif kind == "MISSION_ITEM_REACHED":
            self.reached = msg.seq
        elif kind == "BATTERY_STATUS":
            self.batteries[msg.id] = msg
        self.last[kind] = msg

    def _statustext(self, msg) -> None:
        """Print a STATUSTEXT; chunks of one id are joined up to the short last chunk."""
        if msg.id == 0:
            print(f"vehicle: {msg.text}", file=self.out, flush=True)
            return
        self._chunks.setdefault(msg.id, []).append(msg.text)
        if len(msg.text) < STATUSTEXT_LEN:
            print(f"vehicle: {''.join(self._chunks.pop(msg.id))}", file=self.out, flush=True)

    def wait_for(self, kind: str, pred=lambda m: True, timeout_s: float = 2.0):
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            for msg in self.pump(0.05):
                if msg.get_type() == kind and pred(msg):
                    return msg
        return None

    def wait_vehicle(self, timeout_s: float) -> bool:
        return self.wait_for("HEARTBEAT", lambda m: m.type != mav.MAV_TYPE_GCS, timeout_s) \
            is not None

    def close(self) -> None:
        self.channel.close()

    # ------------------------------------------------------------------ commands
    def command(self, command: int, *params: float) -> None:
        """COMMAND_LONG with retries; GcsError unless ACCEPTED."""
        p = list(params) + [0.0] * (7 - len(params))
        self._send_command(command, lambda confirmation: mav.MAVLink_command_long_message(
            *self.target, command, confirmation, *p))

    def command_int(self, command: int, lat_deg: float, lon_deg: float, *params: float) -> None:
        """COMMAND_INT with a position (degrees * 1e7, MAV_FRAME_GLOBAL) and retries."""
        p = list(params) + [0.0] * (4 - len(params))
        x, y = (item_check.coordinate_int(mav.MAV_FRAME_GLOBAL, v)
                for v in (lat_deg, lon_deg))
        if x is None or y is None:
            raise ValueError(f"position {lat_deg} {lon_deg}: not a latitude and longitude")
        self._send_command(command, lambda confirmation: mav.MAVLink_command_int_message(
            *self.target, mav.MAV_FRAME_GLOBAL, command, confirmation, 0, *p, x, y, 0.0))

    def _send_command(self, command: int, build) -> None:
        for confirmation in range(COMMAND_TRIES):
            self.channel.send(build(confirmation))
            ack = self.wait_for("COMMAND_ACK", lambda m: m.command == command, COMMAND_TIMEOUT_S)
            if ack is None:
                continue
            if ack.result != mav.MAV_RESULT_ACCEPTED:
                result = mav.enums["MAV_RESULT"][ack.result].name.removeprefix("MAV_RESULT_")
                self.pump(REASON_WAIT_S)            # the vehicle's reason follows its ACK
                raise GcsError(f"{mav.enums['MAV_CMD'][command].name}: {result}")
            return
        raise GcsError(f"{mav.enums['MAV_CMD'][command].name}: no answer")

    def arm(self, arm: bool, force: bool = False) -> None:
        self.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1.0 if arm else 0.0,
                     21196.0 if force else 0.0)

    def set_mode(self, name: str, confirm: bool = False) -> None:
        """DO_SET_MODE; ``confirm`` accepts the mode's risk (``mode TEST`` alone is refused: the
        ``test`` command confirms it, having set the manoeuvre)."""
        mode = modes.mode_from_name(name)
        self.command(mav.MAV_CMD_DO_SET_MODE, mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, int(mode),
                     CONFIRM_MAGIC if confirm else 0.0)
        self.await_mode(int(mode))

    def await_mode(self, mode: int) -> None:
        """After an accepted mode change, wait for the HEARTBEAT that shows it, so that the
        next ``status`` says the mode the vehicle is in (the ACK comes before that HEARTBEAT)."""
        hb = self.last.get("HEARTBEAT")
        if hb is None or hb.custom_mode != mode:
            self.wait_for("HEARTBEAT", lambda m: m.type != mav.MAV_TYPE_GCS and m.custom_mode == mode,
                          MODE_SEEN_WAIT_S)

    def set_speed(self, speed_m_s: float) -> None:
        self.command(mav.MAV_CMD_DO_CHANGE_SPEED, 1.0, speed_m_s, -1.0)

    def set_heading(self, heading_deg: float) -> None:
        self.command(mav.MAV_CMD_CONDITION_YAW, heading_deg % 360.0, 0.0, 0.0, 0.0)

    def goto(self, lat_deg: float, lon_deg: float, speed_m_s: float | None = None) -> None:
        self.command_int(mav.MAV_CMD_DO_REPOSITION, lat_deg, lon_deg,
                         -1.0 if speed_m_s is None else speed_m_s,
                         mav.MAV_DO_REPOSITION_FLAGS_CHANGE_MODE, 0.0, math.nan)
        self.await_mode(int(modes.mode_from_name("GUIDED")))

    def test(self, name: str, throttle: float | None = None, duration_s: float | None = None,
             turn_dir: int = 1) -> None:
        """An identification manoeuvre: its TEST_* parameters, the streams, then mode TEST."""
        values = {**test_settings(name), "TEST_TURN_DIR": turn_dir}
        if throttle is not None:
            values["TEST_THR"] = throttle
        if duration_s is not None:
            values["TEST_DURATION"] = duration_s
        for param, value in values.items():
            self.param_set(param, value)
        for msg_id, rate_hz in IDENTIFICATION_STREAMS.items():
            self.command(mav.MAV_CMD_SET_MESSAGE_INTERVAL, msg_id, 1e6 / rate_hz)
        self.set_mode("TEST", confirm=True)

    def manual(self, throttle: float, steering: float) -> None:
        """MANUAL_CONTROL with ArduPilot Rover's axes: y steering, z throttle."""
        self.channel.send(mav.MAVLink_manual_control_message(
            self.target[0], 0, int(steering * 1000), int(throttle * 1000), 0, 0))

    # ------------------------------------------------------------------ parameters
    def param_get(self, name: str) -> float:
        self.channel.send(mav.MAVLink_param_request_read_message(*self.target, name.encode(), -1))
        reply = self.wait_for("PARAM_VALUE", lambda m: m.param_id == name, PARAM_TIMEOUT_S)
        if reply is None:
            raise GcsError(f"param {name}: no answer (unknown parameter?)")
        return reply.param_value

    def param_set(self, name: str, value: float) -> float:
        """Set and return the value the vehicle reports (GcsError if it kept the old one)."""
        self.channel.send(mav.MAVLink_param_set_message(
            *self.target, name.encode(), value, mav.MAV_PARAM_TYPE_REAL32))
        reply = self.wait_for("PARAM_VALUE", lambda m: m.param_id == name, PARAM_TIMEOUT_S)
        if reply is None:
            raise GcsError(f"param {name}: no answer (unknown parameter?)")
        if not math.isclose(reply.param_value, value, rel_tol=1e-6, abs_tol=1e-6):
            raise GcsError(f"param {name}: refused, still {reply.param_value:g}")
        return reply.param_value

    def param_fetch(self) -> dict[str, float]:
        """Every parameter (the list request, then single reads of any missing)."""
        self.params.clear()
        self.param_count = 0
        self.channel.send(mav.MAVLink_param_request_list_message(*self.target))
        deadline = time.monotonic() + 2 * PARAM_TIMEOUT_S
        while time.monotonic() < deadline and (not self.param_count
                                               or len(self.params) < self.param_count):
            self.pump(0.05)
        if not self.param_count:
            raise GcsError("param fetch: no answer")
        for index in range(self.param_count):
            if len(self.params) >= self.param_count:
                break
            self.channel.send(mav.MAVLink_param_request_read_message(*self.target, b"", index))
            self.pump(0.1)
        if len(self.params) < self.param_count:
            raise GcsError(f"param fetch: {len(self.params)} of {self.param_count} received")
        return dict(self.params)

    def param_save(self, path: str) -> int:
        values = self.param_fetch()
        lines = [f"{name:<16} {value:.7g}\n" for name, value in sorted(values.items())]
        Path(path).write_text("".join(lines))
        return len(lines)

    def param_load(self, path: str) -> int:
        count = 0
        for number, line in enumerate(Path(path).read_text().splitlines(), 1):
            text = line.split("#", 1)[0].replace(",", " ").split()
            if not text:
                continue
            if len(text) != 2:
                raise GcsError(f"{path}:{number}: expected NAME VALUE")
            self.param_set(text[0], parse_parm_value(text[1]))
            count += 1
        return count

    # ------------------------------------------------------------------ missions
    def _for_us(self, msg) -> bool:
        return (msg.target_system, msg.target_component) == (GCS_SYSTEM_ID, GCS_COMPONENT_ID)

    def upload(self, items, mission_type: int) -> None:
        """The mission protocol's upload; GcsError unless the vehicle ACCEPTED the list."""
        name = item_check.TYPE_NAMES[mission_type]
        last = mav.MAVLink_mission_count_message(*self.target, len(items), mission_type)
        self.channel.send(last)
        tries, last_s = 1, time.monotonic()
        while True:
            if time.monotonic() - last_s > MISSION_TIMEOUT_S:   # lost: the count or an item
                if tries >= COMMAND_TRIES:                      # again (a repeated last item
                    raise GcsError(f"{name} upload: no answer from the vehicle")  # gets the ACK)
                self.channel.send(last)
                tries, last_s = tries + 1, time.monotonic()
            for msg in self.pump(0.05):
                kind = msg.get_type()
                if getattr(msg, "mission_type", None) != mission_type or not self._for_us(msg):
                    continue
                if kind in ("MISSION_REQUEST_INT", "MISSION_REQUEST") and msg.seq < len(items):
                    build = item_int_message if kind == "MISSION_REQUEST_INT" else \
                        item_float_message
                    last = build(items[msg.seq], self.target)
                    self.channel.send(last)
                    tries, last_s = 1, time.monotonic()
                elif kind == "MISSION_ACK":
                    if msg.type != mav.MAV_MISSION_ACCEPTED:
                        self.pump(REASON_WAIT_S)        # the vehicle's reason follows its ACK
                        raise GcsError(f"{name} upload refused: {result_name(msg.type)}")
                    return

    def download(self, mission_type: int) -> tuple:
        """The vehicle's list of ``mission_type`` (MissionItem tuple)."""
        name = item_check.TYPE_NAMES[mission_type]
        count = self._request(
            mav.MAVLink_mission_request_list_message(*self.target, mission_type), "MISSION_COUNT",
            lambda m: m.mission_type == mission_type and self._for_us(m), name)
        items = []
        for seq in range(count.count):
            reply = self._request(
                mav.MAVLink_mission_request_int_message(*self.target, seq, mission_type),
                "MISSION_ITEM_INT",
                lambda m: m.seq == seq and m.mission_type == mission_type and self._for_us(m),
                f"{name} item {seq}")
            items.append(item_from_message(reply)[0])
        self.channel.send(mav.MAVLink_mission_ack_message(
            *self.target, mav.MAV_MISSION_ACCEPTED, mission_type))
        return tuple(items)

    def _request(self, msg, kind: str, pred, what: str):
        for _ in range(COMMAND_TRIES):
            self.channel.send(msg)
            reply = self.wait_for(kind, pred, COMMAND_TIMEOUT_S)
            if reply is not None:
                return reply
        raise GcsError(f"{what}: no answer from the vehicle")

    def clear(self, mission_type: int) -> None:
        name = item_check.TYPE_NAMES[mission_type]
        ack = self._request(mav.MAVLink_mission_clear_all_message(*self.target, mission_type),
                            "MISSION_ACK", lambda m: m.mission_type == mission_type
                            and self._for_us(m), f"{name} clear")
        if ack.type != mav.MAV_MISSION_ACCEPTED:
            raise GcsError(f"{name} clear refused: {result_name(ack.type)}")

    def mission_status(self) -> str:
        current = self.wait_for("MISSION_CURRENT", timeout_s=2.0) or self.last.get(
            "MISSION_CURRENT")
        if current is None:
            return "mission: no MISSION_CURRENT from the vehicle"
        state = mav.enums["MISSION_STATE"].get(current.mission_state)
        state = state.name.removeprefix("MISSION_STATE_") if state is not None else "?"
        total = "none" if current.total == telemetry.UINT16_MAX else str(current.total)
        reached = "none" if self.reached is None else str(self.reached)
        return f"mission: item {current.seq} of {total}, {state}, last reached {reached}"

    def mission_wait(self, timeout_s: float) -> str:
        """Listen up to ``timeout_s`` for a MISSION_CURRENT in state COMPLETE (one session, so
        the last MISSION_ITEM_REACHED, sent once, is heard); the mission's status line then.
        GcsError when the mission has not completed by then."""
        if not (math.isfinite(timeout_s) and timeout_s > 0):
            raise ValueError(f"mission wait: {timeout_s!r} s must be positive")
        done = self.wait_for("MISSION_CURRENT",
                             lambda m: m.mission_state == mav.MISSION_STATE_COMPLETE, timeout_s)
        status = self.mission_status()
        if done is None:
            raise GcsError(f"mission wait: not complete after {timeout_s:g} s ({status})")
        return status

    # ------------------------------------------------------------------ RC calibration
    def rc_calibrate(self, duration_s: float = RC_CALIBRATE_S,
                     min_travel: int = RC_MIN_TRAVEL) -> dict[int, tuple[int, int, int]]:
        """Record every RC channel's extremes for ``duration_s`` while the operator moves the
        sticks and switches to both ends; the last values are the trims (sticks centred).
        Sets RCn_MIN, RCn_TRIM, RCn_MAX (us) of each channel that moved ``min_travel`` us or
        more (others are left alone: not connected or not moved) and returns them."""
        if not (math.isfinite(duration_s) and duration_s > 0):
            raise ValueError(f"rc calibrate: duration {duration_s!r} s must be positive")
        self.command(mav.MAV_CMD_SET_MESSAGE_INTERVAL, mav.MAVLINK_MSG_ID_RC_CHANNELS,
                     1e6 / RC_CALIBRATE_HZ)
        print(f"rc calibrate: move every stick and switch to both ends, then centre the sticks "
              f"(throttle where it rests); recording {duration_s:g} s", file=self.out, flush=True)
        lows: dict[int, int] = {}
        highs: dict[int, int] = {}
        last: dict[int, int] = {}
        deadline = time.monotonic() + duration_s
        try:
            while time.monotonic() < deadline:
                for msg in self.pump(min(0.05, max(0.0, deadline - time.monotonic()))):
                    if msg.get_type() != "RC_CHANNELS":
                        continue
                    for ch in range(1, min(msg.chancount, 18) + 1):
                        value = getattr(msg, f"chan{ch}_raw")
                        if value == RC_NO_VALUE:
                            continue
                        lows[ch], highs[ch] = min(lows.get(ch, value), value), max(highs.get(ch, value), value)
                        last[ch] = value
        finally:
            self.command(mav.MAV_CMD_SET_MESSAGE_INTERVAL, mav.MAVLINK_MSG_ID_RC_CHANNELS, 0.0)
        if not last:
            raise GcsError("rc calibrate: no RC_CHANNELS from the vehicle (is the receiver on?)")
        result = {ch: (lows[ch], min(max(last[ch], lows[ch]), highs[ch]), highs[ch])
                  for ch in sorted(last) if ch <= 16 and highs[ch] - lows[ch] >= min_travel}
        if not result:
            raise GcsError(f"rc calibrate: no channel moved {min_travel} us; nothing saved")
        for ch, (low, trim, high) in result.items():
            self._set_rc_range(ch, low, trim, high)
            print(f"RC{ch}: min {low} trim {trim} max {high}", file=self.out)
        skipped = sorted(ch for ch in last if ch <= 16 and ch not in result)
        print(f"rc calibrate: saved {len(result)} channels"
              + (f"; not moved: {', '.join(map(str, skipped))}" if skipped else ""),
              file=self.out, flush=True)
        return result

    def _set_rc_range(self, ch: int, low: int, trim: int, high: int) -> None:
        """RCn_MIN/TRIM/MAX in an order the vehicle accepts at every step (it refuses a MIN
        above the TRIM in force, ...): widen the range, set the trim, narrow it."""
        name = {s: f"RC{ch}_{s}" for s in ("MIN", "TRIM", "MAX")}
        old_low, old_high = self.param_get(name["MIN"]), self.param_get(name["MAX"])
        for suffix, value in (("MIN", min(low, old_low)), ("MAX", max(high, old_high)),
                              ("TRIM", trim), ("MIN", low), ("MAX", high)):
            self.param_set(name[suffix], float(value))

    # ------------------------------------------------------------------ accelerometer calibration
    def calibrate_accel(self, timeout_s: float = ACCEL_CAL_TIMEOUT_S) -> tuple[float, float, float]:
        """PREFLIGHT_CALIBRATION param5 = 4 (ArduPilot's simple accelerometer calibration): the
        vehicle answers IN_PROGRESS, says its progress (printed as it comes), then ACCEPTED or
        FAILED.  A copy sent again (no answer) is answered IN_PROGRESS while it runs.  Returns
        the offsets the vehicle stored; GcsError with the result otherwise."""
        command = mav.MAV_CMD_PREFLIGHT_CALIBRATION
        running = False
        for confirmation in range(COMMAND_TRIES):
            self.channel.send(mav.MAVLink_command_long_message(
                *self.target, command, confirmation, 0, 0, 0, 0, SIMPLE_ACCEL_CAL, 0, 0))
            ack = self.wait_for("COMMAND_ACK", lambda m: m.command == command, COMMAND_TIMEOUT_S)
            if ack is not None:
                running = ack.result == mav.MAV_RESULT_IN_PROGRESS
                break
        else:
            raise GcsError("PREFLIGHT_CALIBRATION: no answer")
        if running:
            ack = self.wait_for("COMMAND_ACK", lambda m: m.command == command
                                and m.result != mav.MAV_RESULT_IN_PROGRESS, timeout_s)
            if ack is None:
                raise GcsError(f"accelerometer calibration: no result within {timeout_s:g} s")
        if ack.result != mav.MAV_RESULT_ACCEPTED:
            self.pump(REASON_WAIT_S)                # the reason follows a refusal's ACK
            result = mav.enums["MAV_RESULT"][ack.result].name.removeprefix("MAV_RESULT_")
            raise GcsError(f"accelerometer calibration: {result}")
        x, y, z = (self.param_get(name) for name in OFFSET_NAMES)
        print(f"accelerometer calibrated: INS_ACCOFFS_X {x:.4f} INS_ACCOFFS_Y {y:.4f} "
              f"INS_ACCOFFS_Z {z:.4f} m/s/s (stored by the vehicle)", file=self.out, flush=True)
        return x, y, z

    # ------------------------------------------------------------------ display
    def status_line(self) -> str:
        hb, hud, sys_status = (self.last.get(k) for k in ("HEARTBEAT", "VFR_HUD", "SYS_STATUS"))
        if hb is None:
            return "no vehicle"
        armed = "ARMED" if hb.base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED else "disarmed"
        text = f"{modes.mode_name(hb.custom_mode):6} {armed:8}"
        if hud is not None:
            text += f" speed {hud.groundspeed:4.2f} m/s heading {hud.heading:3d} deg"
        sp_speed = self.values.get(telemetry.SETPOINT_SPEED)
        sp_heading = self.values.get(telemetry.SETPOINT_HEADING)
        if sp_speed is not None and sp_heading is not None:
            text += f" | setpoint {sp_speed:4.2f} m/s {sp_heading:5.1f} deg"
        current = self.last.get("MISSION_CURRENT")
        if current is not None and modes.flies_mission(hb.custom_mode):
            text += f" | item {current.seq}"
        fence = self.last.get("FENCE_STATUS")
        if fence is not None and fence.breach_status:
            text += " | FENCE BREACH"
        if hb.system_status == mav.MAV_STATE_CRITICAL:
            text += " | FAILSAFE"
        for bank, batt in sorted(self.batteries.items()):
            text += " | " + battery_text(bank, batt)
        if sys_status is not None:
            unhealthy = [name for bit, name in telemetry.SENSOR_BITS.items()
                         if not sys_status.onboard_control_sensors_health & bit]
            if unhealthy:
                text += " unhealthy: " + ",".join(sorted(set(unhealthy)))
        total = self.packets + self.lost_packets
        if total:
            text += f" | link {100.0 * self.packets / total:5.1f}%"
        return text

    def drive(self, stdin=sys.stdin) -> None:
        """Keyboard manual drive on a terminal (raw keys), MANUAL_CONTROL at 10 Hz."""
        import termios
        import tty
        fd = stdin.fileno()
        saved = termios.tcgetattr(fd)
        throttle = steering = 0.0
        print("drive: w/s throttle, a/d steering, space centre, q quit", file=self.out)
        try:
            tty.setcbreak(fd)
            while True:
                ready, _, _ = select.select([stdin], [], [], 1.0 / DRIVE_RATE_HZ)
                key = stdin.read(1) if ready else ""
                if key == "q":
                    break
                throttle += {"w": DRIVE_STEP, "s": -DRIVE_STEP}.get(key, 0.0)
                steering += {"d": DRIVE_STEP, "a": -DRIVE_STEP}.get(key, 0.0)
                if key == " ":
                    throttle = steering = 0.0
                throttle, steering = (max(-1.0, min(1.0, v)) for v in (throttle, steering))
                self.manual(throttle, steering)
                self.pump(0.0)
                print(f"\rthrottle {throttle:+.1f} steering {steering:+.1f} | "
                      f"{self.status_line()}   ", end="", file=self.out, flush=True)
        finally:
            termios.tcsetattr(fd, termios.TCSADRAIN, saved)
            self.manual(0.0, 0.0)
            print(file=self.out)


CHARGE_STATES = {mav.MAV_BATTERY_CHARGE_STATE_LOW: "LOW", mav.MAV_BATTERY_CHARGE_STATE_CRITICAL: "CRITICAL",
                 mav.MAV_BATTERY_CHARGE_STATE_UNHEALTHY: "UNHEALTHY"}


def battery_text(bank: int, msg) -> str:
    """One pack of the status line, ``batt B V.VV V I.I A N mAh P%`` and its charge state when
    not OK (what is not measured left out)."""
    text = f"batt {bank}"
    if msg.voltages[0] != telemetry.UINT16_MAX:
        text += f" {msg.voltages[0] / 1000.0:5.2f} V"
    if msg.current_battery >= 0:
        text += f" {msg.current_battery / 100.0:4.1f} A"
    if msg.current_consumed >= 0:
        text += f" {msg.current_consumed} mAh"
    if msg.battery_remaining >= 0:
        text += f" {msg.battery_remaining}%"
    state = CHARGE_STATES.get(msg.charge_state)
    return text + (f" {state}" if state else "")


def run_command(gcs: GroundStation, line: str) -> None:
    """Execute one command line; GcsError / ValueError say what went wrong."""
    words = shlex.split(line)
    if not words:
        return
    verb, args = words[0].lower(), words[1:]
    force = args == ["force"]
    if verb == "status":
        gcs.pump(0.2)
        print(gcs.status_line(), file=gcs.out, flush=True)
    elif verb == "watch":
        for _ in range(int(float(args[0])) if args else 10):
            gcs.pump(1.0)
            print(gcs.status_line(), file=gcs.out, flush=True)
    elif verb in ("arm", "disarm") and (not args or force):
        gcs.arm(verb == "arm", force)
    elif verb == "mode" and len(args) == 1:
        gcs.set_mode(args[0])
    elif verb == "speed" and len(args) == 1:
        gcs.set_speed(float(args[0]))
    elif verb == "heading" and len(args) == 1:
        gcs.set_heading(float(args[0]))
    elif verb == "test" and 1 <= len(args) <= 4:
        port = args[-1].lower() == "port"
        numbers = [float(a) for a in args[1:len(args) - port]]
        if len(numbers) > 2:
            raise ValueError(f"test {' '.join(args)!r}: test NAME [THROTTLE] [DURATION_S] [port]")
        gcs.test(args[0].lower(), *numbers, turn_dir=-1 if port else 1)
    elif verb == "wait" and len(args) == 1:
        gcs.pump(float(args[0]))
    elif verb == "drive" and not args:
        gcs.drive()
    elif verb == "param" and args:
        run_param(gcs, args)
    elif verb in MISSION_TYPES and args:
        run_mission(gcs, MISSION_TYPES[verb], args)
    elif verb in ("rtl", "loiter") and not args:
        gcs.set_mode(verb)
    elif verb == "goto" and len(args) in (2, 3):
        gcs.goto(*(float(a) for a in args))
    elif verb == "home" and args == ["here"]:
        gcs.command(mav.MAV_CMD_DO_SET_HOME, 1.0)
    elif verb == "home" and len(args) == 2:
        gcs.command_int(mav.MAV_CMD_DO_SET_HOME, float(args[0]), float(args[1]), 0.0)
    elif verb == "calibrate" and [a.lower() for a in args] in (["accel"], ["accelerometer"]):
        gcs.calibrate_accel()
    elif verb == "rc" and args[:1] == ["calibrate"] and len(args) <= 2:
        gcs.rc_calibrate(float(args[1]) if len(args) == 2 else RC_CALIBRATE_S)
    else:
        raise ValueError(f"unknown command {line.strip()!r} (see usv-gcs --help)")


def run_param(gcs: GroundStation, args: list[str]) -> None:
    action, rest = args[0], args[1:]
    if action == "get" and len(rest) == 1:
        print(f"{rest[0]} = {gcs.param_get(rest[0]):g}", file=gcs.out, flush=True)
    elif action == "set" and len(rest) == 2:
        print(f"{rest[0]} = {gcs.param_set(rest[0], float(rest[1])):g}", file=gcs.out, flush=True)
    elif action == "show" and len(rest) <= 1:
        for name, value in sorted(gcs.param_fetch().items()):
            if not rest or name.startswith(rest[0].upper()):
                print(f"{name:<16} {value:g}", file=gcs.out)
    elif action == "save" and len(rest) == 1:
        print(f"saved {gcs.param_save(rest[0])} parameters to {rest[0]}", file=gcs.out)
    elif action == "load" and len(rest) == 1:
        print(f"loaded {gcs.param_load(rest[0])} parameters from {rest[0]}", file=gcs.out)
    else:
        raise ValueError(f"param {' '.join(args)!r}: use get/set/show/save/load")


def run_mission(gcs: GroundStation, mission_type: int, args: list[str]) -> None:
    """mission|fence|rally load/download/clear, mission start/status/wait/current, fence enable."""
    name = item_check.TYPE_NAMES[mission_type]
    action, rest = args[0], args[1:]
    out = gcs.out
    if action == "load" and len(rest) == 1:
        items = mission_file.load(rest[0]).of_type(mission_type)
        if not items:
            raise GcsError(f"{rest[0]}: no {name} items in this file")
        gcs.upload(items, mission_type)
        print(f"{name}: {len(items)} items from {rest[0]} accepted", file=out, flush=True)
    elif action == "download" and len(rest) <= 1:
        items = gcs.download(mission_type)
        if rest:
            mission_file.save(rest[0], mission_file.MissionPlan(
                **{name: items}), mission_type)
            print(f"{name}: {len(items)} items saved to {rest[0]}", file=out, flush=True)
        else:
            print(f"{name}: {len(items)} items", file=out)
            for item in items:
                print("  " + describe(item), file=out)
            out.flush()
    elif action == "clear" and not rest:
        gcs.clear(mission_type)
        print(f"{name} cleared", file=out, flush=True)
    elif name == "mission" and action == "start" and len(rest) <= 1:
        gcs.command(mav.MAV_CMD_MISSION_START, float(rest[0]) if rest else 0.0, 0.0)
    elif name == "mission" and action == "status" and not rest:
        print(gcs.mission_status(), file=out, flush=True)
    elif name == "mission" and action == "wait" and len(rest) == 1:
        print(gcs.mission_wait(float(rest[0])), file=out, flush=True)
    elif name == "mission" and action == "current" and len(rest) == 1:
        gcs.command(mav.MAV_CMD_DO_SET_MISSION_CURRENT, float(int(rest[0])), 0.0)
    elif name == "fence" and action in ("enable", "disable") and not rest:
        gcs.command(mav.MAV_CMD_DO_FENCE_ENABLE, 1.0 if action == "enable" else 0.0)
    else:
        raise ValueError(f"{name} {' '.join(args)!r}: see usv-gcs --help")


def describe(item) -> str:
    """One line of a downloaded item: seq, command, frame, params and position."""
    params = " ".join(f"{v:g}" for v in (item.param1, item.param2, item.param3, item.param4))
    where = (f"{item.lat_deg:.7f} {item.lon_deg:.7f}" if item.frame in nav.GLOBAL_FRAMES
             else f"{item.x} {item.y}")
    return (f"{item.seq:3d} {item_check.command_name(item.command):<28} "
            f"{item_check.frame_name(item.frame):<20} {params} | {where} {item.z:g}")


def make_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="usv-gcs", description=__doc__.split("\n\n")[0],
        formatter_class=argparse.RawDescriptionHelpFormatter, epilog=__doc__.split("\n\n", 1)[1])
    parser.add_argument("--connect", default=DEFAULT_CONNECT, metavar="ENDPOINT",
                        help=f"MAVLink endpoint (default {DEFAULT_CONNECT})")
    parser.add_argument("--cmd", metavar="COMMANDS", help='commands separated by ";", then exit')
    parser.add_argument("--signing-key", metavar="FILE", help="sign with this key file")
    parser.add_argument("--timeout", type=float, default=10.0, metavar="S",
                        help="wait this long for the vehicle's heartbeat (default 10)")
    return parser


def main(argv: list[str] | None = None) -> int:
    args = make_parser().parse_args(argv)
    try:
        key = signing.load_key(args.signing_key) if args.signing_key else None
        gcs = GroundStation(args.connect, key)
    except ValueError as exc:          # ConfigError: bad endpoint or key file
        print(f"usv-gcs: {exc}", file=sys.stderr)
        return 2
    try:
        if not gcs.wait_vehicle(args.timeout):
            print(f"usv-gcs: no vehicle heartbeat on {args.connect} within {args.timeout:g} s",
                  file=sys.stderr)
            return 2
        lines = args.cmd.split(";") if args.cmd is not None else sys.stdin
        failed = False
        for line in lines:
            try:
                run_command(gcs, line)
            except (GcsError, ValueError, OSError) as exc:
                print(f"usv-gcs: {exc}", file=sys.stderr, flush=True)
                failed = True
        return 1 if failed else 0
    except KeyboardInterrupt:
        return 1
    finally:
        gcs.close()


if __name__ == "__main__":
    sys.exit(main())
