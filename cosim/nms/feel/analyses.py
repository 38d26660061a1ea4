"""Steering feel: the analysis of the ISO steering tests as pure functions on recorded signals.

Signals are numpy arrays in SI units: t [s], sw steering-wheel angle [rad], T hand torque at the
wheel [Nm], ay lateral acceleration [m/s2], r yaw rate [rad/s]; g = G, standard gravity. Every
function returns plain floats, ints, lists, dicts or None (JSON-able).

weave(t, sw, T, ay, frequency, cycles=3, window=0.05)           ISO 13674-1, weave test
    Samples: the last `cycles` whole periods of the record, t > t_end - cycles / frequency (the
    settled loop; the record must end while the sinusoidal steering still runs). Such a window
    is periodic, so a crossing cut by its end continues at its start and the two parts count as
    one crossing. A loop y(x) has two branches, the samples with dx/dt > 0 (increasing) and
    dx/dt < 0 (decreasing). y and dy/dx at x = x0 on a branch: a least-squares straight line of
    y against x through that branch's samples with |x - x0| <= window * x amplitude, fitted per
    crossing of x0 (a contiguous run of such samples with x on both sides of x0), then averaged
    over the crossings. The line's value at x0 (its intercept) and its slope are what a branch
    "has" at x0. Metrics (up, down: the two branches):
      torque_at_0g_Nm                   |T_up - T_down| / 2 at ay = 0               [Nm]
      torque_gradient_at_0g_Nm_per_g    (dT/day_up + dT/day_down) / 2 at ay = 0 * G  [Nm/g]
      torque_at_0p1g_Nm                 ((T_up + T_down)/2 at ay = +0.1 g - (T_up + T_down)/2
                                        at ay = -0.1 g) / 2; None unless ay reaches +-0.1 g [Nm]
      torque_gradient_at_0p1g_Nm_per_g  mean of the four slopes dT/day at ay = +-0.1 g * G;
                                        None unless ay reaches +-0.1 g              [Nm/g]
      ay_at_0Nm_g                       |ay_up - ay_down| / 2 at T = 0 of the ay(T) loop
                                        (branches by the sign of dT/dt) / G         [g]
      steering_sensitivity_g_per_100deg the slope of ay against sw where each branch of the
                                        sw(ay) loop crosses ay = 0, 1 / (dsw/day), averaged
                                        over both branches, / G * (100 deg in rad)   [g/100 deg]
      angle_hysteresis_at_0g_deg        |sw_up - sw_down| at ay = 0 (the full width) [deg]
      on_centre_stiffness_Nm_per_deg    (dT/dsw_up + dT/dsw_down) / 2 at sw = 0 of the T(sw)
                                        loop (branches by the sign of dsw/dt)        [Nm/deg]
      torque_at_0deg_Nm                 |T_up - T_down| / 2 at sw = 0                [Nm]
      ay_amplitude_g, sw_amplitude_deg, T_amplitude_Nm
                                        (max - min) / 2 over the samples used
      cycles_used                       cycles
    The fitted line's intercept on a curved branch is off by about y'' h^2 / 6 (h: the window's
    half width): for an elliptic loop a relative 4e-4 of the loop's width at window = 5 %.

step_response(t, sw, r, ay=None)                                ISO 7401, step steer input
    t50: the first time sw reaches sw[0] + (sw_ss - sw[0]) / 2 (linear between samples). A
    steady value y_ss is the mean over the last 1 s of the record; y must have settled (stay
    within 2 % of its change y_ss - y[0]) at least 1 s before the record ends, else ValueError.
    Checked for sw, r and (if given) ay. For a step from straight running (sw, r, ay start at 0).
      steady_yaw_rate_gain_1_per_s            r_ss / sw_ss                       [(rad/s)/rad]
      steady_yaw_rate_gain_deg_s_per_100deg   100 r_ss / sw_ss              [(deg/s)/100 deg]
      response_time_s          first time r / r_ss reaches 0.9 (linear between samples) - t50
      peak_response_time_s     time of the maximum of r / r_ss between t50 and the steady
                               window - t50 (sample resolution); None if it does not exceed 1
      overshoot_pct            100 (r_peak - r_ss) / r_ss, 0 if r does not exceed r_ss
      steady_ay_g              ay_ss / G (with ay)                                  [g]
      ay_response_time_s       first time ay / ay_ss reaches 0.9 - t50 (with ay)    [s]
    All ratios are to the steady values, so steps of either sign give the same times.

frequency_response(t, u, y, f_min=0.1, f_max=3.0)               ISO 7401, sweep / random input
    H1 = S_uy / S_uu (scipy.signal.csd and welch: Hann windows, 50 % overlap, mean detrended),
    coherence gamma^2 = |S_uy|^2 / (S_uu S_yy). Segment length nperseg = ceil(2 fs / f_min), so
    the bin spacing fs / nperseg <= f_min / 2 and f_min lies a few bins above DC, but at most
    half the record (at least three segments, or the coherence says nothing). t must be
    uniformly sampled. Returned for the bins with f_min <= f <= f_max: frequency_Hz, gain |H|
    [units of y per unit of u], phase_deg (unwrapped from the lowest bin; negative = y lags),
    coherence [-].
bandwidth_minus3dB_Hz(freq, gain)
    The lowest frequency at which the gain falls to 1/sqrt(2) (-3 dB, half power) of its value
    at the lowest frequency; dB gain interpolated linearly in log10(f); None if it never does.
value_at(freq, values, f0)
    values linearly interpolated at f0; None outside [freq[0], freq[-1]] (no extrapolation).
frequency_response_metrics(t, sw, r, ay, f_min=0.1, f_max=3.0)
    frequency_response of r and of ay over sw on the same bins: frequency_Hz,
    yaw_rate_gain_1_per_s [(rad/s)/rad], ay_gain_m_per_s2_per_rad, *_phase_deg, *_coherence,
    yaw_rate_bandwidth_Hz, ay_bandwidth_Hz, yaw_rate_phase_at_1Hz_deg, ay_phase_at_1Hz_deg,
    yaw_rate_gain_at_1Hz_over_steady and ay_gain_at_1Hz_over_steady (gain at 1 Hz / gain at
    the lowest bin, the quasi-steady gain).

steady_state_circle(sw, ay, T, speed, wheelbase, steering_ratio, ay_range_g=(0.05, 0.3))
    ISO 4138, constant speed v, slowly increased steering. Road-wheel angle delta = sw /
    steering_ratio; in a steady turn delta = (L / v^2 + K) ay. Slopes are least-squares straight
    lines against ay over the samples with ay_range_g[0] <= |ay| / G <= ay_range_g[1] (either
    turn direction):
      understeer_gradient_deg_per_g            K = d delta / d ay - L / v^2, in deg / g
      steering_wheel_angle_gradient_deg_per_g  d sw / d ay, in deg / g
      torque_gradient_Nm_per_g                 dT / d ay, in Nm / g
      ay_range_g, samples                      the range used and its number of samples
"""
from __future__ import annotations

import math

import numpy as np

from nms_models.vehicle import STANDARD_GRAVITY as G

STEADY_WINDOW_S = 1.0           # s, the step's steady state: the mean over the record's last second
SETTLED_BAND = 0.02             # within 2 % of the step's change: settled
RESPONSE_LEVEL = 0.9            # ISO 7401 response time: to 90 % of the steady value
HALF_POWER = 1 / math.sqrt(2)   # -3 dB


# ---------------------------------------------------------------- weave (ISO 13674-1)

def weave(t, sw, T, ay, frequency, cycles=3, window=0.05) -> dict:
    """ISO 13674-1 weave metrics of the last `cycles` periods (definitions: module docstring)."""
    if cycles < 1 or cycles != int(cycles):
        raise ValueError(f"weave: cycles must be a whole number >= 1, not {cycles}")
    t = np.asarray(t, float)
    full = {"sw": np.asarray(sw, float), "T": np.asarray(T, float), "ay": np.asarray(ay, float)}
    keep = _last_cycles(t, frequency, cycles)
    # rates from the whole record, so the window's first sample has a central difference too
    rate = {name: np.gradient(x, t)[keep] for name, x in full.items()}
    s = {name: x[keep] for name, x in full.items()}

    def at(x_name, y_name, x0):
        x = s[x_name]
        return _branches(x, s[y_name], rate[x_name], x0, window * _half_range(x))

    (T_up, dT_up), (T_down, dT_down) = _crossed(at("ay", "T", 0.0), "the T(ay) loop", "ay = 0")
    (ay_up, _), (ay_down, _) = _crossed(at("T", "ay", 0.0), "the ay(T) loop", "T = 0")
    (sw_up, dsw_up), (sw_down, dsw_down) = _crossed(at("ay", "sw", 0.0), "the sw(ay) loop", "ay = 0")
    (Tc_up, k_up), (Tc_down, k_down) = _crossed(at("sw", "T", 0.0), "the T(sw) loop", "sw = 0")
    return {
        "torque_at_0g_Nm": abs(T_up - T_down) / 2,
        "torque_gradient_at_0g_Nm_per_g": (dT_up + dT_down) / 2 * G,
        **_torque_at_0p1g(at("ay", "T", 0.1 * G), at("ay", "T", -0.1 * G)),
        "ay_at_0Nm_g": abs(ay_up - ay_down) / 2 / G,
        "steering_sensitivity_g_per_100deg": (1 / dsw_up + 1 / dsw_down) / 2 / G * math.radians(100),
        "angle_hysteresis_at_0g_deg": math.degrees(abs(sw_up - sw_down)),
        "on_centre_stiffness_Nm_per_deg": (k_up + k_down) / 2 * math.pi / 180,
        "torque_at_0deg_Nm": abs(Tc_up - Tc_down) / 2,
        "ay_amplitude_g": _half_range(s["ay"]) / G,
        "sw_amplitude_deg": math.degrees(_half_range(s["sw"])),
        "T_amplitude_Nm": _half_range(s["T"]),
        "cycles_used": int(cycles),
    }


def _last_cycles(t, frequency, cycles):
    """Mask of the last `cycles` whole periods: one sample per phase (t > t_end - span)."""
    span = cycles / frequency
    dt = float(np.median(np.diff(t)))
    if t[-1] - t[0] < span - dt - 1e-9 * span:
        raise ValueError(f"weave: the last {cycles} whole cycles at {frequency:g} Hz need {span:g} s of "
                         f"record; it holds {t[-1] - t[0]:g} s ({(t[-1] - t[0]) * frequency:.2f} cycles)")
    return t > t[-1] - span + dt / 2


def _half_range(x) -> float:
    return float(np.max(x) - np.min(x)) / 2


def _branches(x, y, x_rate, x0, half_width):
    """[(value, slope) on the increasing branch, on the decreasing one] of y(x) at x0; None
    unless both branches cross x0."""
    lines = [_branch_line(x, y, x_rate > 0, x0, half_width), _branch_line(x, y, x_rate < 0, x0, half_width)]
    return None if None in lines else lines


def _branch_line(x, y, on_branch, x0, half_width):
    """(value, slope) at x0 of the local least-squares lines y(x), one per crossing, averaged."""
    near = on_branch & (np.abs(x - x0) <= half_width)
    fits = [np.polyfit(x[i] - x0, y[i], 1) for i in _runs(near) if x[i].min() < x0 < x[i].max()]
    if not fits:
        return None
    slope, value = np.mean(fits, axis=0)
    return float(value), float(slope)


def _runs(mask):
    """Index arrays of the contiguous runs of mask; the mask spans whole periods, so a run cut
    by its end continues at its start: the two are one run."""
    edges = np.flatnonzero(np.diff(np.concatenate(([0], mask.astype(int), [0]))))
    runs = [np.arange(a, b) for a, b in zip(edges[::2], edges[1::2])]
    if len(runs) > 1 and mask[0] and mask[-1]:
        runs[0] = np.concatenate((runs.pop(), runs[0]))
    return runs


def _crossed(lines, loop, point):
    if lines is None:
        raise ValueError(f"weave: {loop} does not cross {point} on both branches")
    return lines


def _torque_at_0p1g(plus, minus) -> dict:
    if plus is None or minus is None:
        return {"torque_at_0p1g_Nm": None, "torque_gradient_at_0p1g_Nm_per_g": None}
    mean_plus = (plus[0][0] + plus[1][0]) / 2
    mean_minus = (minus[0][0] + minus[1][0]) / 2
    slopes = [slope for _, slope in plus + minus]
    return {"torque_at_0p1g_Nm": (mean_plus - mean_minus) / 2,
            "torque_gradient_at_0p1g_Nm_per_g": float(np.mean(slopes)) * G}


# ---------------------------------------------------------------- step steer (ISO 7401)

def step_response(t, sw, r, ay=None) -> dict:
    """ISO 7401 step-steer metrics (definitions: module docstring)."""
    t, sw, r = (np.asarray(v, float) for v in (t, sw, r))
    sw_ss = _steady_value(t, sw, "the steering-wheel angle")
    t50 = _first_reach(t, (sw - sw[0]) / (sw_ss - sw[0]), 0.5)
    r_ss = _steady_value(t, r, "the yaw rate")
    out = {
        "steady_yaw_rate_gain_1_per_s": r_ss / sw_ss,
        "steady_yaw_rate_gain_deg_s_per_100deg": 100 * r_ss / sw_ss,
        "response_time_s": _first_reach(t, r / r_ss, RESPONSE_LEVEL) - t50,
        **_peak(t, r / r_ss, t50),
    }
    if ay is not None:
        ay = np.asarray(ay, float)
        ay_ss = _steady_value(t, ay, "the lateral acceleration")
        out["steady_ay_g"] = ay_ss / G
        out["ay_response_time_s"] = _first_reach(t, ay / ay_ss, RESPONSE_LEVEL) - t50
    return out


def _steady_value(t, y, name) -> float:
    """Mean over the last second, after checking that y stays within the band from a second
    before it (else the mean is not a steady state)."""
    y_ss = float(np.mean(y[t >= t[-1] - STEADY_WINDOW_S]))
    change = abs(y_ss - y[0])
    if change == 0:
        raise ValueError(f"step_response: {name} does not change")
    outside = np.flatnonzero(np.abs(y - y_ss) > SETTLED_BAND * change)
    settled_from = t[outside[-1]] if outside.size else t[0]
    if t[-1] - settled_from < STEADY_WINDOW_S:
        raise ValueError(f"step_response: {name} is still more than {SETTLED_BAND:.0%} of its change away "
                         f"from its final value at {settled_from:g} s; it must have settled at least "
                         f"{STEADY_WINDOW_S:g} s before the record ends ({t[-1]:g} s)")
    return y_ss


def _first_reach(t, y, level) -> float:
    """First time y reaches level, linear between the samples."""
    i = int(np.argmax(y >= level))
    if y[i] < level:
        raise ValueError(f"step_response: the response never reaches {level:g} of its steady value")
    if i == 0:
        return float(t[0])
    return float(t[i - 1] + (level - y[i - 1]) / (y[i] - y[i - 1]) * (t[i] - t[i - 1]))


def _peak(t, y, t50) -> dict:
    """Maximum of y (the response over its steady value) before the steady window."""
    before = np.flatnonzero((t >= t50) & (t < t[-1] - STEADY_WINDOW_S))
    i = before[np.argmax(y[before])]
    if y[i] <= 1:
        return {"peak_response_time_s": None, "overshoot_pct": 0.0}
    return {"peak_response_time_s": float(t[i] - t50), "overshoot_pct": float(100 * (y[i] - 1))}


# ---------------------------------------------------------------- frequency response (ISO 7401)

def frequency_response(t, u, y, f_min=0.1, f_max=3.0) -> dict:
    """H1 estimate of y over u on the bins in [f_min, f_max] (definitions: module docstring)."""
    from scipy import signal
    t, u, y = (np.asarray(v, float) for v in (t, u, y))
    fs = _sampling_rate(t)
    # df = fs / nperseg <= f_min / 2: f_min a few bins above DC; at least three segments
    nperseg = min(int(math.ceil(2 * fs / f_min - 1e-9)), len(t) // 2)
    f, S_uu = signal.welch(u, fs, window="hann", nperseg=nperseg)
    _, S_yy = signal.welch(y, fs, window="hann", nperseg=nperseg)
    _, S_uy = signal.csd(u, y, fs, window="hann", nperseg=nperseg)
    band = (f >= f_min * (1 - 1e-9)) & (f <= f_max * (1 + 1e-9))
    H = S_uy[band] / S_uu[band]
    return {
        "frequency_Hz": f[band].tolist(),
        "gain": np.abs(H).tolist(),
        "phase_deg": np.degrees(np.unwrap(np.angle(H))).tolist(),
        "coherence": (np.abs(S_uy[band]) ** 2 / (S_uu[band] * S_yy[band])).tolist(),
    }


def _sampling_rate(t) -> float:
    dt = (t[-1] - t[0]) / (len(t) - 1)
    if np.ptp(np.diff(t)) > 1e-6 * dt:
        raise ValueError("frequency_response: t is not uniformly sampled; resample it first")
    return 1 / dt


def bandwidth_minus3dB_Hz(freq, gain):
    """Lowest frequency where the gain is HALF_POWER of its value at freq[0]; None if never."""
    freq, gain = np.asarray(freq, float), np.asarray(gain, float)
    level = 20 * math.log10(HALF_POWER)
    dB = 20 * np.log10(gain / gain[0])
    below = np.flatnonzero(dB <= level)
    if not below.size:
        return None
    i = below[0]
    lf = np.log10(freq[i - 1:i + 1])
    return float(10 ** (lf[0] + (level - dB[i - 1]) / (dB[i] - dB[i - 1]) * (lf[1] - lf[0])))


def value_at(freq, values, f0):
    """values at f0, linear in frequency; None outside freq's range."""
    freq = np.asarray(freq, float)
    if not freq[0] <= f0 <= freq[-1]:
        return None
    return float(np.interp(f0, freq, np.asarray(values, float)))


def frequency_response_metrics(t, sw, r, ay, f_min=0.1, f_max=3.0) -> dict:
    """Yaw rate and lateral acceleration over steering-wheel angle (keys: module docstring)."""
    out = {}
    for name, y, gain_key in (("yaw_rate", r, "yaw_rate_gain_1_per_s"), ("ay", ay, "ay_gain_m_per_s2_per_rad")):
        h = frequency_response(t, sw, y, f_min, f_max)
        f, gain = h["frequency_Hz"], h["gain"]
        gain_1Hz = value_at(f, gain, 1.0)
        out.update({
            "frequency_Hz": f,                          # the same bins for both outputs
            gain_key: gain,
            f"{name}_phase_deg": h["phase_deg"],
            f"{name}_coherence": h["coherence"],
            f"{name}_bandwidth_Hz": bandwidth_minus3dB_Hz(f, gain),
            f"{name}_phase_at_1Hz_deg": value_at(f, h["phase_deg"], 1.0),
            f"{name}_gain_at_1Hz_over_steady": None if gain_1Hz is None else gain_1Hz / gain[0],
        })
    return out


# ---------------------------------------------------------------- steady-state circle (ISO 4138)

def steady_state_circle(sw, ay, T, speed, wheelbase, steering_ratio, ay_range_g=(0.05, 0.3)) -> dict:
    """ISO 4138 gradients over ay_range_g (definitions: module docstring)."""
    sw, ay, T = (np.asarray(v, float) for v in (sw, ay, T))
    used = (np.abs(ay) >= ay_range_g[0] * G) & (np.abs(ay) <= ay_range_g[1] * G)
    if np.count_nonzero(used) < 2 or np.ptp(ay[used]) == 0:
        raise ValueError(f"steady_state_circle: fewer than two distinct ay in {ay_range_g[0]:g}-{ay_range_g[1]:g} g")

    def per_g(y):
        """Least-squares slope of y against ay over the range, per g."""
        return float(np.polyfit(ay[used], y[used], 1)[0]) * G

    sw_gradient = per_g(sw)                                          # rad per g
    understeer = sw_gradient / steering_ratio - wheelbase / speed ** 2 * G
    return {
        "understeer_gradient_deg_per_g": math.degrees(understeer),
        "steering_wheel_angle_gradient_deg_per_g": math.degrees(sw_gradient),
        "torque_gradient_Nm_per_g": per_g(T),
        "ay_range_g": [float(v) for v in ay_range_g],
        "samples": int(np.count_nonzero(used)),
    }


# Published ranges of the weave metrics for passenger cars at about 100 km/h (docs/results.md,
# "Where Table 2 sits"): (low, high, typical or None, source).
PUBLISHED_RANGES = {
    "torque_gradient_at_0g_Nm_per_g": (7.0, 33.0, 20.0, "on-centre weave tests of passenger cars, as commonly quoted "
                                       "from K. D. Norman, SAE 840069 (1984), at 97 km/h"),
    "torque_at_0g_Nm": (1.0, 1.6, None, "the same weave tests"),
    "steering_sensitivity_g_per_100deg": (0.27, 1.42, None, "the same weave tests, at about 97 km/h"),
}
