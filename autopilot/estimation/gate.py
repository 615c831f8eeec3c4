"""Chi-square (Mahalanobis) gating of measurement innovations."""
from __future__ import annotations

import enum
import math
from dataclasses import dataclass


class Verdict(enum.Enum):
    ACCEPT = "accept"   # innovation inside the gate: normal update
    REJECT = "reject"   # outside the gate: measurement discarded
    RESET = "reset"     # first measurement, or a long run of rejections: re-initialise from it


@dataclass(frozen=True, slots=True)
class Innovation:
    """One measurement's residual z - h(x) and its normalised innovation squared."""

    kind: str                       # "gps_pos" | "gps_vel" | "compass"
    t_s: float
    residual: tuple[float, ...]     # m, m/s or rad (heading wrapped to [-pi, pi))
    nis: float                      # y' S^-1 y (Mahalanobis distance squared)
    verdict: Verdict


class InnovationGate:
    """Accepts an innovation when its Mahalanobis distance squared is below a chi-square quantile.

    So that a real, lasting jump of the measured quantity (e.g. the GPS re-converging after
    a multipath episode) cannot lock the filter out for ever, a run of at least
    ``reset_count`` consecutive rejections spanning at least ``reset_after_s`` seconds ends
    in a RESET: the filter forgets what it knew about the measured states and takes the
    measurement.  The very first measurement is a RESET too (initialisation).
    """

    def __init__(self, kind: str, chi2: float, reset_count: int | None = None,
                 reset_after_s: float = math.inf) -> None:
        self.kind = kind
        self.chi2 = chi2
        self.reset_count = reset_count
        self.reset_after_s = reset_after_s
        self.accepted = 0
        self.rejected = 0
        self.resets = 0
        self.consecutive_rejects = 0
        self.initialised = False
        self._first_reject_t_s = 0.0

    def check(self, nis: float, t_s: float) -> Verdict:
        if not self.initialised:
            self.initialised = True
            return self._reset()
        if nis <= self.chi2:
            self.accepted += 1
            self.consecutive_rejects = 0
            return Verdict.ACCEPT
        if self.consecutive_rejects == 0:
            self._first_reject_t_s = t_s
        self.consecutive_rejects += 1
        if (self.reset_count is not None and self.consecutive_rejects >= self.reset_count
                and t_s - self._first_reject_t_s >= self.reset_after_s):
            return self._reset()
        self.rejected += 1
        return Verdict.REJECT

    def _reset(self) -> Verdict:
        self.resets += 1
        self.consecutive_rejects = 0
        return Verdict.RESET
