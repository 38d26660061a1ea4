"""Input signals of an experiment: time functions that manipulators add to FMU inputs.

Shapes: smooth_step, pulse (smooth edges), sine (windowed), sweep (logarithmic sine sweep with
smooth tapers, for frequency responses), table (linear), constant.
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
    "sine": {"start": float, "stop": float, "frequency": float, "amplitude": float, "phase": float, "taper": float},
    "sweep": {"start": float, "stop": float, "f_start": float, "f_stop": float, "amplitude": float, "taper": float},
    "table": {"time": list, "value": list},
    "constant": {"amplitude": float},
}
OPTIONAL = {"phase", "stop", "taper"}
SWEEP_TAPER = 2.0        # s, default C3 fade-in and fade-out of a sweep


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
        if "taper" in f:                          # faded in over `taper` s: no kink at the start
            d = f["taper"]
            return lambda t: a * smooth_transition((t - t0) / d) * math.sin(w * (t - t0) + ph) if t0 <= t <= t1 else 0.0
        return lambda t: a * math.sin(w * (t - t0) + ph) if t0 <= t <= t1 else 0.0
    if shape == "sweep":
        return log_sweep(f["start"], f["stop"], f["f_start"], f["f_stop"], f["amplitude"], f.get("taper", SWEEP_TAPER))
    if shape == "table":
        ts, vs = np.asarray(f["time"], float), np.asarray(f["value"], float)
        return lambda t: float(np.interp(t, ts, vs))
    if shape == "constant":
        a = f["amplitude"]
        return lambda t: a
    raise KeyError(shape)


def log_sweep(t0: float, t1: float, f0: float, f1: float, amplitude: float, taper: float):
    """amplitude sin(phase(t)) from t0 to t1, the frequency rising exponentially from f0 to f1,
    faded in and out over `taper` seconds with the C3 transition (no kink at either end)."""
    T, k = t1 - t0, f1 / f0
    c = 2 * math.pi * f0 * T / math.log(k)

    def sweep(t):
        if not t0 < t < t1:
            return 0.0
        fade = smooth_transition((t - t0) / taper) * smooth_transition((t1 - t) / taper)
        return amplitude * fade * math.sin(c * (k ** ((t - t0) / T) - 1.0))
    return sweep
