"""The numerics of a scenario: the stable step, the output interval, the size of the run."""
import pytest

from cosim.nms import scenarios
from cosim.nms.scenarios import Scenario
from cosim.runner import limits


def test_the_defaults(load_text):
    n = load_text().numerics
    assert (n.step, n.output_interval, n.allow_large, n.max_stable_step) == \
        (scenarios.DEFAULT_STEP, 0.01, False, scenarios.MAX_STABLE_STEP)


def test_a_step_above_the_stable_limit_is_blamed_where_it_was_set(scenario_file, refused):
    too_long = scenarios.MAX_STABLE_STEP * 2
    path = scenario_file(f"step = {too_long}\noutput_interval = 0.1\n")
    err = refused(Scenario.load, str(path))
    assert (err.where, err.field) == (str(path), "scenario.step") and "exceeds the largest stable step" in err.problem
    err = refused(Scenario.load, str(scenario_file("output_interval = 0.1\n")), step=too_long)
    assert (err.where, err.field) == ("--step", "step")
    err = refused(Scenario.load, str(scenario_file("output_interval = 0.1\n")), [f"scenario.step={too_long}"])
    assert (err.where, err.field) == ("--set", "scenario.step")


def test_an_output_interval_below_the_step(scenario_file, refused):
    path = scenario_file("step = 0.001\noutput_interval = 0.0005\n")
    err = refused(Scenario.load, str(path))          # both from the file: the step is named
    assert (err.where, err.field) == (str(path), "scenario.step")
    assert err.problem == "output interval 0.0005 s is shorter than the macro step 0.001 s"
    err = refused(Scenario.load, str(scenario_file("step = 0.001\n")), ["scenario.output_interval=0.0005"])
    assert (err.where, err.field) == ("--set", "scenario.output_interval")
    err = refused(Scenario.load, str(scenario_file()), output_interval=0.0005)
    assert (err.where, err.field) == ("--output-interval", "output_interval")
    # the file's interval and a longer --step: the step is to blame
    err = refused(Scenario.load, str(scenario_file("output_interval = 0.001\nstep = 0.001\n")), ["scenario.step=0.002"])
    assert (err.where, err.field) == ("--set", "scenario.step")


@pytest.mark.parametrize("key", ["step", "output_interval"])
def test_non_positive_times(scenario_file, refused, key):
    err = refused(Scenario.load, str(scenario_file(f"{key} = 0\n")))
    assert err.field == f"scenario.{key}" and err.problem == "must be > 0 s, got 0"


def test_the_estimate_counts_steps_rows_and_bytes(load_text):
    sc = load_text(step=0.0005, output_interval=0.001)
    e = scenarios.estimate(sc)
    assert e == limits.estimate(1.0, 0.0005, 0.001, 40) and e["steps"] == 2000 and e["rows"] == 1001


def test_a_too_large_run_is_refused_unless_allowed(scenario_file, refused):
    path = str(scenario_file())
    err = refused(Scenario.load, path, ["scenario.duration=1e5"])
    assert (err.where, err.field) == ("--set", "scenario.duration")
    assert err.problem.startswith("run too large: 1e+08 macro steps exceed 1e+07") and "--allow-large" in err.fix
    sc = Scenario.load(path, ["scenario.duration=1e5"], allow_large=True)
    assert sc.numerics.allow_large and scenarios.estimate(sc)["rows"] == 10_000_001


def test_a_step_below_the_minimum_is_blamed_on_the_step(scenario_file, refused):
    err = refused(Scenario.load, str(scenario_file(duration=1e-3)), step=1e-7)
    assert (err.where, err.field) == ("--step", "scenario.step") and "below 1e-06 s" in err.problem


def test_an_uncountable_run_is_refused_even_when_allowed(scenario_file, refused):
    err = refused(Scenario.load, str(scenario_file()), ["scenario.duration=1e306"], allow_large=True)
    assert err.field == "scenario.duration" and err.problem.endswith("macro steps cannot be counted exactly")


def test_the_one_size_check_of_limits():
    ok = limits.assess(7.0, 1e-3, 0.01, 40)
    assert ok.countable and ok.problems == [] and ok.size == limits.estimate(7.0, 1e-3, 0.01, 40)
    big = limits.assess(1e5, 1e-3, 0.01, 40)
    assert big.problems == limits.problems(big.size, 1e-3) and limits.assess(1e5, 1e-3, 0.01, 40, True).problems == []
    assert not limits.assess(1e306, 1e-3, 0.01, 40, True).countable
