"""The input shapes (nms_models/signals.py) against their closed forms."""

import pytest

from nms_models.signals import make_shape


def test_smooth_step_starts_ends_and_passes_half_way_at_its_middle():
    f = make_shape("smooth_step", {"start": 1.0, "duration": 0.5, "amplitude": 2.0})
    assert (f(0.9), f(1.25), f(1.5), f(9.0)) == (0.0, pytest.approx(1.0, abs=1e-12), 2.0, 2.0)


def test_pulse_has_its_plateau_between_the_edges_and_is_zero_outside():
    f = make_shape("pulse", {"start": 1.0, "duration": 1.0, "edge": 0.1, "amplitude": 5000.0})
    assert f(0.99) == 0.0 and f(2.01) == 0.0
    assert f(1.1) == 5000.0 and f(1.5) == 5000.0 and f(1.9) == 5000.0
    assert f(1.05) == pytest.approx(2500.0) and f(1.95) == pytest.approx(2500.0)


def test_sine_is_windowed_and_table_interpolates_linearly():
    s = make_shape("sine", {"start": 1.0, "stop": 3.0, "frequency": 8.0, "amplitude": 2.0})
    assert s(0.5) == 0.0 and s(3.5) == 0.0
    assert s(1.0 + 1 / 32) == pytest.approx(2.0) and s(1.0 + 3 / 32) == pytest.approx(-2.0)
    t = make_shape("table", {"time": [0.0, 1.0, 3.0], "value": [0.0, 2.0, -2.0]})
    assert (t(0.5), t(2.0), t(5.0)) == (pytest.approx(1.0), pytest.approx(0.0), -2.0)
    assert make_shape("constant", {"amplitude": 0.3})(123.0) == 0.3


# -- the SignalSource FMU's parameters: a shape's fields to and from them ------------------------------
from nms_models.signals import (NO_STOP, SOURCE, SWEEP_TAPER, TABLE_POINTS,  # noqa: E402
                                communication_time, source_fields, source_parameters)

EVERY_SHAPE = [
    ("smooth_step", {"start": 1.0, "duration": 0.3, "amplitude": 0.4}),
    ("pulse", {"start": 1.0, "duration": 1.0, "edge": 0.1, "amplitude": 5000.0}),
    ("sine", {"start": 1.0, "stop": 3.0, "frequency": 8.0, "amplitude": 2.0}),
    ("sine", {"start": 0.0, "frequency": 0.2, "amplitude": 0.2, "taper": 2.0, "phase": 0.3}),
    ("sweep", {"start": 2.0, "stop": 12.0, "f_start": 0.1, "f_stop": 3.0, "amplitude": 0.1}),
    ("sweep", {"start": 2.0, "stop": 12.0, "f_start": 0.1, "f_stop": 3.0, "amplitude": 0.1, "taper": 1.5}),
    ("table", {"time": [0.0, 5.0, 65.0, 66.0], "value": [0.0, 0.0, 0.8, 0.8]}),
    ("constant", {"amplitude": 0.3}),
]


@pytest.mark.parametrize("shape, fields", EVERY_SHAPE)
def test_a_shape_through_the_source_parameters_is_the_same_function_bit_for_bit(shape, fields):
    values = {name: p.value for name, p in SOURCE.items()} | {"points": 0}    # the FMU's defaults
    values.update(source_parameters(shape, fields))
    again = make_shape(shape, source_fields(shape, values))
    f = make_shape(shape, fields)
    times = [k * 1e-3 for k in range(0, 15000, 7)] + [70.0, 1e6]
    assert [again(t) for t in times] == [f(t) for t in times]
    assert any(f(t) != 0.0 for t in times)


def test_absent_optional_fields_take_the_defaults_make_shape_gives_them():
    sine = source_fields("sine", {name: p.value for name, p in SOURCE.items()})
    assert "taper" not in sine and sine["stop"] == NO_STOP and sine["phase"] == 0.0
    sweep = dict(source_parameters("sweep", EVERY_SHAPE[4][1]))
    assert "taper" not in sweep                    # the FMU's taper 0 = none given: SWEEP_TAPER
    assert source_fields("sweep", {**{n: p.value for n, p in SOURCE.items()}, **sweep}).get("taper", SWEEP_TAPER) \
        == SWEEP_TAPER


def test_a_table_longer_than_a_source_carries_is_refused():
    n = TABLE_POINTS + 1
    with pytest.raises(ValueError, match=f"{n} points"):
        source_parameters("table", {"time": list(map(float, range(n))), "value": [0.0] * n})


def test_communication_time_is_the_masters_k_h_exactly_and_other_hosts_are_snapped_to_it():
    h = 1e-3
    assert all(communication_time((k - 1) * h, h, h) == k * h for k in range(1, 20001))
    t = 0.0
    for k in range(1, 100_001):                    # a host that sums t += h (FMPy) drifts ...
        assert communication_time(t, h, h) == k * h    # ... the source does not
        t += h
    assert abs(t - 100.0) > 1e-11                  # at 100 s: 1.1e-10 s off
    ns = [k * 1_000_000 for k in range(7001)]      # libcosim: nanoseconds, steps t_k+1 - t_k in s
    steps = [b * 1e-9 - a * 1e-9 for a, b in zip(ns, ns[1:])]
    assert len(set(steps)) > 1                     # they jitter
    assert all(communication_time(a * 1e-9, s, steps[0]) == (k + 1) * h for k, (a, s) in enumerate(zip(ns, steps)))
    assert communication_time(1.0, 0.0125, h) == 1.0125     # a changed step: t + h when off the grid
    assert communication_time(0.3, 0.7e-3, h) == 0.3 + 0.7e-3
