"""COMMAND_LONG / COMMAND_INT (and the legacy SET_MODE message) on the vehicle side.

Every copy of a command is acknowledged (a ground station retries until it sees an ack),
whether it succeeds or not: ACCEPTED, DENIED (with the reason as STATUSTEXT) or
UNSUPPORTED for commands not listed in ``CommandServer.HANDLERS``.  A NaN parameter means
"unused": where a value is required, NaN is DENIED; where it is optional, it is ignored.
"""
from __future__ import annotations

import math
from typing import NamedTuple

from autopilot.status import Mode

from . import modes
from .dialect import mavlink2 as mav

FORCE_MAGIC = 21196.0          # ARM_DISARM param2 that forces arming / disarming
VERSION = (0, 1, 0)
CAPABILITIES = (mav.MAV_PROTOCOL_CAPABILITY_MAVLINK2 | mav.MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT
                | mav.MAV_PROTOCOL_CAPABILITY_MISSION_INT | mav.MAV_PROTOCOL_CAPABILITY_MISSION_FLOAT
                | mav.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
                | mav.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED
                | mav.MAV_PROTOCOL_CAPABILITY_SET_ATTITUDE_TARGET)


class Outcome(NamedTuple):
    result: int            # MAV_RESULT
    reason: str = ""       # sent as STATUSTEXT when not empty


ACCEPTED = Outcome(mav.MAV_RESULT_ACCEPTED)


def autopilot_version():
    major, minor, patch = VERSION
    sw_version = (major << 24) | (minor << 16) | (patch << 8) | mav.FIRMWARE_VERSION_TYPE_DEV
    return mav.MAVLink_autopilot_version_message(
        CAPABILITIES, sw_version, 0, 0, 0, [0] * 8, [0] * 8, [0] * 8, 0, 0, 0, [0] * 18)


def _outcome(answer) -> Outcome:
    """An autopilot command's ``(accepted, reason)`` as a MAVLink result."""
    accepted, reason = answer
    return ACCEPTED if accepted else Outcome(mav.MAV_RESULT_DENIED, reason)


def command_name(command: int) -> str:
    entry = mav.enums["MAV_CMD"].get(command)
    return entry.name.removeprefix("MAV_CMD_") if entry is not None else f"command {command}"


def params_of(msg) -> tuple[float, ...]:
    """The seven parameters of COMMAND_LONG, or of COMMAND_INT (x, y as numbers)."""
    if msg.get_type() == "COMMAND_INT":
        return (msg.param1, msg.param2, msg.param3, msg.param4, float(msg.x), float(msg.y), msg.z)
    return (msg.param1, msg.param2, msg.param3, msg.param4, msg.param5, msg.param6, msg.param7)


class CommandServer:
    """Executes commands through the ``Autopilot`` command methods; ``link`` replies."""

    def __init__(self, link):
        self.link = link
        self.HANDLERS = {
            mav.MAV_CMD_COMPONENT_ARM_DISARM: self.arm_disarm,
            mav.MAV_CMD_DO_SET_MODE: self.do_set_mode,
            mav.MAV_CMD_DO_SET_STANDARD_MODE: self.do_set_standard_mode,
            mav.MAV_CMD_DO_CHANGE_SPEED: self.do_change_speed,
            mav.MAV_CMD_CONDITION_YAW: self.condition_yaw,
            mav.MAV_CMD_REQUEST_MESSAGE: self.request_message,
            mav.MAV_CMD_SET_MESSAGE_INTERVAL: self.set_message_interval,
            mav.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES: self.request_capabilities,
        }

    def handle(self, channel, msg) -> None:
        """Execute one COMMAND_LONG / COMMAND_INT and acknowledge it."""
        handler = self.HANDLERS.get(msg.command)
        if handler is None:
            outcome = Outcome(mav.MAV_RESULT_UNSUPPORTED)
        else:
            outcome = handler(channel, params_of(msg))
        self.ack(channel, msg, msg.command, outcome)

    def handle_set_mode(self, channel, msg) -> None:
        """The legacy SET_MODE message, acknowledged as ArduPilot does (command = 11)."""
        outcome = self._set_custom_mode(msg.base_mode, msg.custom_mode)
        self.ack(channel, msg, mav.MAVLINK_MSG_ID_SET_MODE, outcome)

    def ack(self, channel, msg, command: int, outcome: Outcome) -> None:
        if outcome.reason:
            self.link.notify(f"{command_name(command)}: {outcome.reason}",
                             mav.MAV_SEVERITY_WARNING)
        self.link.send(channel, mav.MAVLink_command_ack_message(
            command, outcome.result, 0, 0, msg.get_srcSystem(), msg.get_srcComponent()))

    # ------------------------------------------------------------------ handlers
    def arm_disarm(self, channel, p) -> Outcome:
        force = p[1] == FORCE_MAGIC
        if p[0] == 1.0:
            return _outcome(self.link.autopilot.arm(force=force))
        if p[0] == 0.0:
            return _outcome(self.link.autopilot.disarm())
        return Outcome(mav.MAV_RESULT_DENIED, f"param1 must be 1 (arm) or 0 (disarm), got {p[0]}")

    def do_set_mode(self, channel, p) -> Outcome:
        if math.isnan(p[0]) or math.isnan(p[1]):
            return Outcome(mav.MAV_RESULT_DENIED, "base mode and custom mode are required")
        return self._set_custom_mode(int(p[0]), int(p[1]))

    def _set_custom_mode(self, base_mode: int, custom_mode: int) -> Outcome:
        if not base_mode & mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
            return Outcome(mav.MAV_RESULT_DENIED, "only custom modes (Rover numbers) are used")
        try:
            mode = Mode(custom_mode)
        except ValueError:
            return Outcome(mav.MAV_RESULT_DENIED, f"unknown mode {custom_mode}")
        return _outcome(self.link.autopilot.set_mode(mode))

    def do_set_standard_mode(self, channel, p) -> Outcome:
        mode = modes.MODE_BY_STANDARD.get(int(p[0])) if math.isfinite(p[0]) else None
        if mode is None:
            return Outcome(mav.MAV_RESULT_UNSUPPORTED, f"standard mode {p[0]} not available")
        return _outcome(self.link.autopilot.set_mode(mode))

    def do_change_speed(self, channel, p) -> Outcome:
        speed = p[1]
        if math.isnan(speed) or speed in (-1.0, -2.0):      # "no change"
            return ACCEPTED
        if not math.isfinite(speed) or speed < 0.0:
            return Outcome(mav.MAV_RESULT_DENIED, f"speed {speed} m/s: forward speeds only")
        return _outcome(self.link.autopilot.set_speed(speed))

    def condition_yaw(self, channel, p) -> Outcome:
        angle_deg, direction, relative = p[0], p[2], p[3]
        if not math.isfinite(angle_deg):
            return Outcome(mav.MAV_RESULT_DENIED, "target angle is required")
        if relative == 1.0:
            sign = -1.0 if direction == -1.0 else 1.0
            psi_d = self.link.autopilot.status.psi_d_rad + sign * math.radians(angle_deg)
        else:
            psi_d = math.radians(angle_deg)
        return _outcome(self.link.autopilot.set_heading(psi_d % (2.0 * math.pi)))

    def request_message(self, channel, p) -> Outcome:
        if not math.isfinite(p[0]):
            return Outcome(mav.MAV_RESULT_DENIED, "message id is required")
        messages = self.link.messages_for(int(p[0]), p[1])
        if messages is None:
            return Outcome(mav.MAV_RESULT_UNSUPPORTED)
        if not messages:
            return Outcome(mav.MAV_RESULT_DENIED, f"message {int(p[0])}: no data yet")
        for message in messages:
            self.link.send(channel, message)
        return ACCEPTED

    def set_message_interval(self, channel, p) -> Outcome:
        msg_id, interval_us = p[0], p[1]
        if not (math.isfinite(msg_id) and math.isfinite(interval_us)):
            return Outcome(mav.MAV_RESULT_DENIED, "message id and interval are required")
        if interval_us < -1.0:
            return Outcome(mav.MAV_RESULT_DENIED, f"interval {interval_us} us invalid")
        if not self.link.set_interval(channel, int(msg_id), interval_us):
            return Outcome(mav.MAV_RESULT_UNSUPPORTED)
        return ACCEPTED

    def request_capabilities(self, channel, p) -> Outcome:
        self.link.send(channel, autopilot_version())
        return ACCEPTED
