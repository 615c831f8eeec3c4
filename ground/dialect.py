"""The one MAVLink 2 dialect every part of ``ground`` uses.

``all`` is pymavlink's union of common, ardupilotmega and development (conflict-free by
construction), so the link can send ArduPilot's EKF_STATUS_REPORT as well as the
standard-modes messages AVAILABLE_MODES / CURRENT_MODE that ardupilotmega lacks.
A ground station built on ardupilotmega alone (MAVProxy) decodes everything it asks for;
the standard-modes messages are only sent when requested.
"""
from pymavlink.dialects.v20 import all as mavlink2

SYSTEM_ID = 1          # the vehicle
COMPONENT_ID = 1       # MAV_COMP_ID_AUTOPILOT1
GCS_SYSTEM_ID = 255    # usv-gcs, as MAVProxy
GCS_COMPONENT_ID = 190  # MAV_COMP_ID_MISSIONPLANNER
STATUSTEXT_LEN = 50    # bytes of text in one STATUSTEXT

__all__ = ["mavlink2", "SYSTEM_ID", "COMPONENT_ID", "GCS_SYSTEM_ID", "GCS_COMPONENT_ID",
           "STATUSTEXT_LEN"]
