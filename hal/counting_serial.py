"""A pyserial port that counts the bytes it moved (:class:`hal.serialio.PtyLink` keeps a
pseudo-terminal in lockstep with it; re-exported by :mod:`hal.serialio`).

A plain module, never compiled with mypyc: pyserial ships no type information, so a
compiled class could not derive from ``serial.Serial`` correctly.
"""
from __future__ import annotations

import serial


class CountingSerial(serial.Serial):
    """A pyserial port that counts the bytes it moved (used to keep a pty in lockstep)."""

    bytes_read = 0
    bytes_written = 0

    def read(self, size: int = 1) -> bytes:
        data = super().read(size)
        self.bytes_read += len(data)
        return data

    def write(self, data: bytes) -> int | None:
        n = super().write(data)
        self.bytes_written += len(data) if n is None else n
        return n
