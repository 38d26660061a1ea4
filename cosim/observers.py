"""Observers: watch a run at its output interval. The recorder streams every output of
every instance to results.csv (so a failed run keeps what it computed); the
controllability watcher ends a run that leaves the road or produces non-finite values."""
from __future__ import annotations

import csv
import math

import numpy as np

from .errors import RunDiverged


class Recorder:
    def __init__(self, path, columns: list[str], flush_every: int = 200):
        self.path, self.columns = path, ["time"] + columns
        self._file = open(path, "w", newline="")
        self._writer = csv.writer(self._file)
        self._writer.writerow(self.columns)
        self.rows: list[list[float]] = []
        self._flush_every = flush_every

    def observe(self, t: float, values: list[float]):
        row = [t] + values
        self.rows.append(row)
        self._writer.writerow([f"{x:.10g}" for x in row])
        if len(self.rows) % self._flush_every == 0:
            self._file.flush()

    def close(self):
        if not self._file.closed:
            self._file.close()

    def table(self) -> dict:
        """Columns as numpy arrays, by name."""
        data = np.array(self.rows, dtype=float).reshape(-1, len(self.columns))
        return {name: data[:, i] for i, name in enumerate(self.columns)}


class ControllabilityWatch:
    """SPEC D9: a run that leaves the road by more than limit_m, or diverges, is uncontrollable.

    Diverged: non-finite values, or the steering wheel beyond two turns (a 14.7:1 rack
    reaches its lock at about 1.5 turns), which also catches runs without a road.
    """

    SW_LIMIT_RAD = 4 * math.pi

    def __init__(self, columns: list[str], road, limit_m: float = 5.0):
        self.iX, self.iY = columns.index("vehicle.X"), columns.index("vehicle.Y")
        self.isw = columns.index("steering.sw_angle") if "steering.sw_angle" in columns else None
        self.road, self.limit = road, limit_m

    def observe(self, t: float, values: list[float]):
        if not all(map(math.isfinite, values)):
            raise RunDiverged(f"non-finite values at t = {t:.3f} s")
        if self.isw is not None and abs(values[self.isw]) > self.SW_LIMIT_RAD:
            raise RunDiverged(f"steering wheel beyond two turns ({values[self.isw]:+.1f} rad) "
                              f"at t = {t:.3f} s")
        if self.road is not None:
            err = values[self.iY] - float(self.road.y_at(values[self.iX]))
            if abs(err) > self.limit:
                raise RunDiverged(f"vehicle left the road by {err:+.2f} m at t = {t:.3f} s")
