"""Reading a scenario file: the TOML, its tables, the required keys, unknown keys, a road."""
from pathlib import Path

import pytest

from cosim.nms import scenarios
from cosim.nms.scenarios import Scenario


def test_a_valid_file_loads_in_one_call_with_overrides_and_numerics(scenario_file):
    path = scenario_file('step = 0.0005\n[driver]\nu_cc = 0.25\n')
    sc = Scenario.load(str(path), ["driver.u_spin=0.5"], output_interval=0.002)
    assert (sc.name, sc.file, sc.experiment.duration) == ("t", path, 1.0)
    assert (sc.numerics.step, sc.numerics.output_interval) == (0.0005, 0.002)
    assert sc.parameters.values["driver"] == {"u_cc": 0.25, "u_spin": 0.5}
    assert sc.parameters.origin[("driver", "u_cc")] == str(path)
    assert sc.parameters.origin[("driver", "u_spin")] == "--set"
    assert sc.origin["output_interval"] == "--output-interval" and sc.overrides == ["driver.u_spin=0.5"]


def test_load_is_read_then_apply_overrides_then_set_numerics(scenario_file):
    path = str(scenario_file('[vehicle]\nm = 1500\n'))
    one = Scenario.load(path, ["scenario.duration=2"], step=0.0005)
    three = scenarios.read(path)
    scenarios.apply_overrides(three, ["scenario.duration=2"])
    scenarios.set_numerics(three, step=0.0005)
    assert one == three and one.describe() == three.describe()


def test_a_shipped_scenario_loads_by_name():
    sc = Scenario.load("dlc_80")
    assert sc.name == "dlc_80" and sc.experiment.road == "iso3888_1" and sc.costs.reference == "dlc_80"


def test_malformed_toml_names_the_file(scenario_file, refused):
    path = scenario_file("duration = [\n")
    err = refused(Scenario.load, str(path))
    assert (err.where, err.field) == (str(path), "TOML") and err.problem.startswith("malformed")


def test_a_missing_file_is_refused(tmp_path, refused):
    err = refused(Scenario.load, str(tmp_path / "nope.toml"))
    assert err.problem == "file not found"


def test_no_scenario_table(scenario_file, refused):
    err = refused(Scenario.load, str(scenario_file("[driver]\nu_cc = 0.5\n", head=False)))
    assert (err.field, err.problem) == ("[scenario]", "missing table")


@pytest.mark.parametrize("key", ["name", "description", "thesis", "duration"])
def test_each_required_key(scenario_file, refused, key):
    head = {"name": '"t"', "description": '"d"', "thesis": '"x"', "duration": "1.0"}
    text = "[scenario]\n" + "".join(f"{k} = {v}\n" for k, v in head.items() if k != key)
    err = refused(Scenario.load, str(scenario_file(text, head=False)))
    assert (err.field, err.problem, err.fix) == (f"scenario.{key}", "missing", f"add {key} to [scenario]")


@pytest.mark.parametrize("text, field, fix", [
    ("[drivr]\nu_cc = 0.5\n", "drivr", "did you mean 'driver'?"),
    ("outputinterval = 0.01\n", "scenario.outputinterval", "did you mean 'output_interval'?"),
    ("colour = 1\n", "scenario.colour", "allowed: "),
    ('[[input]]\ntarget = "driver.T_ext"\nshape = "constant"\namplitde = 1.0\n', "input[0].amplitde",
     "did you mean 'amplitude'?"),
])
def test_unknown_keys_with_did_you_mean(scenario_file, refused, text, field, fix):
    err = refused(Scenario.load, str(scenario_file(text)))
    assert err.field == field and err.problem.startswith("unknown key") and err.fix.startswith(fix)


@pytest.mark.parametrize("text, field, problem", [
    ('name = "a/b"\n', "scenario.name", "is not a plain name"),
    ("duration = 0\n", "scenario.duration", "must be > 0 s"),
    ("duration = 'long'\n", "scenario.duration", "expected float"),
    ("amplitude_window = -1\n", "scenario.amplitude_window", "must be > 0 s"),
    ('internal_model_copy = "exact"\n', "scenario.internal_model_copy", "is not adapted or nominal"),
    ("cocontraction_time_factor = 1.5\n", "scenario.cocontraction_time_factor", "neither 'measured'"),
    ('reference = "no_such_scenario"\n', "scenario.reference", "no scenario 'no_such_scenario'"),
    ('analysis = "weav"\n', "scenario.analysis", "is not one of weave"),
    ('parameter_set = "typical"\n', "scenario.parameter_set", "is not one of table2"),
])
def test_bad_scenario_values(scenario_file, refused, text, field, problem):
    head = "".join(line + "\n" for line in
                   ['[scenario]', 'name = "t"', 'description = "d"', 'thesis = "x"', 'duration = 1.0']
                   if line.split(" =")[0] != text.split(" =")[0])
    err = refused(Scenario.load, str(scenario_file(head + text, head=False)))
    assert err.field == field and problem in err.problem


def test_choice_did_you_mean(scenario_file, refused):
    assert refused(Scenario.load, str(scenario_file('analysis = "weav"\n'))).fix == "did you mean 'weave'?"


def test_a_parameter_set_lies_under_the_files_values(scenario_file):
    sc = Scenario.load(str(scenario_file('parameter_set = "typical_car"\n[steering]\ne = 4.0\n')))
    assert sc.parameters.values["steering"]["e"] == 4.0 and sc.parameters.values["steering"]["i_sw"] == 17.0
    assert sc.parameters.origin[("steering", "i_sw")] == "parameter set typical_car"
    back = Scenario.load(str(sc.file), ["scenario.parameter_set=table2"])
    assert back.parameters.values["steering"] == {"e": 4.0}


def test_road_names_and_csv_files(scenario_file, tmp_path):
    (tmp_path / "road.csv").write_text("x,y\n0,0\n10,0.5\n20,1\n")
    sc = Scenario.load(str(scenario_file('road = "road.csv"\n')))
    assert Path(sc.experiment.road) == (tmp_path / "road.csv").resolve()
    assert Scenario.load(str(scenario_file('road = "iso3888_1"\n'))).experiment.road == "iso3888_1"


@pytest.mark.parametrize("csv, problem", [(None, "road file not found"), ("x,y\n0,0\n", "road file ")])
def test_bad_road(scenario_file, tmp_path, refused, csv, problem):
    if csv is not None:
        (tmp_path / "road.csv").write_text(csv)
    err = refused(Scenario.load, str(scenario_file('road = "road.csv"\n')))
    assert err.field == "scenario.road" and err.problem.startswith(problem) and "docs/scenarios.md" in err.fix


def test_a_driver_road_is_checked_like_the_scenario_road(scenario_file, refused):
    err = refused(Scenario.load, str(scenario_file('[driver]\nroad = "missing.csv"\n')))
    assert err.field == "driver.road" and err.problem.startswith("road file not found")


def test_list_reports_the_broken_and_lists_the_good(tmp_path, monkeypatch):
    from cosim.nms.scenarios import listing
    (tmp_path / "good.toml").write_text('[scenario]\nname = "good"\nthesis = "6.1"\ndescription = "fine"\n')
    (tmp_path / "bad.toml").write_text("[scenario\n")
    monkeypatch.setattr(listing, "SCENARIO_DIR", tmp_path)
    found, problems = scenarios.list_scenarios()
    assert found == [("good", "6.1", "fine")] and [p.where for p in problems] == [str(tmp_path / "bad.toml")]


@pytest.mark.parametrize("first", ["cosim.nms.system.wiring", "cosim.nms.system.run", "cosim.nms.scenarios"])
def test_the_package_imports_whichever_module_comes_first(first):
    """The scenarios package and the wiring import each other's modules: no cycle at import, whichever comes first."""
    import subprocess
    import sys
    code = f"import {first}; from cosim.nms.scenarios import Scenario; Scenario.load('ff_step')"
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
