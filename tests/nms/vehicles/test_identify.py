"""Your own vehicle FMU, done right (cosim/nms/vehicles/identify.py, vehicle_units.py, run.swapped_vehicle):
the driver learns the car, the mapping is checked against units and axes and probed, and a
swapped run keeps its costs and says what it drove.

Three vehicle FMUs:
    ours          our VehicleBicycle through a mapping file (ports left out: our names)
    c_deg         the C test FMU CBicycle: other names, steering in degrees, stiffer tyres,
                  lighter (cf 180000, cr 200000, mass 1500)
    sae_nonlinear the C test FMU CBicycleSAE: SAE axes (factor -1 on the lateral and yaw
                  ports), magic-formula tyres of 120000 / 140000 N/rad at zero slip
"""
from __future__ import annotations

import json
import math
import os
import zipfile
from pathlib import Path

import numpy as np
import pytest

from cosim import cli
from cosim.master import read_results
from cosim.nms.vehicles import identify
from cosim.master.model_description import file_digest
from cosim.nms.vehicles.mapping import load_vehicle_swap

from build_c_vehicle import build_c_vehicle_fmu  # noqa: E402

HERE = Path(__file__).resolve().parent
TABLE2 = {"m": 1700.0, "Iz": 2500.0, "a": 1.44, "b": 1.448, "C_f": 60000.0, "C_r": 60000.0}
DEG = 180.0 / math.pi

C_PORTS = """delta_front = { name = "steer_deg", factor = 57.29577951308232 }
F_dist_front = "side_force"
Fy_front = "front_force"
alpha_front = "front_slip"
X = "pos_x"
Y = "pos_y"
psi = "heading"
yaw_rate = "yaw_vel"
vy = "lat_vel"
ay = "lat_acc"
"""
SAE_PORTS = """delta_front = { name = "road_wheel_angle", factor = -1.0 }
F_dist_front = { name = "lateral_force_front", factor = -1.0 }
Fy_front = { name = "Fy_axle_front", factor = -1.0 }
alpha_front = { name = "slip_front", factor = -1.0 }
X = "x_global"
Y = { name = "y_global", factor = -1.0 }
psi = { name = "yaw_angle", factor = -1.0 }
yaw_rate = { name = "yaw_velocity", factor = -1.0 }
vy = { name = "v_lateral", factor = -1.0 }
ay = { name = "a_lateral", factor = -1.0 }
"""
# truth: the equivalent bicycle each FMU is (its small-signal stiffnesses for the magic formula)
TRUE = {"ours": TABLE2, "c_deg": {**TABLE2, "m": 1500.0, "C_f": 180000.0, "C_r": 200000.0},
        "sae_nonlinear": {**TABLE2, "C_f": 120000.0, "C_r": 140000.0}}


def vehicle_text(kind: str, fmu: str) -> str:
    head = f"# {kind}: a vehicle FMU for the tests\n[vehicle]\nfmu = {fmu!r}\n"
    if kind == "ours":
        return head                                          # every port has our name
    if kind == "c_deg":
        return head + "\n[vehicle.ports]\n" + C_PORTS + \
            "\n[vehicle.parameters]\ncf = 180000.0\ncr = 200000.0\nmass = 1500.0\n"
    return head.replace("[vehicle]\n", '[vehicle]\naxes = "SAE"\nspeed_parameter = "speed"\n') + \
        "\n[vehicle.ports]\n" + SAE_PORTS


@pytest.fixture(scope="module")
def vehicles(tmp_path_factory, fmu_dir):
    """kind -> (folder, mapping file) for the three FMUs."""
    out = tmp_path_factory.mktemp("vehicles")
    fmus = {"ours": fmu_dir / "VehicleBicycle.fmu", "c_deg": build_c_vehicle_fmu(out),
            "sae_nonlinear": build_c_vehicle_fmu(out, "sae_nonlinear")}
    files = {}
    for kind, fmu in fmus.items():
        path = out / f"{kind}.toml"
        path.write_text(vehicle_text(kind, os.path.relpath(fmu, out)))
        files[kind] = path
    return out, files


def _one_error(capsys, argv) -> tuple[int, str]:
    code = cli.main(argv)
    err = capsys.readouterr().err
    assert "Traceback" not in err, err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    return code, lines[0]


# -- identification ----------------------------------------------------------------------------

@pytest.mark.parametrize("kind", ["ours", "c_deg", "sae_nonlinear"])
def test_identify_recovers_the_bicycle_and_writes_it_into_the_file(kind, vehicles, capsys):
    _, files = vehicles
    path = files[kind]
    assert cli.main(["identify", "--vehicle", str(path)]) == 0
    printed = capsys.readouterr().out
    assert "VAF yaw rate" in printed and f"-> [identified] of {path}" in printed
    text = path.read_text()
    assert text.startswith(f"# {kind}: a vehicle FMU for the tests")       # the user's file kept
    swap = load_vehicle_swap(str(path))
    ident = swap.identified
    assert ident["key"] == swap.key(file_digest(swap.instance.fmu))
    for name, true in TRUE[kind].items():
        assert ident["parameters"][name] == pytest.approx(true, rel=0.01), name
    assert ident["driver"]["im_vx"] == pytest.approx(80 / 3.6, rel=1e-6)
    assert ident["driver"]["im_C_f"] == ident["parameters"]["C_f"]
    # an exact linear model: (almost) every bit of the response; the magic formula at 0.1 g: 99.99 %
    assert min(ident["vaf"].values()) > (0.9999 if kind == "sae_nonlinear" else 0.999999)
    # the input hold told apart: our FMU extrapolates its inputs, the C FMUs hold them
    assert ident["input_hold"] == ("linear" if kind == "ours" else "zero")


def test_identify_at_another_speed_needs_and_uses_the_speed_parameter(vehicles, capsys):
    _, files = vehicles
    code, line = _one_error(capsys, ["identify", "--vehicle", str(files["c_deg"]), "--speed", "10"])
    assert code == 2 and line.startswith("cosim: error: --speed: 10.0: ") and "speed_parameter" in line
    assert cli.main(["identify", "--vehicle", str(files["sae_nonlinear"]), "--speed", "10", "--no-write"]) == 0
    assert "at 10 m/s" in capsys.readouterr().out


def test_lateral_state_space_is_the_bicycle():
    """nms_models.vehicle.lateral_state_space, the fitted model: its steady state is the closed-form
    yaw gain, and each column is the derivative of the nonlinear-form model (linear tyres)."""
    from nms_models.vehicle import BicycleVehicle
    model = BicycleVehicle.from_parameters({"C_f": 90000.0, "C_r": 110000.0})
    A, B, C, D = model.lateral_state_space()
    steady = D - C @ np.linalg.solve(A, B)
    assert steady[0, 0] == pytest.approx(model.steady_state_yaw_rate_gain(), rel=1e-12)
    assert steady[1, 0] == pytest.approx(model.vx * steady[0, 0], rel=1e-12)
    x = [0.01, 0.02, 0.0, 0.0, 0.0]
    for u in ([0.003, 0.0], [0.0, 400.0]):
        dx = model.derivatives(x, *u)
        assert A @ x[:2] + B @ u == pytest.approx(dx[:2], rel=1e-12)
        assert (C @ x[:2] + D @ u)[1] == pytest.approx(model.outputs(x, *u)[2], rel=1e-12)


# -- the mapping against the declared units and axes -----------------------------------------

def _mapping(tmp_path, vehicles, kind, old, new, extra=""):
    folder, files = vehicles
    text = files[kind].read_text()
    text = text.split("\n[identified]")[0]
    assert old in text
    path = tmp_path / "vehicle.toml"
    path.write_text(text.replace(old, new).replace("fmu = '", f"fmu = '{folder}/") + extra)
    return path


@pytest.mark.parametrize("kind, old, new, field, says", [
    ("c_deg", "factor = 57.29577951308232", "factor = 1.0", "vehicle.ports.delta_front.factor",
     "contradicts the unit of 'steer_deg' (deg)"),
    ("c_deg", 'yaw_rate = "yaw_vel"', 'yaw_rate = { name = "yaw_vel", factor = 57.3 }', "vehicle.ports.yaw_rate.factor",
     "needs 1.0"),
    ("c_deg", 'Fy_front = "front_force"', 'Fy_front = { name = "front_force", factor = 1000.0 }',
     "vehicle.ports.Fy_front.factor", "(N)"),
    ("c_deg", 'Y = "pos_y"', 'Y = { name = "pos_y", factor = -1.0 }', "vehicle.ports.Y.factor",
     "has the sign of SAE axes, but the file declares ISO8855 axes"),
    ("c_deg", 'X = "pos_x"', 'X = "heading"', "vehicle.ports.X", "'heading' is in rad, not a unit of m"),
    ("sae_nonlinear", 'Y = { name = "y_global", factor = -1.0 }', 'Y = "y_global"', "vehicle.ports.Y.factor",
     "has the sign of ISO 8855 axes, but the file declares SAE axes"),
    ("ours", "[vehicle]\n", "[vehicle]\n", "vehicle.ports.delta_front.factor", "(rad)"),
])
def test_a_mapping_that_contradicts_the_declared_units_is_refused(kind, old, new, field, says, vehicles, fmu_dir,
                                                                   tmp_path, capsys):
    extra = "\n[vehicle.ports]\ndelta_front = { name = \"delta_front\", factor = 57.3 }\n" if kind == "ours" else ""
    path = _mapping(tmp_path, vehicles, kind, old, new, extra)
    out = tmp_path / "out"
    code, line = _one_error(capsys, ["run", "dlc_80", "--vehicle", str(path), "--fmus", str(fmu_dir), "--out",
                                     str(out), "--no-plots"])
    assert code == 2
    assert line.startswith(f"cosim: error: {path}: {field}: "), line
    assert says in line and "(fix: " in line, line
    assert not out.exists()


def test_a_rounded_degree_factor_passes(vehicles, tmp_path):
    path = _mapping(tmp_path, vehicles, "c_deg", "factor = 57.29577951308232", "factor = 57.3")
    swap = load_vehicle_swap(str(path))
    from cosim.master.model_description import ModelDescription
    from cosim.nms.vehicles.units import check_mapping
    check_mapping(swap, ModelDescription.read(swap.instance.fmu, swap.where, "vehicle.fmu"))


def _without_units(fmu: Path, target: Path):
    """The FMU with every unit declaration removed from its model description."""
    import re
    with zipfile.ZipFile(fmu) as src, zipfile.ZipFile(target, "w") as dst:
        for item in src.namelist():
            data = src.read(item)
            if item == "modelDescription.xml":
                md = re.sub(r' unit="[^"]*"', "", data.decode())
                md = re.sub(r"<UnitDefinitions>.*?</UnitDefinitions>", "", md, flags=re.S)
                data = md.encode()
            dst.writestr(item, data)


@pytest.mark.parametrize("old, new, field, says", [
    ("factor = 57.29577951308232", "factor = 1.0", "vehicle.ports.delta_front", "steady yaw-rate gain is"),
    ('yaw_rate = "yaw_vel"', 'yaw_rate = { name = "yaw_vel", factor = 57.29577951308232 }', "vehicle.ports.yaw_rate",
     "psi' / yaw_rate = 0.01745"),
    ('ay = "lat_acc"', 'ay = { name = "lat_acc", factor = 9.80665 }', "vehicle.ports.ay", "ay / (vx yaw_rate) = 9.8"),
    ('psi = "heading"', 'psi = { name = "heading", factor = 57.29577951308232 }', "vehicle.ports.psi", "psi' / yaw_rate = 57.3"),
    ('Fy_front = "front_force"', 'Fy_front = { name = "front_force", factor = 0.001 }', "vehicle.ports.Fy_front",
     "times the m ay b / L of the fitted bicycle"),
])
def test_the_probe_catches_a_wrong_scale_where_no_unit_is_declared(old, new, field, says, vehicles, fmu_dir,
                                                                     tmp_path, capsys):
    folder, _ = vehicles
    _without_units(folder / "CBicycle.fmu", tmp_path / "CBicycle.fmu")
    path = _mapping(tmp_path, vehicles, "c_deg", old, new)
    path.write_text(path.read_text().replace(f"fmu = '{folder}/CBicycle.fmu'", "fmu = 'CBicycle.fmu'"))
    code, line = _one_error(capsys, ["identify", "--vehicle", str(path), "--no-write"])
    assert code == 2
    assert line.startswith(f"cosim: error: {path}: {field}: "), line
    assert says in line and "(fix: check" in line, line


def test_the_probe_names_a_steer_of_the_wrong_sign(monkeypatch, vehicles):
    """A car that turns right on a left steer, every output consistent with every other (an FMU
    whose steering sign is not that of its axes): the probe's lateral outputs mirrored, its
    steering input not."""
    _, files = vehicles
    swap = load_vehicle_swap(str(files["c_deg"]))
    real = identify._drive

    def mirrored(swap_, duration, delta, force, *progress):
        d = real(swap_, duration, delta, force, *progress)
        return {k: (-v if k not in ("t", "X") else v) for k, v in d.items()}
    monkeypatch.setattr(identify, "_drive", mirrored)
    with pytest.raises(Exception) as err:
        identify.probe(swap)
    assert err.value.field == "vehicle.ports.delta_front" and "turned the car right" in err.value.problem


# -- runs with the swapped vehicles ----------------------------------------------------------

def _run(capsys, vehicle: Path, scenario: str, fmu_dir, out: Path, *sets) -> dict:
    argv = ["run", scenario, "--vehicle", str(vehicle), "--fmus", str(fmu_dir), "--out", str(out), "--no-plots"]
    for s in sets:
        argv += ["--set", s]
    code = cli.main(argv)
    err = capsys.readouterr().err
    assert code == 0, err
    return json.loads((out / "summary.json").read_text())


NOMINAL = 'scenario.internal_model_copy="nominal"'


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["ours", "c_deg", "sae_nonlinear"])
def test_the_driver_that_learnt_the_car(kind, vehicles, fmu_dir, tmp_path, capsys):
    """dlc_80 and lane_keeping_relaxed with each vehicle: the driver believing the identified
    bicycle (adapted) and Table 2's (nominal). Every swapped run records its vehicle and the
    driver's beliefs, and has its costs, normalised by the same scenario's reference run with
    the same vehicle."""
    _, files = vehicles
    path = files[kind]
    if "[identified]" not in path.read_text():
        assert cli.main(["identify", "--vehicle", str(path)]) == 0
    swap = load_vehicle_swap(str(path))
    results = {}
    for scenario in ("dlc_80", "lane_keeping_relaxed"):
        for belief, sets in (("identified", ()), ("table2", (NOMINAL,))):
            s = _run(capsys, path, scenario, fmu_dir, tmp_path / f"{scenario}_{belief}", *sets)
            assert s["status"] == "ok", s["message"]
            results[scenario, belief] = s
            v = s["vehicle"]
            assert v["sha256"] == file_digest(swap.instance.fmu) and v["fmi_version"] == "2.0"
            assert v["model_name"] == {"ours": "VehicleBicycle", "c_deg": "CBicycle", "sae_nonlinear": "CBicycleSAE"}[kind]
            assert v["axes"] == ("SAE" if kind == "sae_nonlinear" else "ISO8855")
            assert v["identified"]["parameters"] == swap.identified["parameters"]
            believed = {k: s["internal_model"][f"im_{k}"] for k in TABLE2}
            assert believed == (swap.identified["parameters"] if belief == "identified" else TABLE2)
            m = s["metrics"]
            assert {"P", "MW", "PW", "TOT"} <= set(m) and m["reference_vehicle"] == str(path)
            if belief == "identified":                       # the reference is the run itself
                assert m["TOT"] == pytest.approx(3.0, rel=1e-12)
    dlc, lk = ((results[s, "identified"]["metrics"], results[s, "table2"]["metrics"])
               for s in ("dlc_80", "lane_keeping_relaxed"))
    if kind == "ours":
        # identified within 1e-4 of Table 2: the two drivers are the same driver
        for a, b in (dlc, lk):
            assert a["J_P"] == pytest.approx(b["J_P"], rel=1e-3) and a["J_MW"] == pytest.approx(b["J_MW"], rel=1e-3)
    else:
        # a driver who knows the stiffer car: lane keeping tracks better with less effort; in the
        # lane change the driver's total cost is lower (Table 2's belief makes the driver steer
        # a car it thinks sluggish: tighter path, far more effort; docs/results.md)
        assert lk[0]["J_P"] < lk[1]["J_P"] and lk[0]["max_abs_lateral_error_m"] < lk[1]["max_abs_lateral_error_m"]
        assert lk[0]["J_MW"] < lk[1]["J_MW"]
        assert dlc[0]["TOT"] < dlc[1]["TOT"] and dlc[0]["J_MW"] < 0.8 * dlc[1]["J_MW"]


@pytest.mark.slow
def test_our_bicycle_through_a_mapping_is_our_bicycle(vehicles, fmu_dir, run_scenario, tmp_path, capsys):
    _, files = vehicles
    swapped = _run(capsys, files["ours"], "dlc_80", fmu_dir, tmp_path / "swapped")
    native, table, _ = run_scenario("dlc_80")
    a, b = read_results(tmp_path / "swapped" / "results.csv"), table
    assert np.max(np.abs(a["vehicle.Y"] - b["vehicle.Y"])) < 1e-3      # beliefs 1e-4 apart
    assert swapped["metrics"]["J_P"] == pytest.approx(native["metrics"]["J_P"], rel=2e-3)


# -- what the user wrote, named; stale and hand-given beliefs -----------------------------------

def test_set_vehicle_sets_the_swapped_fmu(vehicles, fmu_dir, tmp_path, capsys):
    _, files = vehicles
    out = tmp_path / "out"
    code, line = _one_error(capsys, ["run", "dlc_80", "--vehicle", str(files["c_deg"]), "--fmus", str(fmu_dir),
                                     "--out", str(out), "--set", "vehicle.relax_len=0.0"])
    assert code == 2 and line.startswith("cosim: error: --set: vehicle.relax_len: CBicycle.fmu has no variable"), line
    s = _run(capsys, files["c_deg"], "dlc_80", fmu_dir, out, "vehicle.cf=150000", "scenario.duration=1")
    assert s["vehicle"]["parameters"]["cf"] == 150000.0 and s["parameters"]["vehicle"]["cf"] == 150000.0
    # the file's [identified] is for cf = 180000: stale, identified anew for this car
    assert s["vehicle"]["identified"]["source"].startswith("identified")
    assert s["internal_model"]["im_C_f"] == pytest.approx(150000.0, rel=1e-4)


def test_scenario_vehicle_values_name_the_scenario_file(vehicles, fmu_dir, tmp_path, capsys):
    _, files = vehicles
    code, line = _one_error(capsys, ["run", "dlc_80_pacejka", "--vehicle", str(files["c_deg"]), "--fmus",
                                     str(fmu_dir), "--out", str(tmp_path / "o")])
    assert code == 2 and "dlc_80_pacejka.toml: vehicle.tyre_model: " in line and "--set vehicle.NAME" in line


def test_beliefs_given_in_the_file_win(vehicles, fmu_dir, tmp_path, capsys):
    folder, files = vehicles
    path = tmp_path / "vehicle.toml"
    path.write_text(files["c_deg"].read_text().replace("fmu = '", f"fmu = '{folder}/").split("\n[identified]")[0]
                    + "\n[driver]\nim_C_f = 100000.0\n")
    s = _run(capsys, path, "dlc_80", fmu_dir, tmp_path / "out", "scenario.duration=1")
    assert s["internal_model"]["im_C_f"] == 100000.0
    assert s["internal_model"]["im_C_r"] == pytest.approx(200000.0, rel=1e-4)     # the rest identified
    assert s["vehicle"]["driver_beliefs"].startswith(f"[driver] of {path}")


def test_an_unwritable_vehicle_file_is_named(vehicles, monkeypatch, tmp_path, capsys):
    folder, files = vehicles
    path = tmp_path / "vehicle.toml"
    path.write_text(files["c_deg"].read_text().replace("fmu = '", f"fmu = '{folder}/"))

    def refuse(*_):
        raise PermissionError(13, "Permission denied")
    monkeypatch.setattr(identify, "write_text", refuse)
    code, line = _one_error(capsys, ["identify", "--vehicle", str(path)])
    assert code == 2 and line.startswith(f"cosim: error: {path}: identified: cannot write") and "--no-write" in line
