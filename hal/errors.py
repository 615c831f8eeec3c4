"""HAL exceptions derived from built-in OS errors (a plain module, never compiled).

mypyc cannot compile a class that derives from ``OSError``, ``TimeoutError`` or
``RuntimeError`` ("inheriting from most builtin types is unimplemented"), so these live
here, outside the compiled HAL modules, which re-export them: ``from hal.xsens import
XbusTimeoutError`` and the like keep working.
"""
from __future__ import annotations

import serial


class MotorOutputError(OSError):
    """The motor command did not reach the hardware (write failed, port lost)."""


class PortClosedError(serial.SerialException):
    """A write to a :class:`~hal.serialio.ReconnectingPort` whose device is gone (an OSError)."""


class XbusTimeoutError(TimeoutError):
    """The XSENS device did not acknowledge a configuration message after all retries."""


class XbusDeviceError(RuntimeError):
    """The XSENS device answered a configuration message with an Error (0x42) message."""
