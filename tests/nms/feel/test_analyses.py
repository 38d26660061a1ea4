"""The ISO steering-feel analyses (cosim/nms/feel/analyses.py) on synthetic signals with closed-form answers."""
import math

import numpy as np
import pytest
from scipy import optimize, signal

from cosim.nms.feel import analyses as feel
from cosim.nms.feel.analyses import G


def assert_plain(value):
    """JSON-able and no numpy scalars (np.float64 subclasses float, so json.dumps would pass it)."""
    if isinstance(value, dict):
        value = list(value.values())
    if isinstance(value, list):
        for item in value:
            assert_plain(item)
    else:
        assert value is None or type(value) in (float, int), f"{value!r} is a {type(value)}"


# ---------------------------------------------------------------- weave
# ay = A sin(wt), T = k ay + c cos(wt), sw = S sin(wt + phi): every loop is an ellipse, and on a
# branch y = P u +- Q sqrt(1 - u^2) (u = x / X, X the x amplitude). Its curvature y'' = Q / X^2
# biases the local line (window half width h = W X, samples one step d = X w dt apart):
#   the value at x0 by at most y'' h^2 / 2 = Q W^2 / 2: a relative W^2 / 2 of the half width Q;
#   the slope by y'' (p + q) / 2, the window's ends p, q missing -+h by up to d each: relative
#   at most (Q / (P X)) w dt / 2.
F, DT, W = 0.2, 0.01, 0.05
OMEGA = 2 * math.pi * F
A, K, C = 0.2 * G, 10.0 / G, 1.0            # ay amplitude 0.2 g; k in Nm per m/s2 = 10 Nm/g; c in Nm
S, PHI = math.radians(20.0), math.radians(10.0)
VALUE_REL = W ** 2 / 2


def slope_rel(Q, P_times_X):
    return abs(Q) / P_times_X * OMEGA * DT / 2


def weave_record(cycles=4.0, amplitude=A):
    t = np.linspace(0.0, cycles / F, int(round(cycles / F / DT)) + 1)
    ay = amplitude * np.sin(OMEGA * t)
    return t, S * np.sin(OMEGA * t + PHI), K * ay + C * np.cos(OMEGA * t), ay


def test_weave_metrics_are_those_of_the_ellipses():
    m = feel.weave(*weave_record(), frequency=F)
    R = math.hypot(K * A, C)                                  # T amplitude
    sw_slope = S * math.cos(PHI) / A                          # dsw/day where ay = 0 (rad per m/s2)
    on_centre_P, on_centre_Q = (K * A * math.cos(PHI) + C * math.sin(PHI)) / S, C * math.cos(PHI) - K * A * math.sin(PHI)
    assert m["torque_at_0g_Nm"] == pytest.approx(C, rel=VALUE_REL)
    assert m["torque_gradient_at_0g_Nm_per_g"] == pytest.approx(K * G, rel=slope_rel(C, K * A))   # Nm/(m/s2) * G
    assert m["ay_at_0Nm_g"] == pytest.approx(A * C / R / G, rel=VALUE_REL)   # k A sin + c cos = 0
    assert m["angle_hysteresis_at_0g_deg"] == pytest.approx(math.degrees(2 * S * math.sin(PHI)), rel=VALUE_REL)
    # (m/s2 per rad) / G * (100 deg in rad) = g per 100 deg
    assert m["steering_sensitivity_g_per_100deg"] == pytest.approx(
        1 / sw_slope / G * math.radians(100), rel=slope_rel(S * math.sin(PHI), sw_slope * A))
    assert m["on_centre_stiffness_Nm_per_deg"] == pytest.approx(
        on_centre_P * math.pi / 180, rel=slope_rel(on_centre_Q, on_centre_P * S))            # Nm/rad -> Nm/deg
    assert m["torque_at_0deg_Nm"] == pytest.approx(abs(on_centre_Q), rel=VALUE_REL)
    assert (m["ay_amplitude_g"], m["T_amplitude_Nm"]) == (pytest.approx(0.2), pytest.approx(R, rel=1e-4))
    assert m["sw_amplitude_deg"] == pytest.approx(20.0, rel=1e-4)   # sampled peaks: 1 - cos(w dt / 2) < 1e-4
    assert m["cycles_used"] == 3
    assert_plain(m)


def test_weave_at_0p1g_uses_both_branches_and_both_signs():
    m = feel.weave(*weave_record(), frequency=F)
    a1 = 0.1 * G / A                                          # sin(wt) at 0.1 g
    # per branch, y'' = c / (A^2 (1 - a1^2)^1.5) and the x step is A w cos(wt) dt
    value_bound = C * W ** 2 / (2 * (1 - a1 ** 2) ** 1.5)
    slope_bound = C * OMEGA * DT / (2 * A * (1 - a1 ** 2))
    assert m["torque_at_0p1g_Nm"] == pytest.approx(K * 0.1 * G, abs=value_bound)     # the c cos terms cancel
    assert m["torque_gradient_at_0p1g_Nm_per_g"] == pytest.approx(K * G, abs=slope_bound * G)
    low = feel.weave(*weave_record(amplitude=0.08 * G), frequency=F)
    assert low["torque_at_0p1g_Nm"] is None and low["torque_gradient_at_0p1g_Nm_per_g"] is None
    assert low["torque_at_0g_Nm"] == pytest.approx(C, rel=VALUE_REL)


def test_weave_uses_only_the_last_whole_cycles():
    t, sw, T, ay = weave_record()
    fade = np.clip(1 - t * F, 0, None) ** 2                 # in the first cycle only, smooth at its end
    T_transient, ay_transient = T + 0.8 * fade, ay * (1 + 0.5 * fade)
    settled = feel.weave(t, sw, T, ay, frequency=F)
    assert feel.weave(t, sw, T_transient, ay_transient, frequency=F) == pytest.approx(settled, rel=1e-12)
    with_transient = feel.weave(t, sw, T_transient, ay_transient, frequency=F, cycles=4)
    assert with_transient["torque_at_0g_Nm"] != pytest.approx(settled["torque_at_0g_Nm"], rel=0.01)


def test_weave_refuses_a_record_shorter_than_the_cycles():
    with pytest.raises(ValueError, match=r"3 whole cycles at 0.2 Hz need 15 s.*holds 12\.5 s"):
        feel.weave(*weave_record(cycles=2.5), frequency=F)
    assert feel.weave(*weave_record(cycles=3.0), frequency=F)["cycles_used"] == 3


# ---------------------------------------------------------------- step steer
STEP_DT, T0 = 1e-3, 1.0
SW_STEP = math.radians(30.0)
GAIN, SPEED = 0.4, 20.0                                     # (rad/s)/rad; ay = v r


def ramp_step_record(sign=1.0, tau=0.2, ramp=0.1, end=6.0):
    """sw ramps linearly over `ramp` centred on T0 (t50 = T0); r: the exact first-order lag response."""
    t = np.arange(0.0, end, STEP_DT)
    a, b = T0 - ramp / 2, T0 + ramp / 2
    x = np.clip((t - a) / ramp, 0, 1)
    during = x - tau / ramp * (1 - np.exp(-np.clip(t - a, 0, None) / tau))
    after = 1 - np.exp(-(t - T0) / tau) * math.sinh(ramp / (2 * tau)) / (ramp / (2 * tau))
    response = np.where(t < b, during, after)
    return t, sign * SW_STEP * x, sign * GAIN * SW_STEP * response


def test_first_order_step_response_time_and_no_overshoot():
    t, sw, r = ramp_step_record()
    tau, ramp = 0.2, 0.1
    x = ramp / (2 * tau)
    m = feel.step_response(t, sw, r, ay=SPEED * r)
    # 1 - exp(-(t - T0) / tau) sinh(x) / x = 0.9. Linear interpolation between samples errs in
    # time by at most |y'' / y'| dt^2 / 8, here (0.1 / tau^2) / (0.1 / tau): dt^2 / (8 tau)
    expected = tau * math.log(10 * math.sinh(x) / x)
    assert m["response_time_s"] == pytest.approx(expected, abs=STEP_DT ** 2 / (8 * tau))
    assert m["ay_response_time_s"] == pytest.approx(expected, abs=STEP_DT ** 2 / (8 * tau))
    # the last second's mean lies within exp(-4 s / tau) of the final value
    assert m["steady_yaw_rate_gain_1_per_s"] == pytest.approx(GAIN, rel=1e-8)
    assert m["steady_yaw_rate_gain_deg_s_per_100deg"] == pytest.approx(100 * GAIN, rel=1e-8)
    assert m["steady_ay_g"] == pytest.approx(SPEED * GAIN * SW_STEP / G, rel=1e-8)
    assert (m["peak_response_time_s"], m["overshoot_pct"]) == (None, 0.0)
    assert_plain(m)


def second_order_record(sign=1.0, zeta=0.4, fn=1.2, end=7.0):
    """An instantaneous steering step half way between two samples (t50 interpolates to it)."""
    t = np.arange(0.0, end, STEP_DT)
    t_step = T0 + STEP_DT / 2
    wn = 2 * math.pi * fn
    wd = wn * math.sqrt(1 - zeta ** 2)
    s = np.clip(t - t_step, 0, None)
    response = 1 - np.exp(-zeta * wn * s) * (np.cos(wd * s) + zeta / math.sqrt(1 - zeta ** 2) * np.sin(wd * s))
    return t, sign * SW_STEP * (t > t_step), sign * GAIN * SW_STEP * response, (zeta, wn, wd)


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_second_order_step_overshoot_and_peak_time(sign):
    t, sw, r, (zeta, wn, wd) = second_order_record(sign)
    m = feel.step_response(t, sw, r)
    y = lambda s: 1 - math.exp(-zeta * wn * s) * (math.cos(wd * s) + zeta / math.sqrt(1 - zeta ** 2) * math.sin(wd * s))
    # the samples lie dt/2 off the step, so the sampled peak is within dt/2 of the true one; there
    # the response is flat, so its value errs by at most y''(peak) (dt/2)^2 / 2 < wn^2 dt^2 / 8
    assert m["peak_response_time_s"] == pytest.approx(math.pi / wd, abs=STEP_DT / 2 + 1e-12)
    overshoot = math.exp(-zeta * math.pi / math.sqrt(1 - zeta ** 2))
    assert m["overshoot_pct"] == pytest.approx(100 * overshoot, abs=100 * wn ** 2 * STEP_DT ** 2 / 8)
    s90, h = optimize.brentq(lambda s: y(s) - 0.9, 1e-6, math.pi / wd), 1e-5
    curvature_over_slope = abs((y(s90 + h) - 2 * y(s90) + y(s90 - h)) / h ** 2 / ((y(s90 + h) - y(s90 - h)) / (2 * h)))
    assert m["response_time_s"] == pytest.approx(s90, abs=curvature_over_slope * STEP_DT ** 2 / 8)  # as above
    assert m["steady_yaw_rate_gain_1_per_s"] == pytest.approx(GAIN, rel=1e-6)    # decay e^-(zeta wn 5 s) < 1e-6
    assert_plain(m)


def test_negative_steps_give_the_same_times():
    up, down = feel.step_response(*ramp_step_record(1.0)), feel.step_response(*ramp_step_record(-1.0))
    assert down == up                       # every time is of the response over its steady value


def test_step_response_refuses_a_record_that_ends_before_one_settled_second():
    t, sw, r = ramp_step_record(tau=0.5, end=T0 + 1.5)          # 2 % reached 0.5 ln 50 = 2 s after the step
    with pytest.raises(ValueError, match="yaw rate .* settled at least 1 s"):
        feel.step_response(t, sw, r)


# ---------------------------------------------------------------- frequency response
FS, FC = 100.0, 1.0


def first_order_lag():
    """Tustin discretisation prewarped at FC: the discrete lag's -3 dB point is FC exactly."""
    wa = 2 * FS * math.tan(math.pi * FC / FS)
    return signal.bilinear([1.0], [1 / wa, 1.0], FS)


def second_order_lag(fn=1.5, zeta=0.3):
    wn = 2 * math.pi * fn
    return signal.bilinear([wn ** 2], [1.0, 2 * zeta * wn, wn ** 2], FS)


def exact(system, f):
    """The discrete system's own frequency response: the truth for its sampled input and output."""
    return signal.freqz(*system, [f], fs=FS)[1][0]


def log_sweep(duration, f_from=0.05, f_to=5.0):
    t = np.arange(0.0, duration, 1 / FS)
    return t, signal.chirp(t, f_from, duration, f_to, method="logarithmic", phi=-90)


def band_limited_noise(duration, seed=1):
    t = np.arange(0.0, duration, 1 / FS)
    white = np.random.default_rng(seed).standard_normal(len(t))
    return t, signal.filtfilt(*signal.butter(4, 5.0, fs=FS), white)


def dlnH_domega(system, f, df=1e-4):
    return np.log(exact(system, f + df) / exact(system, f - df)) / (2 * math.pi * 2 * df)


def sweep_bound(system, f, segment):
    """A Hann segment holds the response to input from before it. To first order in the system's
    memory this adds j dlnH/domega sum(w w') / sum(w^2) at the time the sweep passes f; for
    half-overlapping Hann windows that ratio is at most pi / segment. A sweep that passes f within
    one segment comes close to it (100 s from 0.05 to 5 Hz, 40 s segments: 70 % of it at 1 Hz);
    the slower sweeps here stay well below, as the ripple of sum(w^2) averages out."""
    return math.pi / segment * abs(dlnH_domega(system, f))


def random_bound(system, f, segment, duration, coherence):
    """Random input: the windows' autocorrelation 1 - (2 pi^2 / 3)(tau / T)^2 gives a bias of
    (2 pi^2 / 3) |H''/H| / T^2, and the part of the output incoherent with the input a random error
    of std sqrt((1 - g2) / (2 n g2)) (Bendat & Piersol) in gain (relative) and phase (rad), n the
    number of non-overlapping segments (conservative for half-overlapping ones): bias + 3 std."""
    d = 1e-3
    H2 = (exact(system, f + d) - 2 * exact(system, f) + exact(system, f - d)) / (2 * math.pi * d) ** 2
    bias = 2 * math.pi ** 2 / 3 * abs(H2 / exact(system, f)) / segment ** 2
    return bias + 3 * math.sqrt((1 - coherence) / (2 * (duration / segment) * coherence))


def at_1Hz(h):
    i = h["frequency_Hz"].index(1.0)
    return h["gain"][i], math.radians(h["phase_deg"][i]), h["coherence"][i]


@pytest.mark.parametrize("system", [first_order_lag(), second_order_lag()], ids=["first_order", "second_order"])
def test_sweep_gain_and_phase_at_1Hz(system):
    t, u = log_sweep(200.0)
    h = feel.frequency_response(t, u, signal.lfilter(*system, u))        # segments 2 / f_min = 20 s
    assert h["frequency_Hz"][0] == pytest.approx(0.1) and h["frequency_Hz"][-1] == pytest.approx(3.0)
    gain, phase, _ = at_1Hz(h)
    H, tol = exact(system, 1.0), sweep_bound(system, 1.0, 20.0)
    assert gain == pytest.approx(abs(H), rel=tol)
    assert phase == pytest.approx(np.angle(H), abs=tol)
    assert all(p < 0 for p in h["phase_deg"])                           # a lag
    assert_plain(h)


@pytest.mark.parametrize("system", [first_order_lag(), second_order_lag()], ids=["first_order", "second_order"])
def test_random_input_gain_and_phase_at_1Hz(system):
    t, u = band_limited_noise(400.0)
    h = feel.frequency_response(t, u, signal.lfilter(*system, u))
    gain, phase, coherence = at_1Hz(h)
    H, tol = exact(system, 1.0), random_bound(system, 1.0, 20.0, 400.0, coherence)
    assert gain == pytest.approx(abs(H), rel=tol)
    assert phase == pytest.approx(np.angle(H), abs=tol)


def test_bandwidth_of_a_first_order_lag_is_its_corner_frequency():
    f = np.geomspace(0.02, 10.0, 500)
    gain = 1 / np.abs(1 + 1j * f / FC)
    # half of the gain^2 at f[0]: (f / fc)^2 = 1 + 2 (f0 / fc)^2. Linear interpolation of dB in
    # log10 f errs by |dB''| dl^2 / 8 = 23 dB * (0.0054)^2 / 8 = 8e-5 dB; over the slope of 10 dB
    # per decade that is 8e-6 decades, 2e-5 in f
    assert feel.bandwidth_minus3dB_Hz(f, gain) == pytest.approx(FC * math.sqrt(1 + 2 * (0.02 / FC) ** 2), rel=2e-5)
    assert feel.bandwidth_minus3dB_Hz(f, np.ones_like(f)) is None


def prewarped_lag_bandwidth(f0):
    """Half of the prewarped lag's gain^2 at f0: tan(pi f / fs) = tan(pi fc / fs) sqrt(1 + 2 r0^2)."""
    r0 = math.tan(math.pi * f0 / FS) / math.tan(math.pi * FC / FS)
    return math.atan(math.tan(math.pi * FC / FS) * math.sqrt(1 + 2 * r0 ** 2)) / (math.pi / FS)


def bandwidth_tolerance(system, f_bw, f0, segment):
    """Relative gain errors e at f_bw and at f0 move the -3 dB point by (e(f_bw) + e(f0)) over the
    log gain's slope |dln|H| / dln f| there (1/2 for a first-order lag at its corner); the dB
    interpolation between bins <= 0.05 Hz apart adds < 5e-4 (as above, at these corners)."""
    slope = abs(np.log(abs(exact(system, f_bw * 1.001) / exact(system, f_bw / 1.001)))) / (2 * math.log(1.001))
    return (sweep_bound(system, f_bw, segment) + sweep_bound(system, f0, segment)) / slope + 5e-4


def test_bandwidth_estimated_from_a_sweep():
    system = first_order_lag()
    t, u = log_sweep(1000.0, f_from=0.01)
    h = feel.frequency_response(t, u, signal.lfilter(*system, u), f_min=0.02)      # segments 100 s
    f0 = h["frequency_Hz"][0]
    expected = prewarped_lag_bandwidth(f0)                      # FC (1 + 4e-4): the reference at f0
    assert feel.bandwidth_minus3dB_Hz(h["frequency_Hz"], h["gain"]) == pytest.approx(
        expected, rel=bandwidth_tolerance(system, expected, f0, 100.0))


def test_value_at_interpolates_and_does_not_extrapolate():
    assert feel.value_at([0.5, 1.5], [-10.0, -30.0], 1.0) == -20.0
    assert type(feel.value_at(np.array([0.5, 1.5]), np.array([-10.0, -30.0]), 1.0)) is float
    assert feel.value_at([0.5, 1.5], [-10.0, -30.0], 2.0) is None


def test_frequency_response_metrics_of_yaw_rate_and_ay():
    t, sw = log_sweep(200.0)
    yaw, lateral = first_order_lag(), second_order_lag()
    r, ay = GAIN * signal.lfilter(*yaw, sw), SPEED * GAIN * signal.lfilter(*lateral, sw)
    m = feel.frequency_response_metrics(t, sw, r, ay)
    f0 = m["frequency_Hz"][0]
    for name, system, gain_key, scale in (("yaw_rate", yaw, "yaw_rate_gain_1_per_s", GAIN),
                                          ("ay", lateral, "ay_gain_m_per_s2_per_rad", SPEED * GAIN)):
        tol = sweep_bound(system, 1.0, 20.0)
        assert m[f"{name}_phase_at_1Hz_deg"] == pytest.approx(math.degrees(np.angle(exact(system, 1.0))),
                                                              abs=math.degrees(tol))
        ratio = abs(exact(system, 1.0) / exact(system, f0))
        assert m[f"{name}_gain_at_1Hz_over_steady"] == pytest.approx(ratio, rel=tol + sweep_bound(system, f0, 20.0))
        assert m[gain_key][0] == pytest.approx(scale * abs(exact(system, f0)), rel=sweep_bound(system, f0, 20.0))
        assert len(m[f"{name}_coherence"]) == len(m["frequency_Hz"])
    yaw_bw = prewarped_lag_bandwidth(f0)
    assert m["yaw_rate_bandwidth_Hz"] == pytest.approx(yaw_bw, rel=bandwidth_tolerance(yaw, yaw_bw, f0, 20.0))
    # the resonant lag's gain rises to its peak and falls to 1/sqrt(2) of its value at f0 beyond it
    ay_bw = optimize.brentq(lambda f: abs(exact(lateral, f) / exact(lateral, f0)) - feel.HALF_POWER, 1.5, 3.0)
    assert m["ay_bandwidth_Hz"] == pytest.approx(ay_bw, rel=bandwidth_tolerance(lateral, ay_bw, f0, 20.0))
    assert_plain(m)


# ---------------------------------------------------------------- steady-state circle
def test_understeer_gradient_from_a_slow_ay_ramp():
    L, v, ratio = 2.7, 20.0, 16.0
    K_deg_per_g = 2.0
    ay = np.linspace(0.0, 0.4 * G, 4001)
    delta = (L / v ** 2 + math.radians(K_deg_per_g) / G) * ay        # K in rad per m/s2
    T = 0.5 + 3.0 / G * ay                                           # 3 Nm per g
    for sign in (1.0, -1.0):                                         # either turn direction
        m = feel.steady_state_circle(sign * ratio * delta, sign * ay, sign * T, v, L, ratio)
        assert m["understeer_gradient_deg_per_g"] == pytest.approx(K_deg_per_g, abs=1e-9)
        assert m["steering_wheel_angle_gradient_deg_per_g"] == pytest.approx(
            math.degrees(ratio * (L / v ** 2 * G + math.radians(K_deg_per_g))), rel=1e-12)
        assert m["torque_gradient_Nm_per_g"] == pytest.approx(3.0, rel=1e-12)
        assert m["ay_range_g"] == [0.05, 0.3]
        assert m["samples"] == np.count_nonzero((ay >= 0.05 * G) & (ay <= 0.3 * G))
        assert_plain(m)
    with pytest.raises(ValueError, match="0.05-0.3 g"):
        feel.steady_state_circle(delta, 0.01 * ay, T, v, L, ratio)
