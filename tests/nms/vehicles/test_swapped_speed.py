"""A swapped car at every scenario's speed (cosim/nms/vehicles/swapped.py): the scenario's
[vehicle] vx reaches the FMU through the mapping's speed_parameter (with its factor), the speed
is measured (the identification probe's dX/dt, and in the run) and must be the scenario's
within 1 %; another speed is warned about, never silent.

Three vehicle FMUs of other authors:
    c_deg   CBicycle (C, tests/fixtures/c_vehicle): its own names, steering in degrees, speed "speed" in m/s
    sae     CBicycleSAE (C): SAE axes, magic-formula tyres, speed "speed"
    kmh     KmhCar (pythonfmu, tests/fixtures/kmh_car.py): its own names, steering in degrees,
            speed "speed_kmh" in km/h (speed_parameter factor 3.6)
"""
from __future__ import annotations

import pytest

from cosim import cli
from cosim.master import read_results
from cosim.nms import scenarios
from cosim.nms.scenarios import Scenario
from cosim.nms.system import run

from build_c_vehicle import build_c_vehicle_fmu  # noqa: E402
from c_vehicle_mapping import C_PORTS, DEG_PER_RAD  # noqa: E402
from kmh_car import build_kmh_car  # noqa: E402

SAE_PORTS = {"delta_front": ("road_wheel_angle", -1.0), "F_dist_front": ("lateral_force_front", -1.0),
             "Fy_front": ("Fy_axle_front", -1.0), "alpha_front": ("slip_front", -1.0), "X": ("x_global", 1.0),
             "Y": ("y_global", -1.0), "psi": ("yaw_angle", -1.0), "yaw_rate": ("yaw_velocity", -1.0),
             "vy": ("v_lateral", -1.0), "ay": ("a_lateral", -1.0)}
SPEED = {"c_deg": ("speed", 1.0), "sae": ("speed", 1.0), "kmh": ("speed_kmh", 3.6)}   # parameter, factor


def _speed_only() -> list[str]:
    """The shipped scenarios whose [vehicle] table sets the speed vx and nothing else."""
    found, _ = scenarios.list_scenarios()
    names = []
    for name, _, _ in found:
        values = Scenario.read(name).parameters.values["vehicle"]
        if set(values) == {"vx"}:
            names.append(name)
    return names


SPEED_ONLY = _speed_only()


def _c_mapping(fmu: str, speed_parameter: str = '"speed"') -> str:
    ports = "\n".join(f'{c} = {{ name = "{v}", factor = {DEG_PER_RAD!r} }}' if c == "delta_front" else f'{c} = "{v}"'
                      for c, v in C_PORTS.items())
    return f'[vehicle]\nfmu = "{fmu}"\nspeed_parameter = {speed_parameter}\n\n[vehicle.ports]\n{ports}\n'


@pytest.fixture(scope="module")
def cars(tmp_path_factory):
    """kind -> mapping file of the three FMUs; the identification cache of the module."""
    out = tmp_path_factory.mktemp("speed_cars")
    c_fmu, sae_fmu = build_c_vehicle_fmu(out), build_c_vehicle_fmu(out, "sae_nonlinear")
    files = {"c_deg": out / "c_deg.toml", "sae": out / "sae.toml"}
    files["c_deg"].write_text(_c_mapping(c_fmu.name))
    sae_ports = "\n".join(f'{c} = {{ name = "{v}", factor = {f!r} }}' for c, (v, f) in SAE_PORTS.items())
    files["sae"].write_text(f'[vehicle]\nfmu = "{sae_fmu.name}"\naxes = "SAE"\nspeed_parameter = "speed"\n\n'
                            f"[vehicle.ports]\n{sae_ports}\n")
    _, files["kmh"] = build_kmh_car(out)
    return files, out / "identified"


def test_the_speed_only_scenarios_are_found():
    assert {"dlc_20", "lane_keeping_20", "weave_100", "weave_100_driver"} <= set(SPEED_ONLY)
    assert {Scenario.read(n).parameters.values["vehicle"]["vx"] for n in SPEED_ONLY} == {50 / 9, 250 / 9}


# CBicycle drives every speed-only scenario; the two others one at each of their speeds (the
# speed reaches every car the same way: what differs is the FMU, its names, units and axes)
RUNS = {"c_deg": SPEED_ONLY, "sae": ["dlc_20", "weave_100"], "kmh": ["lane_keeping_20", "weave_100_driver"]}


@pytest.mark.slow
@pytest.mark.parametrize("kind", list(RUNS))
def test_every_speed_only_scenario_runs_at_its_speed(kind, cars, fmu_dir, tmp_path):
    files, identified = cars
    parameter, factor = SPEED[kind]
    for name in RUNS[kind]:
        vx = Scenario.read(name).parameters.values["vehicle"]["vx"]
        sc = Scenario.load(name, ["scenario.duration=1"], output_interval=0.05)
        s = run.run(sc, tmp_path / name, fmu_dir=fmu_dir, vehicle_file=str(files[kind]), plots=False,
                    identify_cache=identified)
        assert s.ok, (name, s.message)
        speed = s["vehicle"]["speed"]
        assert speed["scenario_m_s"] == speed["run_m_s"] == vx, name
        assert s["vehicle"]["parameters"][parameter] == pytest.approx(vx * factor, rel=1e-12)
        assert speed["measured_m_s"] == pytest.approx(vx, rel=1e-6)         # the probe's dX/dt, driving straight
        assert speed["measured_in_run_m_s"] == pytest.approx(vx, rel=1e-3)
        assert s["internal_model"]["im_vx"] == pytest.approx(vx, rel=1e-6)  # the driver believes that speed
        d = read_results(tmp_path / name / "results.csv")
        assert (d["vehicle.X"][-1] - d["vehicle.X"][0]) / (d["time"][-1] - d["time"][0]) == pytest.approx(vx, rel=2e-3)
        assert not s["vehicle"]["warnings"] and not s.get("warnings")


def _error(capsys, argv) -> str:
    code = cli.main(argv)
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1, err
    assert "Traceback" not in err[0] and "(fix: " in err[0]
    return err[0]


def test_a_speed_only_scenario_needs_the_speed_parameter(cars, fmu_dir, tmp_path, capsys):
    files, _ = cars
    path = tmp_path / "no_speed.toml"
    path.write_text(files["c_deg"].read_text().replace('speed_parameter = "speed"\n', "")
                    .replace('fmu = "', f'fmu = "{files["c_deg"].parent}/'))
    line = _error(capsys, ["run", "dlc_20", "--vehicle", str(path), "--fmus", str(fmu_dir), "--out", str(tmp_path / "o")])
    assert line.startswith(f"cosim: error: {path}: vehicle.speed_parameter: missing: the scenario dlc_20 sets the speed 5.556")
    assert 'add [vehicle] speed_parameter = "NAME"' in line
    assert not (tmp_path / "o").exists()


def test_a_speed_parameter_that_does_not_set_the_speed_is_refused(cars, fmu_dir, tmp_path, capsys):
    """km/h declared for a car that takes m/s: it drives 3.6 times too fast, measured, refused."""
    files, identified = cars
    path = tmp_path / "kmh_wrong.toml"
    path.write_text(files["c_deg"].read_text().replace('speed_parameter = "speed"', 'speed_parameter = '
                    '{ name = "speed", factor = 3.6 }').replace('fmu = "', f'fmu = "{files["c_deg"].parent}/'))
    line = _error(capsys, ["run", "dlc_20", "--vehicle", str(path), "--fmus", str(fmu_dir), "--out", str(tmp_path / "o")])
    assert line.startswith(f"cosim: error: {path}: vehicle.speed_parameter: the car drove at 20 m/s (dX/dt driving "
                           "straight) with speed = 20, but the scenario dlc_20 is for 5.556 m/s"), line


@pytest.mark.slow
def test_another_speed_than_the_scenario_s_is_named_and_warned(cars, fmu_dir, tmp_path, capsys):
    """--set of the speed parameter (in the FMU's km/h) runs at that speed, not silently."""
    files, _ = cars
    out = tmp_path / "out"
    code = cli.main(["run", "step_steer_80", "--vehicle", str(files["kmh"]), "--fmus", str(fmu_dir), "--out", str(out),
                     "--no-plots", "--set", "vehicle.speed_kmh=108", "--set", "scenario.duration=2.5"])
    err = capsys.readouterr().err
    assert code == 0, err
    warning = ("cosim: warning: --set vehicle.speed_kmh drives the car at 30 m/s (108 km/h), the scenario "
               "step_steer_80 is for 22.22 m/s (80 km/h)")
    assert warning in err
    import json
    s = json.loads((out / "summary.json").read_text())
    assert s["vehicle"]["speed"]["run_m_s"] == pytest.approx(30.0) and s["vehicle"]["speed"]["scenario_m_s"] == 80 / 3.6
    assert s["vehicle"]["speed"]["measured_in_run_m_s"] == pytest.approx(30.0, rel=1e-3)
    assert any("108 km/h" in w for w in s["warnings"])
    # --set vehicle.vx (m/s, any car) over a scenario's own speed: named against that speed
    sc = Scenario.load("dlc_20", ["vehicle.vx=10", "scenario.duration=0.5"], output_interval=0.05)
    s = run.run(sc, None, fmu_dir=fmu_dir, vehicle_file=str(files["c_deg"]), plots=False,
                identify_cache=tmp_path / "identified")
    assert s.ok and s["vehicle"]["speed"]["scenario_m_s"] == 50 / 9 and s["vehicle"]["parameters"]["speed"] == 10.0
    assert s["vehicle"]["warnings"] == ["--set vehicle.vx drives the car at 10 m/s (36 km/h), the scenario dlc_20 is "
                                        "for 5.556 m/s (20 km/h): this run (and its reference run) is at the other speed"]


def test_a_missing_fmu_names_the_mapping_the_field_and_the_folder(cars, tmp_path, capsys, fmu_dir):
    files, _ = cars
    folder = files["c_deg"].parent
    path = tmp_path / "typo.toml"
    path.write_text(files["c_deg"].read_text().replace('fmu = "CBicycle.fmu"', f'fmu = "{folder}/CBicycel.fmu"'))
    line = _error(capsys, ["run", "dlc_80", "--vehicle", str(path), "--fmus", str(fmu_dir), "--out", str(tmp_path / "o")])
    assert line.startswith(f"cosim: error: {path}: vehicle.fmu: no FMU 'CBicycel.fmu': looked in {folder}; "
                           "did you mean 'CBicycle.fmu'?"), line
    assert "cosim build" not in line


OWN_PARAMETERS = [name for name, _, _ in scenarios.list_scenarios()[0]
                  if set(Scenario.read(name).parameters.values["vehicle"]) - {"vx"}]


def test_the_scenarios_that_change_the_bicycle_itself_stay_refused(cars, fmu_dir, tmp_path, capsys):
    """dlc_80_pacejka*, dlc_80_front_half, dlc_80_rear_*: their [vehicle] values are VehicleBicycle's."""
    files, _ = cars
    assert len(OWN_PARAMETERS) == 6
    for name in OWN_PARAMETERS:
        key = next(k for k in Scenario.read(name).parameters.values["vehicle"] if k != "vx")
        line = _error(capsys, ["run", name, "--vehicle", str(files["c_deg"]), "--fmus", str(fmu_dir),
                               "--out", str(tmp_path / name)])
        assert f"{name}.toml: vehicle.{key}: sets {key} for VehicleBicycle" in line, line


class _Terminal:
    """stderr of a terminal (isatty), keeping what was written."""

    def __init__(self):
        self.text = ""

    def write(self, s):
        self.text += s

    def flush(self):
        pass

    def isatty(self):
        return True


def test_identifying_shows_a_progress_line_on_a_terminal_only(monkeypatch):
    """identify.progress_line: the simulated seconds of the probe and the manoeuvres, then the fit."""
    from pathlib import Path
    from types import SimpleNamespace

    from cosim.nms.vehicles import identify
    swap = SimpleNamespace(instance=SimpleNamespace(fmu=Path("/x/MyCar.fmu")))
    terminal = _Terminal()
    monkeypatch.setattr("sys.stderr", terminal)
    with identify.progress_line(swap) as bar:
        assert not bar.disable and bar.total == identify.PROBE_SECONDS + identify.manoeuvres(1.0)[0] + 1
        ticks = identify._Ticks(bar, identify.PROBE_SECONDS)
        for t in (0.001, 0.999, 1.0, 2.5):
            ticks.observe(t, [])
        assert bar.n == identify.PROBE_SECONDS + 2                 # whole simulated seconds
    assert "identifying MyCar.fmu" in terminal.text
    with identify.progress_line(swap, show=False) as bar:
        assert bar.disable
    monkeypatch.setattr("sys.stderr", SimpleNamespace(write=lambda s: None, flush=lambda: None, isatty=lambda: False))
    with identify.progress_line(swap) as bar:
        assert bar.disable                                          # not a terminal: no line
