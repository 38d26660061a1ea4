"""The controllability watch (interpretation D9): a run that leaves the road by more than
limit_m, or diverges, is uncontrollable, never a number."""
from __future__ import annotations

import math

from ...master import Observer, StopRun
from ...runner.summary import Status


class ControllabilityWatch(Observer):
    """Diverged: the steering wheel beyond two turns (a 14.7:1 rack reaches its lock at about
    1.5 turns), which also catches runs without a road. Non-finite values never reach an
    observer: the master stops such a run as failed, naming the FMU (master/execution.py)."""

    SW_LIMIT_RAD = 4 * math.pi

    def __init__(self, road, limit_m: float = 5.0):
        self.road, self.limit = road, limit_m

    def start(self, columns):
        self.iX, self.iY = columns.index("vehicle.X"), columns.index("vehicle.Y")
        self.isw = columns.index("steering.sw_angle") if "steering.sw_angle" in columns else None

    def observe(self, t, values):
        if self.isw is not None and abs(values[self.isw]) > self.SW_LIMIT_RAD:
            raise StopRun(Status.UNCONTROLLABLE, f"steering wheel beyond two turns ({values[self.isw]:+.1f} rad) "
                          f"at t = {t:.3f} s")
        if self.road is not None:
            err = values[self.iY] - float(self.road.y_at(values[self.iX]))
            if abs(err) > self.limit:
                raise StopRun(Status.UNCONTROLLABLE, f"vehicle left the road by {err:+.2f} m at t = {t:.3f} s")
