"""Input signals of an experiment: time functions that manipulators add to FMU inputs.

Shapes: smooth_step, pulse (smooth edges), sine (windowed), table (linear), constant.
Steps and edges use the C3 transition of nms_models.lti (interpretation H1): nothing
non-smooth reaches the inverse internal model.
"""
from __future__ import annotations

import math

import numpy as np

from nms_models.lti import smooth_transition

SHAPE_FIELDS = {
    "smooth_step": {"start": float, "duration": float, "amplitude": float},
    "pulse": {"start": float, "duration": float, "edge": float, "amplitude": float},
    "sine": {"start": float, "stop": float, "frequency": float, "amplitude": float, "phase": float},
    "table": {"time": list, "value": list},
    "constant": {"amplitude": float},
}
OPTIONAL = {"phase", "stop"}


def make_shape(shape: str, f: dict):
    """A function of time for a validated shape description."""
    if shape == "smooth_step":
        t0, d, a = f["start"], f["duration"], f["amplitude"]
        return lambda t: a * smooth_transition((t - t0) / d)
    if shape == "pulse":
        t0, d, e, a = f["start"], f["duration"], f["edge"], f["amplitude"]
        return lambda t: a * (smooth_transition((t - t0) / e) - smooth_transition((t - t0 - d + e) / e))
    if shape == "sine":
        t0, t1 = f["start"], f.get("stop", math.inf)
        w, a, ph = 2 * math.pi * f["frequency"], f["amplitude"], f.get("phase", 0.0)
        return lambda t: a * math.sin(w * (t - t0) + ph) if t0 <= t <= t1 else 0.0
    if shape == "table":
        ts, vs = np.asarray(f["time"], float), np.asarray(f["value"], float)
        return lambda t: float(np.interp(t, ts, vs))
    if shape == "constant":
        a = f["amplitude"]
        return lambda t: a
    raise KeyError(shape)
