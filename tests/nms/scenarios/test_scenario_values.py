"""Parameter values, inputs, calibration and --set, checked the same from the file and --set."""
import pytest

from nms_models import parameters
from nms_models.driver import CHOICES, INTERNAL_COPY

from cosim.nms.scenarios import Scenario
from nms_models.signals import SHAPE_FIELDS

BOUNDED = {name: p for name, p in parameters.BY_NAME.items() if p.min is not None or p.max is not None}
INSTANCE_OF = {**{k: "vehicle" for k in parameters.VEHICLE}, **{k: "steering" for k in parameters.STEERING},
               **{k: "driver" for k in (*parameters.DRIVER, *parameters.PREVIEW, *INTERNAL_COPY)}}


def test_the_bounds_of_the_table_are_physics_narrowed_to_the_plausible():
    """Interpretations C9 and C10: every parameter has a finite plausible range [min, max] inside
    its physical bounds (positive, non-negative, a level, E <= 1, at least one stage)."""
    positive = {"vx", "m", "Iz", "a", "b", "J_s", "m_r", "r_swr", "i_sw", "e", "J_arm", "T_limit", "f_act",
                "f_butterworth", "tau_visual", "tau_proprio", "K_cont", "beta_act", "vehicle_length",
                "tau_assist", "a_presl_column", "x_presl_rack"}
    non_negative = {"b_sw", "k_s", "b_s", "b_r", "K_assist", "C_f", "C_r", "T_prev", "tau_spin",
                    "tau_gto", "tau_corr", "B_cont", "pac_B", "pac_C", "pac_D", "vehicle_width", "K_gto",
                    "K_int_relax", "B_int_relax", "K_int_tensed", "B_int_tensed", "K_p_relax", "K_v_relax",
                    "K_p_tensed", "K_v_tensed", "P_corr", "I_corr", "D_corr", "K_brain_original",
                    "K_servo", "B_servo", "P_y", "P_psi",
                    "J_motor", "K_boost_high", "T_boost_knee", "v_boost", "T_fric_column", "F_fric_rack"}
    assert set(BOUNDED) == set(parameters.BY_NAME)
    for name, p in BOUNDED.items():
        assert p.min is not None and p.max is not None and p.min < p.max and not p.min_exclusive, name
    assert {k for k, p in BOUNDED.items() if p.min > 0} == positive | {"n_visual_stages"}
    assert {k for k, p in BOUNDED.items() if p.min == 0 and p.max != 1} == non_negative
    assert {k for k, p in BOUNDED.items() if (p.min, p.max) == (0, 1)} == {"u_cc", "u_spin"}
    assert BOUNDED["pac_E"].max == 1 and BOUNDED["n_visual_stages"].min == 1
    assert BOUNDED["road_x_start"].min < 0 < BOUNDED["road_x_start"].max
    # the ranges the issue names: a car of 1 kg to 1e5 kg, up to 100 m/s; no preview gain of 1e300
    assert (BOUNDED["m"].min, BOUNDED["m"].max, BOUNDED["vx"].max) == (1, 1e5, 100)
    assert not BOUNDED["P_psi"].admits(1e300) and not BOUNDED["m"].admits(1e-300)


def test_every_default_lies_within_its_bounds():
    for name, p in BOUNDED.items():
        assert p.min is None or (p.value > p.min if p.min_exclusive else p.value >= p.min), name
        assert p.max is None or p.value <= p.max, name
        assert p.admits(p.value), name


def _bad_values(p):
    """(value, the problem, the fix) below and above a table entry's range."""
    if (p.min, p.max) == (0, 1):
        yield -0.5, "must be in [0, 1], got -0.5", "give a level from 0 to 1"
        yield 1.5, "must be in [0, 1], got 1.5", "give a level from 0 to 1"
        return
    unit = "" if p.unit == "1" else f" {p.unit}"
    fix = (f"give a value from {p.min:g} to {p.max:g}{unit} (outside it lies no car, steering system or driver: "
           "docs/interpretations.md C10)")
    for value in (p.min / 2 if p.min > 0 else p.min - 1, p.max * 2 if p.max > 0 else p.max + 1):
        yield value, f"must be in {p.range_text()}{unit}, got {value:g}", fix


CASES = [(name, value, problem, fix) for name, p in {**BOUNDED, "im_m": INTERNAL_COPY["im_m"]}.items()
         for value, problem, fix in _bad_values(p)]


@pytest.mark.parametrize("name, value, problem, fix", CASES, ids=[f"{c[0]}={c[1]}" for c in CASES])
def test_each_bound_of_the_table_is_checked_in_the_file_and_in_set(scenario_file, refused, name, value,
                                                                    problem, fix):
    inst = INSTANCE_OF[name]
    path = scenario_file(f"[{inst}]\n{name} = {value}\n")
    err = refused(Scenario.load, str(path))
    assert (err.where, err.field, err.problem, err.fix) == (str(path), f"{inst}.{name}", problem, fix)
    err = refused(Scenario.load, str(scenario_file()), [f"{inst}.{name}={value}"])
    assert (err.where, err.field, err.problem) == ("--set", f"{inst}.{name}", problem)


@pytest.mark.parametrize("name, value", [("u_cc", 0.0), ("u_cc", 1.0), ("b_r", 0.0), ("pac_E", -3.0),
                                         ("u_spin", 1.0), ("n_visual_stages", 1.0), ("road_x_start", -5.0),
                                         ("m", 1.0), ("m", 1e5), ("vx", 100.0), ("n_visual_stages", 50.0),
                                         ("P_psi", 1000.0)])
def test_values_on_or_without_a_bound_pass(load_text, name, value):
    inst = INSTANCE_OF[name]
    assert load_text(f"[{inst}]\n{name} = {value}\n").parameters.values[inst][name] == value


@pytest.mark.parametrize("text, field, problem", [
    ("[driver]\nT_limit = nan\n", "driver.T_limit", "must be finite"),
    ("[driver]\nP_y = [1, 2]\n", "driver.P_y", "expected a number, boolean or string"),
])
def test_bad_parameter_values(scenario_file, refused, text, field, problem):
    err = refused(Scenario.load, str(scenario_file(text)))
    assert err.field == field and problem in err.problem


def test_an_instance_must_be_a_table(scenario_file, refused):
    err = refused(Scenario.load, str(scenario_file(top="driver = 3\n")))
    assert (err.field, err.problem) == ("driver", "must be a table of parameter values")


@pytest.mark.parametrize("inst, key", [("driver", k) for k, c in CHOICES.items() if c[1]] + [("vehicle", "tyre_model")])
def test_every_string_choice_is_checked_with_did_you_mean(scenario_file, refused, inst, key):
    allowed = dict(CHOICES)[key][1] if inst == "driver" else ("linear", "pacejka")
    good = allowed[0]
    assert Scenario.load(str(scenario_file(f'[{inst}]\n{key} = "{good}"\n'))).parameters.values[inst][key] == good
    err = refused(Scenario.load, str(scenario_file(f'[{inst}]\n{key} = "{good}x"\n')))
    assert err.field == f"{inst}.{key}" and "is not one of" in err.problem and f"did you mean '{good}'?" == err.fix


GOOD_SHAPES = {
    "smooth_step": "start = 0.5\nduration = 0.2\namplitude = 1.0\n",
    "pulse": "start = 0.5\nduration = 0.3\nedge = 0.05\namplitude = 1.0\n",
    "sine": "start = 0.0\nfrequency = 1.0\namplitude = 1.0\n",
    "sweep": "start = 0.0\nstop = 1.0\nf_start = 0.2\nf_stop = 2.0\namplitude = 1.0\n",
    "table": "time = [0.0, 1.0]\nvalue = [0.0, 1.0]\n",
    "constant": "amplitude = 2.0\n",
}


def _input(shape, fields, target='target = "steering.F_rack_dist"\n'):
    return f'[[input]]\n{target}shape = "{shape}"\n{fields}'


def test_the_shapes_here_are_the_shapes_of_signals_py():
    assert set(GOOD_SHAPES) == set(SHAPE_FIELDS)


@pytest.mark.parametrize("shape", list(GOOD_SHAPES))
def test_each_input_shape_loads(load_text, shape):
    (spec,) = load_text(_input(shape, GOOD_SHAPES[shape])).experiment.inputs
    assert (spec["target"], spec["path"], spec["shape"]) == ("steering.F_rack_dist", None, shape)


@pytest.mark.parametrize("shape, fields, field, problem", [
    ("smooth_step", "start = 0.5\nduration = 0.0\namplitude = 1.0\n", "duration", "must be > 0"),
    ("smooth_step", "start = 0.5\namplitude = 1.0\n", "duration", "missing"),
    ("pulse", "start = 0.5\nduration = 0.3\nedge = -0.1\namplitude = 1.0\n", "edge", "must be > 0"),
    ("sine", "start = 0.0\nfrequency = 0.0\namplitude = 1.0\n", "frequency", "must be > 0"),
    ("sine", "start = 0.0\nfrequency = 1.0\namplitude = 'big'\n", "amplitude", "expected float"),
    ("sine", "start = 0.0\nfrequency = 1.0\namplitude = 1.0\ntaper = 0\n", "taper", "must be > 0"),
    ("sweep", "start = 1.0\nstop = 0.5\nf_start = 0.2\nf_stop = 2.0\namplitude = 1.0\n", "stop",
     "a sweep needs stop > start"),
    ("sweep", "start = 0.0\nstop = 1.0\nf_start = 0.0\nf_stop = 2.0\namplitude = 1.0\n", "f_start", "must be > 0"),
    ("sweep", "start = 0.0\nf_start = 0.2\nf_stop = 2.0\namplitude = 1.0\n", "stop", "missing"),
    ("table", "time = [0.0, 1.0]\nvalue = [0.0]\n", "time", "the same length >= 2"),
    ("table", "time = [0.0, 0.0]\nvalue = [0.0, 1.0]\n", "time", "must increase strictly"),
    ("table", "time = [0.0, 'a']\nvalue = [0.0, 1.0]\n", "time[1]", "expected float"),
    ("constant", "", "amplitude", "missing"),
    ("wobble", "amplitude = 1.0\n", "shape", "unknown shape 'wobble'"),
])
def test_bad_input_fields(scenario_file, refused, shape, fields, field, problem):
    err = refused(Scenario.load, str(scenario_file(_input(shape, fields))))
    assert err.field == f"input[0].{field}" and problem in err.problem


@pytest.mark.parametrize("target, field, problem", [
    ("", "target", "missing"),
    ('target = "driver"\n', "target", "is not INSTANCE.INPUT"),
    ('target = "pilot.T_ext"\n', "target", "is not INSTANCE.INPUT"),
    ('target = "front_axle_force"\n', "path", "None is not rack, body or both"),
    ('target = "front_axle_force"\npath = "wheel"\n', "path", "is not rack, body or both"),
    ('target = "steering.F_rack_dist"\npath = "rack"\n', "path", "only front_axle_force takes a path"),
])
def test_bad_input_targets(scenario_file, refused, target, field, problem):
    err = refused(Scenario.load, str(scenario_file(_input("constant", "amplitude = 1.0\n", target))))
    assert err.field == f"input[0].{field}" and problem in err.problem


def test_front_axle_force_takes_a_path(load_text):
    text = _input("constant", "amplitude = 1.0\n", 'target = "front_axle_force"\npath = "both"\n')
    assert load_text(text).experiment.inputs[0]["path"] == "both"


def test_input_must_be_an_array_of_tables(scenario_file, refused):
    err = refused(Scenario.load, str(scenario_file(top="input = 3\n")))
    assert (err.field, err.problem) == ("input", "must be an array of tables")
    err = refused(Scenario.load, str(scenario_file(top="input = [3]\n")))
    assert (err.field, err.problem) == ("input[0]", "must be a table")


def test_calibration_fields(load_text, scenario_file, refused):
    step = GOOD_SHAPES["smooth_step"]
    (spec,) = load_text(_input("smooth_step", step + 'target_ay = 2.0\ntarget_measure = "final"\n')).experiment.inputs
    assert spec["calibrate"] == {"ay": 2.0, "measure": "final"}
    for extra, field, problem in [
            ('target_measure = "peak"\n', "target_measure", "without target_ay"),
            ('target_ay = 0.0\ntarget_measure = "peak"\n', "target_ay", "must be > 0 m/s2"),
            ('target_ay = 2.0\n', "target_measure", "None is not one of peak, final"),
            ('target_ay = 2.0\ntarget_measure = "max"\n', "target_measure", "'max' is not one of peak, final")]:
        err = refused(Scenario.load, str(scenario_file(_input("smooth_step", step + extra))))
        assert err.field == f"input[0].{field}" and problem in err.problem, extra
    err = refused(Scenario.load, str(scenario_file(_input("table", GOOD_SHAPES["table"] + 'target_ay = 2.0\n'
                                                          'target_measure = "peak"\n'))))
    assert err.field == "input[0].target_ay" and "has no amplitude to find" in err.problem


@pytest.mark.parametrize("item, field, problem", [
    ("driver.u_cc", "driver.u_cc", "expected INSTANCE.PARAM=VALUE"),
    ("pilot.u_cc=1", "pilot.u_cc=1", "expected INSTANCE.PARAM=VALUE"),
    ("driver.=1", "driver.=1", "expected INSTANCE.PARAM=VALUE"),
    ("driver.u_cc=2", "driver.u_cc", "must be in [0, 1], got 2"),
    ("driver.variant=nmss", "driver.variant", "is not one of"),
    ("scenario.name=other", "scenario.name", "unknown key 'name'"),
    ("scenario.durration=2", "scenario.durration", "unknown key 'durration'"),
    ("scenario.duration=-2", "scenario.duration", "must be > 0 s"),
    ("scenario.road=nowhere.csv", "scenario.road", "road file not found"),
])
def test_overrides_are_blamed_on_set(scenario_file, refused, item, field, problem):
    err = refused(Scenario.load, str(scenario_file()), [item])
    assert (err.where, err.field) == ("--set", field) and problem in err.problem


def test_an_override_value_is_a_toml_literal_else_a_string(load_text):
    sc = load_text(overrides=["driver.u_cc=0.5", "driver.enable_reflexes=false", "driver.visual_delay=smith",
                              'driver.variant="nms"', "scenario.duration=2"])
    assert sc.parameters.values["driver"] == {"u_cc": 0.5, "enable_reflexes": False, "visual_delay": "smith",
                                              "variant": "nms"}
    assert sc.experiment.duration == 2.0 and sc.origin["duration"] == "--set" and len(sc.overrides) == 5


def test_an_override_that_is_not_text_is_refused(scenario_file, refused):
    err = refused(Scenario.load, str(scenario_file()), [3])
    assert err.where == "--set" and "as text" in err.problem
