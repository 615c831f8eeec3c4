"""FixedRateLoop: absolute deadlines, no drift, skip-not-burst overruns, sub-rates, task errors."""
import math

import pytest

from autopilot.loop import FixedRateLoop, RingStats
from hal.interfaces import Clock


class SteppedClock(Clock):
    """A wall clock that only moves when slept on or when work 'takes' time (``spend``)."""

    realtime = True

    def __init__(self, t0=0.0, wake_latency_s=0.0):
        self.t = t0
        self.wake_latency_s = wake_latency_s
        self.sleeps = []

    def now(self):
        return self.t

    def sleep_until(self, t_s):
        self.sleeps.append(t_s)
        if t_s > self.t:
            self.t = t_s + self.wake_latency_s

    def spend(self, dt_s):
        self.t += dt_s

    def wall_late_s(self, t_s):
        return self.t - t_s


def test_absolute_deadlines_do_not_drift():
    clock = SteppedClock(t0=100.0, wake_latency_s=0.0007)   # every wake-up is 0.7 ms late
    loop = FixedRateLoop(clock, 50)
    times = []
    loop.add_task(50, lambda: times.append(clock.now()), "tick")
    loop.run(until_s=100.0 + 20.0)
    assert len(times) == 20 * 50 + 1
    # deadlines stay on the 20 ms grid from the start: no accumulation of the latency
    assert clock.sleeps[-1] == pytest.approx(120.0, abs=1e-9)
    assert times[-1] - 120.0 == pytest.approx(0.0007, abs=1e-9)
    assert loop.stats.jitter_s.percentile(99) == pytest.approx(0.0007, abs=1e-9)
    assert loop.stats.overruns == 0


def test_overrun_skips_missed_deadlines_never_bursts():
    clock = SteppedClock()
    loop = FixedRateLoop(clock, 50)
    starts = []

    def work():
        starts.append(clock.now())
        if len(starts) == 10:
            clock.spend(0.071)   # one tick takes 71 ms: deadlines at +20, +40, +60 ms are missed

    loop.add_task(50, work, "tick")
    loop.run(until_s=1.0)
    gaps = [b - a for a, b in zip(starts, starts[1:])]
    assert min(gaps) == pytest.approx(0.02, abs=1e-9)          # never two ticks back to back
    assert loop.stats.overruns == 1 and loop.stats.skipped == 3
    assert starts[10] == pytest.approx(starts[9] + 0.08, abs=1e-9)   # next deadline on the grid
    assert len(starts) == 51 - 3


def test_sub_rate_tasks():
    clock = SteppedClock()
    loop = FixedRateLoop(clock, 50)
    counts = {"fast": 0, "slow": 0, "tenth": 0}
    loop.add_task(50, lambda: counts.__setitem__("fast", counts["fast"] + 1), "fast")
    loop.add_task(10, lambda: counts.__setitem__("slow", counts["slow"] + 1), "slow")
    loop.add_task(0.1, lambda: counts.__setitem__("tenth", counts["tenth"] + 1), "tenth")
    loop.run(until_s=19.999)
    assert counts == {"fast": 1000, "slow": 200, "tenth": 2}


def test_task_exception_is_counted_and_reported_loop_continues():
    clock = SteppedClock()
    errors = []
    loop = FixedRateLoop(clock, 20, on_error=lambda name, exc: errors.append((name, str(exc))))
    ticks = []

    def flaky():
        if len(ticks) % 5 == 0:
            ticks.append(None)
            raise RuntimeError("sensor driver blew up")
        ticks.append(clock.now())

    loop.add_task(20, flaky, "flaky")
    loop.run(until_s=0.95)
    assert len(ticks) == 20
    assert loop.stats.task_errors == 4 and loop.tasks[0].errors == 4
    assert errors[0] == ("flaky", "sensor driver blew up")
    assert "RuntimeError" in loop.tasks[0].last_error


def test_stop_from_a_task_and_resume():
    clock = SteppedClock()
    loop = FixedRateLoop(clock, 10)
    loop.add_task(10, lambda: clock.now() >= 0.5 and loop.stop(), "stopper")
    loop.run()
    assert clock.now() == pytest.approx(0.5)
    loop.tasks.clear()
    loop.run(until_s=1.0)
    assert loop.stats.ticks == 11


@pytest.mark.parametrize("rate", [0, 0.5, 201, math.nan, "50"])
def test_bad_rates_rejected(rate):
    with pytest.raises(ValueError, match="rate"):
        FixedRateLoop(SteppedClock(), rate)


def test_task_faster_than_loop_rejected():
    loop = FixedRateLoop(SteppedClock(), 50)
    with pytest.raises(ValueError, match="task 'x'"):
        loop.add_task(100, lambda: None, "x")


def test_ring_stats_percentiles_window():
    stats = RingStats(size=100)
    for i in range(1, 201):
        stats.add(float(i))
    assert len(stats) == 100
    assert stats.percentile(50) == 150.0 and stats.percentile(99) == 199.0
    assert stats.max == 200.0 and stats.last == 200.0
