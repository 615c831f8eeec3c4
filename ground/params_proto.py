"""MAVLink parameter protocol over ``autopilot.params.ParamRegistry``.

Every parameter goes on the wire as MAV_PARAM_TYPE_REAL32, whatever its type inside,
so QGroundControl, MAVSDK and MAVProxy all read and write the same numbers.  A PARAM_SET
is always answered with PARAM_VALUE: the new value when accepted, the old one when the
registry refuses it (the refusal is also sent as STATUSTEXT).  A full list is sent a few
values per update so that one request does not flood a 57600-baud radio.
"""
from __future__ import annotations

import math
from collections import deque
from typing import Callable

from autopilot.errors import ConfigError, ParameterError

from .dialect import mavlink2 as mav

PARAM_ID_LEN = 16
PARAMS_PER_UPDATE = 8       # per link, per call of pump()


def check_names(names) -> None:
    """Every name must fit PARAM_VALUE.param_id (16 ASCII characters)."""
    for name in names:
        if len(name) > PARAM_ID_LEN or not name.isascii():
            raise ConfigError(f"parameter {name!r}: MAVLink names are at most "
                              f"{PARAM_ID_LEN} ASCII characters")


class ParamServer:
    def __init__(self, registry, notify: Callable[[str, int], None]):
        check_names(registry.names())
        self.registry = registry
        self._notify = notify                  # (text, severity) -> STATUSTEXT
        self._pending: dict[object, deque[int]] = {}

    def value_message(self, name: str):
        return mav.MAVLink_param_value_message(
            name.encode("ascii"), float(self.registry.get(name)), mav.MAV_PARAM_TYPE_REAL32,
            len(self.registry), self.registry.index(name))

    def request_list(self, channel) -> None:
        self._pending[channel] = deque(range(len(self.registry)))

    def request_read(self, msg):
        """The PARAM_VALUE for a PARAM_REQUEST_READ, or None for an unknown name/index."""
        names = self.registry.names()
        if msg.param_index >= 0:
            if msg.param_index >= len(names):
                self._notify(f"PARAM_REQUEST_READ: no parameter index {msg.param_index}",
                             mav.MAV_SEVERITY_WARNING)
                return None
            return self.value_message(names[msg.param_index])
        if msg.param_id not in names:
            self._notify(f"PARAM_REQUEST_READ: no parameter {msg.param_id!r}",
                         mav.MAV_SEVERITY_WARNING)
            return None
        return self.value_message(msg.param_id)

    def param_set(self, msg):
        """Apply a PARAM_SET; the PARAM_VALUE to broadcast (None: no such parameter)."""
        name = msg.param_id
        if name not in self.registry.names():
            self._notify(f"PARAM_SET refused: no parameter {name!r}", mav.MAV_SEVERITY_WARNING)
            return None
        try:
            if not math.isfinite(msg.param_value):
                raise ParameterError(f"{name}: value {msg.param_value} is not finite")
            self.registry.set(name, float(msg.param_value))
        except ParameterError as exc:
            self._notify(f"PARAM_SET refused: {exc}", mav.MAV_SEVERITY_WARNING)
        return self.value_message(name)

    def pump(self, send: Callable[[object, object], None]) -> None:
        """Send the next queued values of each pending list request."""
        names = self.registry.names()
        for channel, queue in list(self._pending.items()):
            for _ in range(min(PARAMS_PER_UPDATE, len(queue))):
                send(channel, self.value_message(names[queue.popleft()]))
            if not queue:
                del self._pending[channel]
