"""numba's ``njit`` for the plant's numeric kernels: compiled once per machine (``cache=True``
keeps the machine code beside the source) and called like Python functions.  Where numba is not
installed the same functions run interpreted, with the same results bit for bit."""
from __future__ import annotations

try:
    from numba import njit
except ImportError:  # pragma: no cover - no numba for this Python
    def njit(**_options):
        return lambda fn: fn

__all__ = ["njit"]
