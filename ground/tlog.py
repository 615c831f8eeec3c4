"""Telemetry logs in MAVProxy's .tlog format.

Each record is an 8-byte big-endian timestamp (microseconds since the Unix epoch)
followed by the raw MAVLink packet, as MAVProxy writes it; pymavlink's ``mavlogdump.py``
and ``mavutil.mavlink_connection("file.tlog")`` read it.
"""
from __future__ import annotations

import os
import struct
import time
from typing import Callable

_STAMP = struct.Struct(">Q")


class TlogWriter:
    """Append MAVLink packets with their time to a .tlog file."""

    def __init__(self, path: str | os.PathLike, wall_time_s: Callable[[], float] = time.time):
        self.path = os.fspath(path)
        self._wall_time_s = wall_time_s
        self._file = open(self.path, "ab")
        self.records = 0

    def write(self, packet: bytes) -> None:
        self._file.write(_STAMP.pack(int(self._wall_time_s() * 1e6)) + packet)
        self.records += 1

    def flush(self) -> None:
        self._file.flush()

    def close(self) -> None:
        if not self._file.closed:
            self._file.close()
