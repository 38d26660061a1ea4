"""`cosim run SCENARIO --vehicle FILE`: a third-party FMI 2.0 co-simulation vehicle FMU
(the hand-written C FMU CBicycle, tests/fixtures/c_vehicle) replaces our pythonfmu VehicleBicycle.

CBicycle has its own variable names and takes the steering angle in degrees, so the mapping
file must rename every canonical port and scale delta_front by 180/pi.
"""
from __future__ import annotations

import os
import zipfile
from pathlib import Path

import numpy as np
import pytest

from cosim import cli
from cosim.master import read_results
from cosim.nms.system import run
from cosim.nms import scenarios as scenario
from cosim.nms.vehicles.mapping import load_vehicle_swap
from cosim.nms.system.wiring import VEHICLE_INPUTS, VEHICLE_OUTPUTS

from build_c_vehicle import build_c_vehicle_fmu  # noqa: E402

from c_vehicle_mapping import C_PORTS, CANONICAL_COLUMNS, DEG_PER_RAD, SPEED, mapping_text  # noqa: E402,F401


@pytest.fixture(scope="module")
def c_vehicle(tmp_path_factory):
    """(directory, CBicycle.fmu, complete mapping TOML next to it)."""
    out = tmp_path_factory.mktemp("c_vehicle")
    fmu = build_c_vehicle_fmu(out)
    assert set(C_PORTS) == set(VEHICLE_INPUTS + VEHICLE_OUTPUTS)   # every canonical port mapped
    toml = out / "c_vehicle.toml"
    toml.write_text(mapping_text(fmu.name))                        # fmu relative to the TOML
    return out, fmu, toml


def test_mapping_file_is_complete_and_exact(c_vehicle):
    _, _, toml = c_vehicle
    swap = load_vehicle_swap(str(toml)).instance
    assert swap.start_values == {"speed": SPEED}
    assert swap.port("delta_front").variable == "steer_deg"
    assert swap.port("delta_front").factor == DEG_PER_RAD
    assert {c: p.variable for c, p in swap.ports.items()} == C_PORTS


def test_dlc_completes_with_a_c_vehicle_fmu(c_vehicle, fmu_dir, tmp_path_factory):
    _, _, toml = c_vehicle
    out_c = tmp_path_factory.mktemp("dlc_80_cbicycle")
    summary = run.run(scenario.read("dlc_80"), out_c, fmu_dir=fmu_dir, vehicle_file=str(toml),
                         plots=False)
    assert summary["status"] == "ok", summary.get("message")
    assert summary["metrics"]["limiter_clipped_samples"] == 0
    c = read_results(out_c / "results.csv")
    for col in CANONICAL_COLUMNS:
        assert col in c, f"{col} missing from results.csv: {sorted(c)}"
    assert not any(name.startswith("vehicle.") and name not in CANONICAL_COLUMNS for name in c), \
        "an FMU-specific vehicle column leaked into results.csv"
    assert np.all(np.isfinite(c["vehicle.Y"]))
    assert np.ptp(c["vehicle.Y"]) > 3.0            # it did change lanes (ISO 3888-1: ~3.5 m)
    assert c["vehicle.X"][-1] == pytest.approx(SPEED * 7.0, rel=0.02)

    # the same scenario with our own pythonfmu bicycle
    out_ours = tmp_path_factory.mktemp("dlc_80_ours")
    ours_summary = run.run(scenario.read("dlc_80"), out_ours, fmu_dir=fmu_dir, plots=False)
    assert ours_summary["status"] == "ok", ours_summary.get("message")
    ours = read_results(out_ours / "results.csv")
    np.testing.assert_array_equal(c["time"], ours["time"])
    dy = float(np.max(np.abs(c["vehicle.Y"] - ours["vehicle.Y"])))
    # Same linear bicycle physics and parameters; CBicycle holds its inputs over a macro step,
    # ours extrapolates them linearly. Measured (step 1 ms, 701 samples): max |dY| = 1.176e-3 m
    # (max |dX| = 1.2e-4 m, max |dpsi| = 3.4e-4 rad); it scales with the step (0.59 mm at
    # 0.5 ms, 2.34 mm at 2 ms), as a hold-vs-extrapolation difference does.
    # Bound = 3 mm, about 2.6x the measurement.
    assert dy < 3e-3, f"max |Y_C - Y_ours| = {dy:.3e} m"


# -- bad input: one line on stderr naming the mapping file and the field ------------------------

def _cli_error(capsys, mapping: Path, fmu_dir: Path, out: Path, field: str) -> str:
    code = cli.main(["run", "dlc_80", "--vehicle", str(mapping), "--fmus", str(fmu_dir),
                     "--out", str(out), "--no-plots"])
    captured = capsys.readouterr()
    assert code != 0
    assert code == 2
    assert "Traceback" not in captured.err
    lines = captured.err.strip("\n").splitlines()
    assert len(lines) == 1, captured.err
    line = lines[0]
    assert line.startswith(f"cosim: error: {mapping}: {field}: "), line
    assert "(fix: " in line, line
    assert captured.out == ""
    assert not (out / "results.csv").exists()
    return line


def _write_mapping(tmp_path: Path, fmu: Path, ports=None, name="vehicle.toml") -> Path:
    path = tmp_path / name
    path.write_text(mapping_text(os.path.relpath(fmu, tmp_path), ports))
    return path


def test_error_unknown_fmu_variable(c_vehicle, fmu_dir, tmp_path, capsys):
    _, fmu, _ = c_vehicle
    mapping = _write_mapping(tmp_path, fmu, {**C_PORTS, "Y": "pos_yy"})
    line = _cli_error(capsys, mapping, fmu_dir, tmp_path / "out", "vehicle.ports.Y")
    assert "'pos_yy'" in line and "pos_y" in line


def test_error_wrong_causality(c_vehicle, fmu_dir, tmp_path, capsys):
    _, fmu, _ = c_vehicle
    mapping = _write_mapping(tmp_path, fmu, {**C_PORTS, "delta_front": "pos_x"})
    line = _cli_error(capsys, mapping, fmu_dir, tmp_path / "out", "vehicle.ports.delta_front")
    assert "'pos_x'" in line and "output" in line and "input" in line


def test_error_unknown_canonical_port(c_vehicle, fmu_dir, tmp_path, capsys):
    _, fmu, _ = c_vehicle
    mapping = _write_mapping(tmp_path, fmu, {**C_PORTS, "steering_angle": "x"})
    line = _cli_error(capsys, mapping, fmu_dir, tmp_path / "out", "vehicle.ports.steering_angle")
    assert "delta_front" in line         # the fix lists the canonical ports


def test_error_fmu_file_missing(fmu_dir, tmp_path, capsys):
    mapping = _write_mapping(tmp_path, tmp_path / "NoSuchVehicle.fmu")
    line = _cli_error(capsys, mapping, fmu_dir, tmp_path / "out", "vehicle.fmu")
    assert "NoSuchVehicle.fmu" in line


def _model_exchange_only(fmu: Path, target: Path):
    """CBicycle with its <CoSimulation> element replaced by <ModelExchange>."""
    with zipfile.ZipFile(fmu) as src:
        md = src.read("modelDescription.xml").decode()
        lib = src.read("binaries/linux64/CBicycle.so")
    start = md.index("<CoSimulation")
    end = md.index("/>", start) + 2
    md = md[:start] + '<ModelExchange modelIdentifier="CBicycle"/>' + md[end:]
    with zipfile.ZipFile(target, "w") as z:
        z.writestr("modelDescription.xml", md)
        z.writestr("binaries/linux64/CBicycle.so", lib)


@pytest.mark.parametrize("kind", ["text_renamed", "zip_not_fmu", "model_exchange_only"])
def test_error_not_an_fmi2_cosimulation_fmu(kind, c_vehicle, fmu_dir, tmp_path, capsys):
    _, fmu, _ = c_vehicle
    bad = tmp_path / f"{kind}.fmu"
    if kind == "text_renamed":
        bad.write_text("this is a text file, not an FMU\n")
    elif kind == "zip_not_fmu":
        with zipfile.ZipFile(bad, "w") as z:
            z.writestr("readme.txt", "no modelDescription.xml in here")
    else:
        _model_exchange_only(fmu, bad)
    mapping = _write_mapping(tmp_path, bad)
    line = _cli_error(capsys, mapping, fmu_dir, tmp_path / "out", "vehicle.fmu")
    assert f"{kind}.fmu" in line and "FMI 2.0 co-simulation" in line


def test_error_malformed_toml(fmu_dir, tmp_path, capsys):
    mapping = tmp_path / "vehicle.toml"
    mapping.write_text('[vehicle]\nfmu = "CBicycle.fmu"\n[vehicle.ports\nY = "pos_y"\n')
    line = _cli_error(capsys, mapping, fmu_dir, tmp_path / "out", "TOML")
    assert "line 3" in line


@pytest.mark.parametrize("port", ["ay", "alpha_front", "F_dist_front"])
def test_error_unconnected_port_to_unknown_variable(port, c_vehicle, fmu_dir, tmp_path, capsys):
    _, fmu, _ = c_vehicle
    mapping = _write_mapping(tmp_path, fmu, {**C_PORTS, port: "no_such_var"})
    _cli_error(capsys, mapping, fmu_dir, tmp_path / "out", f"vehicle.ports.{port}")


def test_scenario_vehicle_parameters_do_not_silently_vanish_with_a_swap(c_vehicle, fmu_dir, tmp_path, capsys):
    """dlc_20 sets vx for the car; a mapping without speed_parameter cannot give it: an error
    naming the fix, not a 80 km/h run."""
    _, _, mapping = c_vehicle
    code = cli.main(["run", "dlc_20", "--vehicle", str(mapping), "--fmus", str(fmu_dir),
                 "--out", str(tmp_path / "out"), "--no-plots"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1
    assert f"{mapping}: vehicle.speed_parameter: missing: the scenario dlc_20 sets the speed 5.556 m/s" in err[0]
    assert "speed_parameter = \"NAME\"" in err[0]
