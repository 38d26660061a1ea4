"""Studies with your own car: `vehicle = "MAP.toml"` in a sweep file, `--vehicle MAP` for
`cosim optimize`, and the steering-feel page `cosim feel` (cosim/studies/feel.py), with the C
test car CBicycle (its own names, steering in degrees); the run cache keys on the FMU's bytes
and the mapping, the identification is cached under --cache. (Every speed-only scenario with
three foreign cars: tests/nms/vehicles/test_swapped_speed.py.)"""
from __future__ import annotations

import json

import pytest

from cosim import cli
from cosim.master.model_description import file_digest
from cosim.nms.scenarios import Scenario
from cosim.nms.vehicles.identify import CODE_ID
from cosim.runner.summary import RunSummary, Status
from cosim.studies import feel

from build_c_vehicle import build_c_vehicle_fmu  # noqa: E402
from c_vehicle_mapping import C_PORTS, DEG_PER_RAD  # noqa: E402

SHORT = 1.0     # s of the 20 km/h lane change: its straight approach


@pytest.fixture(scope="module")
def cars(tmp_path_factory):
    """(folder, {kind: mapping}, a short 20 km/h lane change that is its own reference run)."""
    out = tmp_path_factory.mktemp("study_cars")
    fmu = build_c_vehicle_fmu(out)
    ports = "\n".join(f'{c} = {{ name = "{v}", factor = {DEG_PER_RAD!r} }}' if c == "delta_front" else f'{c} = "{v}"'
                      for c, v in C_PORTS.items())
    c_deg = out / "c_deg.toml"
    c_deg.write_text(f'[vehicle]\nfmu = "{fmu.name}"\nspeed_parameter = "speed"\n\n[vehicle.ports]\n{ports}\n')
    short = out / "short_20.toml"
    text = Scenario.read("dlc_20").file.read_text()
    short.write_text(text.replace('name = "dlc_20"', 'name = "short_20"').replace("duration = 28.0", f"duration = {SHORT}")
                     .replace('reference = "dlc_20"', f'reference = "{short}"'))
    return out, {"c_deg": c_deg}, short


SWEEP = """[sweep]
name = "u_cc_on_my_car"
description = "u_cc on a swapped car"
thesis = "6.5"
vehicle = "c_deg.toml"

[[environment]]
name = "lane_change_20"
label = "Lane change 20 km/h"
scenario = "{scenario}"

[[plant]]
name = "mine"
label = "my car"
set = []

[[parameter]]
name = "u_cc"
label = "u_cc"
target = "driver.u_cc"
values = [0.0, 1.0]
reference = 0.0
"""

OPTIMISATION = """[optimize]
name = "u_cc_optimum"
description = "u_cc on a swapped car"
thesis = "6.6"
base_set = []
moods = ["P"]

[[environment]]
name = "lane_change_20"
label = "Lane change 20 km/h"
scenario = "{scenario}"

[[parameter]]
name = "u_cc"
label = "u_cc"
target = "driver.u_cc"
bounds = [0.0, 1.0]
"""


@pytest.mark.slow
def test_a_sweep_and_an_optimisation_drive_your_car(cars, fmu_dir, tmp_path, capsys, monkeypatch):
    folder, files, short = cars
    monkeypatch.setattr("cosim.studies.optimize.GRID", 3)       # the car is tested here, not the optimiser
    cache = tmp_path / "cache"
    sweep_file = folder / "my_sweep.toml"
    sweep_file.write_text(SWEEP.format(scenario=short))
    batch = ["--fmus", str(fmu_dir), "--cache", str(cache), "--workers", "2", "--no-progress"]
    assert cli.main(["sweep", str(sweep_file), "--out", str(tmp_path / "sweep"), *batch]) == 0
    printed = capsys.readouterr().out
    assert "2 cells, 2 runs computed" in printed          # the reference row is the reference run
    result = json.loads((tmp_path / "sweep" / "results.json").read_text())
    fmu = folder / "CBicycle.fmu"
    assert result["vehicle"] == {"file": str(files["c_deg"]), "fmu": str(fmu), "sha256": file_digest(fmu)}
    rows = {r["value"]: r for r in result["rows"]}
    assert rows[0.0]["status"] == rows[1.0]["status"] == Status.OK
    assert rows[0.0]["TOT"] == pytest.approx(3.0, rel=1e-12) and rows[1.0]["PW"] > 1.0   # co-contraction costs work
    assert file_digest(fmu) in (tmp_path / "sweep" / "table.md").read_text()
    # the identification is cached under --cache, by FMU content and mapping
    assert len(list((cache / "identified").glob(f"*-{CODE_ID}.json"))) == 1
    # again: every run from the cache
    assert cli.main(["sweep", str(sweep_file), "--out", str(tmp_path / "sweep"), *batch]) == 0
    assert "0 runs computed, 2 from the cache" in capsys.readouterr().out

    opt_file = folder / "my_optimisation.toml"
    opt_file.write_text(OPTIMISATION.format(scenario=short))
    assert cli.main(["optimize", str(opt_file), "--vehicle", str(files["c_deg"]), "--out", str(tmp_path / "opt"),
                     *batch]) == 0
    optima = json.loads((tmp_path / "opt" / "optima.json").read_text())
    assert optima["vehicle"]["sha256"] == file_digest(fmu)
    (o,) = optima["optima"]
    assert o["mood"] == "P" and (o["optimum"] == "indifferent" or 0.0 <= o["optimum"] <= 1.0)
    assert len(list((cache / "identified").glob("*.json"))) == 1       # the same car at the same speed


def test_a_sweep_names_a_missing_vehicle_file(cars, fmu_dir, tmp_path, capsys):
    folder, _, short = cars
    sweep_file = tmp_path / "sweep.toml"
    sweep_file.write_text(SWEEP.format(scenario=short).replace('"c_deg.toml"', '"no_such_car.toml"'))
    code = cli.main(["sweep", str(sweep_file), "--out", str(tmp_path / "o"), "--fmus", str(fmu_dir)])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1
    assert err[0].startswith(f"cosim: error: {sweep_file}: vehicle: no mapping file 'no_such_car.toml'"), err[0]


# -- cosim feel ---------------------------------------------------------------------------------

@pytest.mark.slow
def test_the_feel_page_of_your_car(cars, fmu_dir, tmp_path, capsys, monkeypatch):
    """The lane change of CBicycle (the whole page: the same code over all TESTS; the ISO tests'
    rows: the next two tests)."""
    _, files, _ = cars
    monkeypatch.setattr(feel, "TESTS", ("dlc_80",))
    out = tmp_path / "feel"
    assert cli.main(["feel", "--vehicle", str(files["c_deg"]), "--out", str(out), "--fmus", str(fmu_dir),
                     "--cache", str(tmp_path / "cache"), "--workers", "2", "--no-progress"]) == 0
    printed = capsys.readouterr().out
    assert "for CBicycle" in printed and "dlc_80 cones_struck: " in printed
    md, page = (out / "feel.md").read_text(), (out / "index.html").read_text()
    sha = file_digest(files["c_deg"].parent / "CBicycle.fmu")
    assert sha in md and sha in page
    summary = json.loads((out / "runs" / "yours-dlc_80" / "summary.json").read_text())
    identified = summary["vehicle"]["identified"]["parameters"]
    assert identified["C_f"] == pytest.approx(60000.0, rel=1e-3)          # CBicycle's own (Table 2's value)
    assert f"| m | kg | {identified['m']:.4g} | 1700 | 1700 |" in md
    cones = summary["metrics"]["cones_struck"]
    assert f"| cones_struck | {cones} | " in md and "| TOT (over Table 2's car) | " in md
    for plot in ("runs/yours-dlc_80/path.png", "runs/yours-dlc_80/steering_feel.png"):
        assert (out / plot).is_file() and f"src='{plot}'" in page


def _summary(metrics: dict, status=Status.OK) -> RunSummary:
    return RunSummary(status=status, metrics=metrics, record={"experiment": {"analysis": "weave"}})


def test_the_weave_beside_the_published_ranges():
    """weave_rows: each car's metric and whether it lies in the published range (closed cases)."""
    runs = {("yours", "weave_100"): _summary({"torque_gradient_at_0g_Nm_per_g": 7.0, "torque_at_0g_Nm": 0.5}),
            ("table2", "weave_100"): _summary({"torque_gradient_at_0g_Nm_per_g": 0.6}),
            ("typical_car", "weave_100"): _summary({}, Status.UNCONTROLLABLE)}
    rows = {r[0]: r for r in feel.weave_rows(runs)}
    metric, lo, hi, typical, source, cells = rows["torque_gradient_at_0g_Nm_per_g"]
    assert (lo, hi, typical) == (7.0, 33.0, 20.0) and "SAE 840069" in source
    assert cells == {"yours": (7.0, True), "table2": (0.6, False), "typical_car": ("uncontrollable", None)}
    assert rows["torque_at_0g_Nm"][5]["yours"] == (0.5, False)
    assert rows["ay_at_0Nm_g"][5]["yours"] == (None, None)                 # no published range, no value


@pytest.mark.slow
def test_the_feel_page_of_our_car_with_your_values(fmu_dir, tmp_path, capsys, monkeypatch):
    """Without --vehicle: our bicycle with the --set values is the car under test; the two it
    stands beside keep theirs."""
    monkeypatch.setattr(feel, "TESTS", ("step_steer_80",))
    out = tmp_path / "feel"
    assert cli.main(["feel", "--set", "vehicle.C_r=120000", "--out", str(out), "--fmus", str(fmu_dir),
                     "--cache", str(tmp_path / "cache"), "--workers", "2", "--no-progress"]) == 0
    assert "for VehicleBicycle (built in)" in capsys.readouterr().out
    md, page = (out / "feel.md").read_text(), (out / "index.html").read_text()
    assert "src='runs/yours-step_steer_80/step_response.png'" in page
    assert "- --set: `vehicle.C_r=120000`" in md and "C_r = 1.2e+05" in md
    gains = next(line for line in md.splitlines() if "steady_yaw_rate_gain_deg_s_per_100deg" in line).split("|")
    yours, table2 = float(gains[3]), float(gains[4])
    assert yours < table2          # a stiffer rear axle: more understeer, less yaw rate per steering angle
