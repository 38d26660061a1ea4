"""Input signals of an experiment: time functions that manipulators add to FMU inputs.

Shapes: smooth_step, pulse (smooth edges), sine (windowed), sweep (logarithmic sine sweep with
smooth tapers, for frequency responses), table (linear), constant.
Steps and edges use the C3 transition of nms_models.lti (interpretation H1): nothing
non-smooth reaches the inverse internal model.

The one home of these functions: `cosim run` adds them to the inputs as manipulators
(cosim/nms/system/wiring.route_inputs), and the SignalSource FMU (fmus_src/signal_source.py),
which carries a scenario's [[input]] inside an SSP, outputs the same function of the same time
(SOURCE: its parameters; source_parameters / source_fields: a shape's fields to and from them).
"""
from __future__ import annotations

import math

import numpy as np

from nms_models.lti import smooth_transition
from nms_models.parameters import Parameter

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


# The SignalSource FMU's parameters: one [[input]] of any shape, times its gain (the rack path
# of a front-axle force: 1 / e). All Real (FMPy's SSP runner sets no Strings; the shape goes
# by its Enumeration twin shape_enum); a table as its first `points` of TABLE_POINTS pairs.
# taper = 0: none given (a sine without fade-in; a sweep's default SWEEP_TAPER); stop: a sine's
# end, the largest double for none (t <= it for every finite t, as t <= inf).
TABLE_POINTS = 32
NO_STOP = 1.7976931348623157e308
_FIELD = "[[input]] field, docs/scenarios.md"
_POSITIVE = {"min": 0.0, "min_exclusive": True}
SOURCE = {
    "gain": Parameter(1.0, "1", "factor on the time function (the rack path of a front-axle force: 1 / e)",
                      "wiring.route_inputs"),
    "amplitude": Parameter(0.0, "1", "amplitude, in the unit of the input it drives", _FIELD),
    "start": Parameter(0.0, "s", "start time", _FIELD),
    "stop": Parameter(NO_STOP, "s", "end of a sine or sweep (a sine without end: the largest double)", _FIELD),
    "duration": Parameter(1.0, "s", "duration of a smooth step or pulse", _FIELD, **_POSITIVE),
    "edge": Parameter(0.1, "s", "edge of a pulse", _FIELD, **_POSITIVE),
    "frequency": Parameter(1.0, "Hz", "frequency of a sine", _FIELD, **_POSITIVE),
    "phase": Parameter(0.0, "rad", "phase of a sine", _FIELD),
    "taper": Parameter(0.0, "s", "fade-in of a sine, fade-in and -out of a sweep (0: none given; a sweep's "
                       f"default {SWEEP_TAPER} s)", _FIELD, min=0.0),
    "f_start": Parameter(0.1, "Hz", "start frequency of a sweep", _FIELD, **_POSITIVE),
    "f_stop": Parameter(1.0, "Hz", "stop frequency of a sweep", _FIELD, **_POSITIVE),
    **{f"{axis}_{i}": Parameter(0.0, unit, f"{axis} of point {i} of a table", _FIELD)
       for i in range(1, TABLE_POINTS + 1) for axis, unit in (("time", "s"), ("value", "1"))},
}
SHAPES = tuple(SHAPE_FIELDS)


def source_parameters(shape: str, fields: dict) -> dict:
    """The SignalSource parameter values (without gain) of a validated shape description;
    source_fields gives the same fields back. ValueError for a table longer than TABLE_POINTS."""
    if shape == "table":
        if len(fields["time"]) > TABLE_POINTS:
            raise ValueError(f"a table of {len(fields['time'])} points is longer than the {TABLE_POINTS} "
                             "a SignalSource carries")
        values = {"points": len(fields["time"])}
        for i, (t, v) in enumerate(zip(fields["time"], fields["value"]), 1):
            values[f"time_{i}"], values[f"value_{i}"] = float(t), float(v)
        return values
    return {key: float(value) for key, value in fields.items()}


def source_fields(shape: str, values: dict) -> dict:
    """The fields of make_shape from a SignalSource's parameter values (all of SOURCE, points)."""
    if shape == "table":
        n = values["points"]
        return {"time": [values[f"time_{i}"] for i in range(1, n + 1)],
                "value": [values[f"value_{i}"] for i in range(1, n + 1)]}
    fields = {key: values[key] for key in SHAPE_FIELDS[shape]}
    if fields.get("taper") == 0.0:
        del fields["taper"]                     # none given: make_shape's default
    return fields


def communication_time(current_time: float, step_size: float, grid: float) -> float:
    """The time at the end of a communication step: n grid (grid: the host's first step) when
    within 1e-9 of the time (or of grid) from such a multiple, as our master places the points
    (t_k = k h), so that a source outputs at t_k exactly what a manipulator adds at t_k. Hosts
    that sum t += h (FMPy: 5.8e-11 s off after 74 s at 1 ms) or pass t_k+1 - t_k from
    nanoseconds (libcosim: 1e-16 s of jitter per step) would otherwise drift from it by
    rounding; n step_size would multiply libcosim's jitter by n. Else current_time + step_size
    (a host that changes its step)."""
    t = current_time + step_size
    n = round(t / grid)
    return n * grid if abs(n * grid - t) <= 1e-9 * max(abs(t), grid) else t
