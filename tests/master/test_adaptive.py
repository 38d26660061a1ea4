"""The error-controlled master (AdaptiveStepAlgorithm) on trivial FMUs with a closed form:
Sine (y = sin(w t)) into Integrator (x += H u over each step, u held)."""
import math

import numpy as np
import pytest

from cosim.master import (AdaptiveStepAlgorithm, Connection, Execution, FixedStepAlgorithm, Instance,
                          SystemStructure, TimeSeries, UserError)

from trivial_fmus import build

W = math.pi / 2             # 0.25 Hz
OUTPUT = 0.1                # the output interval; the largest step here too
TOL = 1e-2


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    variable = build(tmp_path_factory.mktemp("variable"), ["Sine", "Integrator"],
                     canHandleVariableCommunicationStepSize="true", canGetAndSetFMUstate="true")
    stateless = build(tmp_path_factory.mktemp("stateless"), ["Sine"],
                      canHandleVariableCommunicationStepSize="true", canGetAndSetFMUstate="false")
    fixed = build(tmp_path_factory.mktemp("fixed"), ["Sine"])
    return {**variable, "Stateless": stateless["Sine"], "Fixed": fixed["Sine"]}


def system(fmus, sine="Sine"):
    return SystemStructure({"sine": Instance("sine", fmus[sine], {"w": W}),
                            "integrator": Instance("integrator", fmus["Integrator"], {"x0": 0.0})},
                           (Connection(("sine", "y"), ("integrator", "u")),))


def run(fmus, sine="Sine", until=4.0, tol=TOL, eager=False):
    """eager: a controller that grows into steps it must reject (it never halves ahead)."""
    algorithm = AdaptiveStepAlgorithm(tol, max_step=OUTPUT, output_interval=OUTPUT, record_steps=True)
    if eager:
        algorithm.SHRINK, algorithm.GROW, algorithm.RISK = 1.0, 8.0, 0.0
    series = TimeSeries()
    result = Execution(system(fmus, sine), algorithm, OUTPUT, observers=[series]).run(until=until)
    assert result.status == "ok", result.message
    return algorithm, series.table(), result


def test_the_step_grows_where_the_sine_is_straight_and_shrinks_at_its_peaks(fmus):
    algorithm, _, _ = run(fmus)
    t, h, _ = np.array(algorithm.steps_taken).T
    phase = np.abs(np.sin(W * (t + h / 2)))
    assert h.max() == pytest.approx(OUTPUT) and h.min() >= algorithm.h * (1 - 1e-12)
    later = t > 0.5                                                   # after the start at the smallest step
    assert h[later & (phase > 0.95)].mean() < h[later & (phase < 0.3)].mean()
    assert len(set(np.round(h / algorithm.h).astype(int))) >= 4        # several rungs of the ladder used


def test_the_error_of_every_step_is_the_closed_form_defect(fmus):
    """err = |y(t+H) - line through y(t-Hp), y(t)| / peak so far / tol, recomputed from
    sin alone; every accepted step within the tolerance (or at the smallest step)."""
    algorithm, _, _ = run(fmus)
    steps = algorithm.steps_taken
    peak = 0.0
    for (t0, h0, _), (t1, h1, _), (t2, h2, err) in zip(steps, steps[1:], steps[2:]):
        y0, y1, y2 = math.sin(W * t1), math.sin(W * t2), math.sin(W * (t2 + h2))
        peak = max(peak, abs(math.sin(W * t1)), abs(y1))
        defect = abs(y2 - y1 - (y1 - y0) * h2 / h1) / max(peak, abs(y2))
        assert err == pytest.approx(defect / TOL, rel=1e-9, abs=1e-12)
        assert err <= 1.0 or h2 <= algorithm.h * (1 + 1e-12)


def test_rejected_steps_are_rolled_back_and_the_result_is_the_closed_form_of_the_accepted_ones(fmus):
    algorithm, table, result = run(fmus, until=5.0, eager=True)
    assert algorithm.rollback and algorithm.rejected > 0 and algorithm.restores == algorithm.rejected
    assert result.steps == algorithm.accepted + algorithm.rejected
    closed = sum(h * math.sin(W * t) for t, h, _ in algorithm.steps_taken)   # x += H u(t_k), u held
    assert table["integrator.x"][-1] == pytest.approx(closed, rel=1e-12, abs=1e-14)
    exact = (1 - math.cos(W * 5.0)) / W
    bound = sum(W * h * h / 2 for _, h, _ in algorithm.steps_taken)   # the left sum's error: |u'| <= W
    assert abs(table["integrator.x"][-1] - exact) <= bound


def test_outputs_are_recorded_on_the_output_points(fmus):
    algorithm, table, _ = run(fmus)
    times = np.asarray(table["time"])
    np.testing.assert_allclose(times, np.arange(len(times)) * OUTPUT, rtol=0, atol=1e-12)
    np.testing.assert_allclose(table["sine.y"], np.sin(W * times), atol=1e-12)
    assert sum(h for _, h, _ in algorithm.steps_taken) == pytest.approx(4.0)


def test_without_state_the_master_says_so_and_runs_without_rollback(fmus):
    algorithm, table, _ = run(fmus, sine="Stateless", eager=True)
    assert not algorithm.rollback and algorithm.rejected == 0
    assert "sine" in algorithm.notice and "rollback" in algorithm.notice
    kept = [i for i, (_, _, err) in enumerate(algorithm.steps_taken) if err > 1]
    for i in kept[:-1]:                                  # a step above the tolerance halves the next
        assert algorithm.steps_taken[i + 1][1] <= algorithm.steps_taken[i][1] / 2 * (1 + 1e-12)
    assert table["time"][-1] == pytest.approx(4.0)


def test_an_fmu_of_fixed_step_only_is_refused(fmus):
    algorithm = AdaptiveStepAlgorithm(TOL, OUTPUT, OUTPUT)
    with pytest.raises(UserError, match="canHandleVariableCommunicationStepSize"):
        Execution(system(fmus, "Fixed"), algorithm, OUTPUT).run(until=1.0)


def test_the_fixed_step_is_unchanged_by_the_adaptive_one(fmus):
    """The same system at a fixed step: the closed form of Euler with u held."""
    series = TimeSeries()
    result = Execution(system(fmus), FixedStepAlgorithm(0.01), OUTPUT, observers=[series]).run(until=1.0)
    assert result.steps == 100
    closed = sum(0.01 * math.sin(W * k * 0.01) for k in range(100))
    assert series.table()["integrator.x"][-1] == pytest.approx(closed, rel=1e-12, abs=1e-14)


class MidpointPrediction:
    """predict(t, buffers): each output's linear extrapolation from its last two samples to the
    midpoint of the coming step of h (what cancels the half-step lag of an input held over it)."""

    def __init__(self, h):
        self.h, self.last = h, None

    def __call__(self, t, buffers):
        now = [b[j] for b in buffers for j in range(len(b))]
        previous, self.last = self.last, now
        if previous is not None:
            for b in buffers:
                for j in range(len(b)):
                    b[j] = now[j] + (now[j] - previous[j]) / 2


def integrate_with_prediction(fmus, h, until=2.0):
    from cosim.master import algorithm as master_algorithm
    algorithm = FixedStepAlgorithm(h)
    plain_setup = algorithm.setup

    def setup(system_, slaves, manipulators):
        plain_setup(system_, slaves, manipulators)
        algorithm.exchange = master_algorithm._compile_exchange(system_, slaves, manipulators, MidpointPrediction(h))
    algorithm.setup = setup
    series = TimeSeries()
    result = Execution(system(fmus), algorithm, OUTPUT, observers=[series]).run(until=until)
    assert result.status == "ok", result.message
    return series.table()["integrator.x"][-1]


def test_an_input_prediction_reaches_the_inputs_and_the_midpoint_makes_a_held_input_second_order(fmus):
    """The exchange's predict hook (benchmarks/input_prediction.py measures it on dlc_80): the
    Integrator, which holds u over a step, integrates exactly the predicted samples (the closed
    form from sin alone), and the midpoint turns its first-order left sum into second order."""
    h, until = 0.01, 1.0                              # sin(W t) rises throughout: the left sum errs by ~h/2
    y = [math.sin(W * k * h) for k in range(int(round(until / h)))]
    predicted = [y[0]] + [b + (b - a) / 2 for a, b in zip(y, y[1:])]
    assert integrate_with_prediction(fmus, h, until) == pytest.approx(sum(h * p for p in predicted), rel=1e-12)
    exact = (1 - math.cos(W * until)) / W
    held = [abs(sum(s * math.sin(W * k * s) for k in range(int(round(until / s)))) - exact) for s in (h, h / 2)]
    midpoint = [abs(integrate_with_prediction(fmus, s, until) - exact) for s in (h, h / 2)]
    assert 1.8 < held[0] / held[1] < 2.2                 # held: first order
    assert 3.5 < midpoint[0] / midpoint[1] < 4.5         # predicted at the midpoint: second order
