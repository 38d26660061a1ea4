"""The cosim command line: outputs of a run, and bad input as one clear line (issue 2)."""
import json

import pytest

from cosim.cli import main

GOOD = '''[scenario]
name = "custom"
description = "a user scenario"
thesis = "6.2"
duration = 0.3
road = "straight"
'''


def run_cli(capsys, *args):
    code = main(list(args))
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def write(tmp_path, text, name="user.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def assert_one_line_error(code, err, *fragments):
    assert code != 0
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert "Traceback" not in err
    for fragment in fragments:
        assert fragment in lines[0], lines[0]


def test_run_writes_results_summary_and_plots(capsys, tmp_path, fmu_dir):
    out = tmp_path / "out"
    code, stdout, _ = run_cli(capsys, "run", "lane_keeping_relaxed", "--out", str(out), "--fmus", str(fmu_dir),
                              "--set", "driver.u_cc=0.5")
    assert code == 0
    header = (out / "results.csv").read_text().splitlines()[0].split(",")
    assert header[0] == "time"
    assert {"driver.T_hand", "steering.sw_angle", "vehicle.Y", "vehicle.ay"} <= set(header)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["scenario"] == "lane_keeping_relaxed" and summary["status"] == "ok"
    for key in ("max_abs_lateral_error_m", "max_abs_ay_g", "max_abs_T_hand_Nm", "final_sw_angle_rad",
                "J_P", "J_MW", "J_PW", "limiter_clipped_samples"):
        assert key in summary["metrics"]
    for png in ("path.png", "steering_angle.png", "torques.png", "steering_feel.png", "lateral_acceleration.png"):
        assert (out / png).stat().st_size > 1000


def test_summary_records_the_values_used_the_overrides_the_numerics_and_the_fmu_build(capsys, tmp_path, fmu_dir):
    import hashlib
    out = tmp_path / "out"
    code, _, _ = run_cli(capsys, "run", "lane_keeping_relaxed", "--out", str(out), "--fmus", str(fmu_dir),
                         "--no-plots", "--set", "driver.u_cc=0.5", "--set", "steering.K_assist=2")
    assert code == 0
    s = json.loads((out / "summary.json").read_text())
    assert s["overrides"] == ["driver.u_cc=0.5", "steering.K_assist=2"]
    p = s["parameters"]
    assert p["driver"]["u_cc"] == 0.5 and p["steering"]["K_assist"] == 2.0
    assert p["driver"]["im_K_assist"] == 2.0                     # the adapted driver's copy (D8)
    assert p["driver"]["K_int_relax"] == 4.9056 and p["vehicle"]["m"] == 1700.0   # Table 1-2 defaults
    assert p["driver"]["road"] == "straight" and p["vehicle"]["tyre_model"] == "linear"
    assert s["numerics"]["step"] == 0.001 and s["numerics"]["algorithm"] == "fixed-step Jacobi"
    assert s["costs"] == {"reference": "lane_keeping_relaxed", "cocontraction_time_factor": 1.0}
    for inst, model in (("driver", "DriverNMS"), ("steering", "SteeringSystem"), ("vehicle", "VehicleBicycle")):
        fmu = fmu_dir / f"{model}.fmu"
        assert s["fmus"][inst] == {"file": str(fmu), "sha256": hashlib.sha256(fmu.read_bytes()).hexdigest()}


def test_a_new_run_replaces_the_earlier_files_it_does_not_write_again(capsys, tmp_path, fmu_dir):
    """With --no-plots, the earlier run's PNGs would sit beside the new CSV as if they were its
    plots; files the user put into the folder stay."""
    out = tmp_path / "out"
    args = ["run", "lane_keeping_relaxed", "--out", str(out), "--fmus", str(fmu_dir), "--set", "scenario.duration=0.5"]
    assert run_cli(capsys, *args)[0] == 0
    assert (out / "path.png").is_file()
    (out / "notes.txt").write_text("mine")
    assert run_cli(capsys, *args, "--no-plots")[0] == 0
    assert sorted(p.name for p in out.iterdir()) == [".cosim-files.json", "notes.txt", "results.csv", "results.units.json", "summary.json"]


def test_a_run_that_fails_before_its_first_sample_leaves_the_earlier_results(capsys, tmp_path, fmu_dir):
    out = tmp_path / "out"
    assert run_cli(capsys, "run", "ff_step", "--out", str(out), "--fmus", str(fmu_dir), "--no-plots")[0] == 0
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    summary = _fmu_refuses_at_initialisation(fmu_dir, out)
    assert summary["status"] == "failed" and not summary["written"]
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before


def test_set_changes_the_run(capsys, tmp_path, fmu_dir):
    drift = []
    for u_cc in ("0.0", "1.0"):
        out = tmp_path / u_cc
        run_cli(capsys, "run", "lane_keeping_relaxed", "--out", str(out), "--fmus", str(fmu_dir),
                "--no-plots", "--set", f"driver.u_cc={u_cc}")
        drift.append(json.loads((out / "summary.json").read_text())["metrics"]["max_abs_lateral_error_m"])
    assert drift[1] < drift[0] / 3


def test_list_without_a_scenario_folder_refuses_instead_of_printing_nothing(capsys, tmp_path, monkeypatch):
    from cosim.nms.scenarios import listing as scenario
    monkeypatch.setattr(scenario, "SCENARIO_DIR", tmp_path / "nowhere")
    code, out, err = run_cli(capsys, "list")
    assert code == 2 and out == ""
    assert_one_line_error(code, err, "no scenario folder", "pip install -e")


def test_list_names_every_scenario(capsys):
    code, out, _ = run_cli(capsys, "list")
    assert code == 0
    for name in ("ff_step", "ff_step_original", "rack_force", "rack_force_inertia_only", "rack_force_intrinsic",
                 "rack_force_reflexes", "lissajous_80", "dlc_80", "dlc_20", "dlc_80_high_gain",
                 "lane_keeping_preview_only", "lane_keeping_relaxed", "lane_keeping_cocontracted", "hf_8Hz"):
        assert name in out


@pytest.mark.parametrize("text, fragments", [
    (GOOD + "duration = [\n", ("user.toml", "TOML", "malformed")),
    (GOOD + "colour = 3\n", ("user.toml", "scenario.colour", "unknown key")),
    (GOOD.replace("duration = 0.3", 'duration = "long"'), ("user.toml", "scenario.duration", "expected float")),
    (GOOD + "[vehicle]\nm = -1700.0\n", ("user.toml", "vehicle.m", "[1, 100000] kg")),
    (GOOD + "[vehicle]\nvx = 0.0\n", ("user.toml", "vehicle.vx", "[0.1, 100] m/s")),
    (GOOD.replace("duration = 0.3", "duration = 0.3\nstep = -0.001"), ("scenario.step", "> 0")),
    (GOOD + "[driver]\nu_cx = 0.5\n", ("user.toml", "driver.u_cx", "no variable", "u_cc")),
    (GOOD + "[driver]\nu_cc = \"high\"\n", ("user.toml", "driver.u_cc", "not a Real")),
    (GOOD + "[[input]]\ntarget = \"steering.F_rack_dist\"\nshape = \"pulse\"\nstart = 1.0\n",
     ("user.toml", "input[0].duration", "missing")),
    (GOOD + "[[input]]\ntarget = \"steering.T_column\"\nshape = \"constant\"\namplitude = 1.0\n",
     ("user.toml", "input[0].target", "T_column", "causality")),
    (GOOD.replace('road = "straight"', 'road = "nowhere.csv"'), ("user.toml", "scenario.road", "not found")),
])
def test_bad_scenario_is_one_line_naming_file_field_and_fix(capsys, tmp_path, fmu_dir, text, fragments):
    path = write(tmp_path, text)
    code, _, err = run_cli(capsys, "run", str(path), "--out", str(tmp_path / "o"), "--fmus", str(fmu_dir))
    assert_one_line_error(code, err, *fragments)
    assert "fix:" in err


@pytest.mark.parametrize("args, fragments", [
    (["--step", "-0.001"], ("--step", "> 0")),
    (["--step", "0.02"], ("--step", "largest stable step")),
    (["--set", "driver.u_cc"], ("--set", "INSTANCE.PARAM=VALUE")),
    (["--set", "vehicle.m=-3"], ("--set", "vehicle.m", "[1, 100000] kg")),
])
def test_bad_command_line_is_one_line(capsys, tmp_path, fmu_dir, args, fragments):
    code, _, err = run_cli(capsys, "run", "dlc_80", "--out", str(tmp_path / "o"), "--fmus", str(fmu_dir), *args)
    assert_one_line_error(code, err, *fragments)


def test_missing_fmu_is_one_line(capsys, tmp_path):
    code, _, err = run_cli(capsys, "run", "dlc_80", "--out", str(tmp_path / "o"), "--fmus", str(tmp_path))
    assert_one_line_error(code, err, "FMU not found", "cosim build")


def test_fmus_built_from_other_model_sources_are_refused(capsys, tmp_path, fmu_dir, monkeypatch):
    """An edited nms_models or an upgraded package with FMUs of the old sources would give the
    old model's numbers under the new name: refused, naming the rebuild."""
    from cosim import resources
    monkeypatch.setattr(resources, "fmu_source_hash", lambda: "0123456789")
    code, _, err = run_cli(capsys, "run", "dlc_80", "--out", str(tmp_path / "o"), "--fmus", str(fmu_dir))
    assert_one_line_error(code, err, "built from other model sources", "_nmsfmu_0123456789", "cosim build --out")
    assert not (tmp_path / "o").exists()


def test_unknown_scenario_is_one_line(capsys, tmp_path):
    code, _, err = run_cli(capsys, "run", "dlc_81", "--out", str(tmp_path / "o"))
    assert_one_line_error(code, err, "dlc_81", "not found")


def test_diverging_run_is_uncontrollable_and_keeps_its_results(capsys, tmp_path, fmu_dir):
    out = tmp_path / "div"
    code, _, err = run_cli(capsys, "run", "rack_force_inertia_only", "--out", str(out), "--fmus", str(fmu_dir),
                           "--no-plots")
    assert code != 0 and "uncontrollable" in err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "uncontrollable" and summary["partial"] is True
    rows = (out / "results.csv").read_text().splitlines()
    assert len(rows) > 500                                    # every sample up to the divergence
    assert float(rows[-1].split(",")[0]) == pytest.approx(summary["t_end"], abs=0.011)
    assert "J_P" not in summary["metrics"]                    # interpretation D9: no cost for such a run


def _fmu_refuses_at_initialisation(fmu_dir, out):
    """A run whose driver FMU raises in initialisation: a choice the scenario checks would
    refuse, put past them (the FMU's own check is what is tested)."""
    from cosim.nms.system import run
    from cosim.nms import scenarios as scenario
    sc = scenario.read("ff_step")
    sc.parameters.values["driver"]["variant"] = "robot"
    return run.run(sc, out, fmu_dir=fmu_dir, plots=False)


def test_every_instance_is_freed_on_every_path(capsys, tmp_path, fmu_dir):
    """Terminate and free after success, divergence and an FMU error alike."""
    from cosim.master import slave
    run_cli(capsys, "run", "ff_step", "--out", str(tmp_path / "a"), "--fmus", str(fmu_dir), "--no-plots")
    assert slave._SLAVES_BY_INSTANCE == {}
    run_cli(capsys, "run", "rack_force_inertia_only", "--out", str(tmp_path / "b"), "--fmus", str(fmu_dir),
            "--no-plots")
    assert slave._SLAVES_BY_INSTANCE == {}
    summary = _fmu_refuses_at_initialisation(fmu_dir, tmp_path / "c")
    assert summary["status"] == "failed" and "variant must be one of" in summary["message"]
    assert not summary["written"] and not (tmp_path / "c" / "summary.json").exists()   # nothing to show
    assert slave._SLAVES_BY_INSTANCE == {}


def test_a_failed_fmu_instance_does_not_corrupt_later_runs(capsys, tmp_path, fmu_dir):
    """A pythonfmu instance whose Python code raised is left alone, not freed: freeing it
    corrupts the heap (a crash in the garbage collector a few runs later)."""
    import gc
    for i in range(3):
        assert _fmu_refuses_at_initialisation(fmu_dir, tmp_path / f"bad{i}")["status"] == "failed"
    for i in range(8):
        code, _, _ = run_cli(capsys, "run", "lane_keeping_relaxed", "--out", str(tmp_path / f"ok{i}"),
                             "--fmus", str(fmu_dir), "--no-plots", "--output-interval", "0.001")
        gc.collect()
        assert code == 0


@pytest.mark.parametrize("command, text, fragments", [
    ("sweep", "[sweep]\nname = 'x'\ndescription = 'd'\nthesis = '6.5'\ncolour = 1\n", ("sweep.colour", "unknown key")),
    ("sweep", "[sweep]\nname = 'x'\ndescription = 'd'\nthesis = '6.5'\n", ("environment", "missing")),
    ("optimize", "[optimize]\nname = 'x'\ndescription = 'd'\nthesis = '6.6'\nbase_set = []\nmoods = ['FUN']\n"
     "[[environment]]\nname = 'e'\nlabel = 'e'\nscenario = 'dlc_80'\n"
     "[[parameter]]\nname = 'u'\nlabel = 'u'\ntarget = 'driver.u_cc'\nbounds = [0.0, 1.0]\n",
     ("optimize.moods", "FUN")),
    ("optimize", "[optimize]\nname = 'x'\ndescription = 'd'\nthesis = '6.6'\nbase_set = []\nmoods = ['P']\n"
     "[[environment]]\nname = 'e'\nlabel = 'e'\nscenario = 'dlc_99'\n"
     "[[parameter]]\nname = 'u'\nlabel = 'u'\ntarget = 'driver.u_cc'\nbounds = [1.0, 0.0]\n",
     ("environment[0].scenario", "dlc_99")),
])
def test_bad_study_file_is_one_line(capsys, tmp_path, fmu_dir, command, text, fragments):
    path = write(tmp_path, text, "study.toml")
    code, _, err = run_cli(capsys, command, str(path), "--out", str(tmp_path / "o"), "--fmus", str(fmu_dir),
                           "--no-progress")
    assert_one_line_error(code, err, "study.toml", *fragments)


def test_the_size_limits_give_way_to_allow_large_but_not_to_the_uncountable():
    from cosim.master import UserError
    from cosim.nms import scenarios as scenario
    sc = scenario.read("dlc_80")
    scenario.apply_overrides(sc, ["scenario.duration=1e5"])
    with pytest.raises(UserError, match="run too large: 1e\\+08 macro steps"):
        scenario.set_numerics(sc)
    scenario.set_numerics(sc, allow_large=True)                                  # the user's call
    assert scenario.estimate(sc)["rows"] == 10_000_001
    scenario.apply_overrides(sc, ["scenario.duration=1e306"])
    with pytest.raises(UserError, match="cannot be counted"):
        scenario.set_numerics(sc, allow_large=True)
