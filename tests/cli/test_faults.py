"""A vehicle FMU that breaks mid-run: `cosim run dlc_80 --vehicle MAPPING` with the C test
vehicle CBicycle (tests/fixtures/c_vehicle) and its injected faults (fault_time, fault_kind):

    1  every output NaN from fault_time on        4  pos_y = +inf from fault_time on
    2  fmi2DoStep returns fmi2Discard, logged     3  fmi2DoStep returns fmi2Error, no message
    0  no fault (the control)

Each fault must end the run with exit code 4 and one line on stderr naming the instance, the
port or the call, and the cause; the output folder holds the partial results of the faulty run
(strict JSON, no non-finite cell, nothing after the fault) and no stale file of an earlier run.
"""
from __future__ import annotations

import csv
import json
import math
import os
import re
import sys
from pathlib import Path

import pytest

from cosim import cli
from cosim.nms.vehicles import identify
from cosim.master.model_description import file_digest
from cosim.nms.system.run import RUN_FILES, UNITS_FILE
from cosim.nms.vehicles.mapping import load_vehicle_swap

sys.path.insert(0, str(Path(__file__).resolve().parent))
from build_c_vehicle import build_c_vehicle_fmu  # noqa: E402
from c_vehicle_mapping import C_PORTS, mapping_text  # noqa: E402

FAULT_TIME = 0.5
DURATION = 1.0          # --set scenario.duration: the fault at 0.5 s is mid-run
CLEAN_DURATION = 0.3    # the earlier run into the same folder
OUTPUT_INTERVAL = 0.01  # dlc_80's recording interval
STEP = 0.001            # dlc_80's macro step

NONE, NAN_OUTPUTS, STEP_DISCARD, STEP_ERROR_SILENT, POS_Y_INF = range(5)
DISCARD_REASON = "tyre model left its valid range"


@pytest.fixture(scope="module")
def c_vehicle(tmp_path_factory):
    """(directory, CBicycle.fmu), built once for this module."""
    out = tmp_path_factory.mktemp("c_vehicle_faults")
    return out, build_c_vehicle_fmu(out)


def _fault_mapping(folder: Path, fmu: Path, kind: int, fault_time: float = FAULT_TIME) -> Path:
    """A complete --vehicle mapping with the fault parameters in [vehicle.parameters]."""
    path = folder / f"vehicle_fault_{kind}.toml"
    text = mapping_text(os.path.relpath(fmu, folder))
    assert text.rstrip().splitlines()[-2] == "[vehicle.parameters]"     # the last table: append to it
    path.write_text(text + f"fault_kind = {kind}\nfault_time = {fault_time!r}\n")
    _identified_before_the_fault(folder, fmu, path)
    return path


def _identified_before_the_fault(folder: Path, fmu: Path, path: Path):
    """[identified] of the clean FMU in the faulty mapping, under the faulty mapping's key: the
    car as it was identified before its fault, so that the fault strikes in the scenario run
    (an FMU that fails in its identification: test_a_fault_in_the_identification_fails)."""
    clean = folder / "vehicle_clean.toml"
    clean.write_text(mapping_text(os.path.relpath(fmu, folder)))
    sha = file_digest(fmu)
    result = identify.equivalent_bicycle(load_vehicle_swap(str(clean)), sha)
    faulty = load_vehicle_swap(str(path))
    identify.write_identified(faulty, {**result, "key": faulty.key(sha)}, sha, "test")


def _cosim_run(capsys, mapping: Path, fmu_dir: Path, out: Path, duration: float, plots: bool = False):
    argv = ["run", "dlc_80", "--vehicle", str(mapping), "--fmus", str(fmu_dir), "--out", str(out),
            "--set", f"scenario.duration={duration!r}"]
    if not plots:
        argv.insert(-2, "--no-plots")
    code = cli.main(argv)
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def _reject_constant(name):
    raise ValueError(f"non-standard JSON constant {name}")


def _strict_json(path: Path) -> dict:
    return json.loads(path.read_text(), parse_constant=_reject_constant)


def _results(path: Path) -> tuple[list[str], list[list[str]]]:
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    return rows[0], rows[1:]


def _files(out: Path) -> set[str]:
    return {p.name for p in out.iterdir() if not p.name.startswith(".")}


def _one_line(err: str) -> str:
    assert "Traceback" not in err, err
    lines = err.strip("\n").splitlines()
    assert len(lines) == 1, f"expected one line on stderr, got {len(lines)}:\n{err}"
    return lines[0]


def _fault_time_in(line: str) -> float:
    m = re.search(r"t = ([-+0-9.eE]+) s", line)
    assert m, f"no 't = ... s' in {line!r}"
    return float(m.group(1))


def _clean_earlier_run(capsys, c_vehicle, fmu_dir, out) -> set[str]:
    """A clean short run WITH plots into out: the files a faulty run must not leave behind."""
    folder, fmu = c_vehicle
    code, _, err = _cosim_run(capsys, _fault_mapping(folder, fmu, NONE), fmu_dir, out, CLEAN_DURATION,
                              plots=True)
    assert code == 0, err
    earlier = _files(out)
    assert {"results.csv", "summary.json", "path.png"} <= earlier, earlier
    assert _strict_json(out / "summary.json")["status"] == "ok"
    return earlier


def _faulty_run(capsys, c_vehicle, fmu_dir, tmp_path, kind):
    """Clean run with plots, then the faulty run with --no-plots into the same folder.
    Returns (exit code, the stderr line, out folder, files of the earlier run)."""
    folder, fmu = c_vehicle
    out = tmp_path / "out"
    earlier = _clean_earlier_run(capsys, c_vehicle, fmu_dir, out)
    code, stdout, err = _cosim_run(capsys, _fault_mapping(folder, fmu, kind), fmu_dir, out, DURATION)
    assert code == 4, f"exit code {code}, stderr: {err!r}"
    return code, _one_line(err), out, earlier


def _check_partial_outputs(out: Path, earlier: set[str], last_time_below: float) -> dict:
    """The folder holds the faulty run's partial results and nothing stale of the earlier run."""
    assert (out / "results.csv").is_file() and (out / "summary.json").is_file()
    new = _files(out)
    stale = sorted(earlier & new - {"results.csv", UNITS_FILE, "summary.json"})   # the faulty run writes these
    assert not stale, f"files of the earlier run left beside the partial results: {stale}"
    assert not (out / "path.png").exists(), "stale path.png of the earlier run (with plots) is still there"
    assert new <= set(RUN_FILES), new
    manifest = json.loads((out / ".cosim-files.json").read_text())
    assert set(manifest["files"]) == new, manifest

    summary = _strict_json(out / "summary.json")
    assert summary["status"] == "failed", summary.get("status")
    assert summary["partial"] is True
    assert summary["duration"] == DURATION               # the faulty run's summary, not the earlier one's

    header, rows = _results(out / "results.csv")
    assert header[0] == "time"
    assert list(json.loads((out / UNITS_FILE).read_text())) == header    # the partial run's columns, not the earlier's
    assert rows, "results.csv has no sample"
    for i, row in enumerate(rows, start=2):
        assert len(row) == len(header), f"results.csv line {i}: {len(row)} cells, header {len(header)}"
        bad = [(header[j], cell) for j, cell in enumerate(row) if not math.isfinite(float(cell))]
        assert not bad, f"results.csv line {i} (t = {row[0]}): non-finite cells {bad}"
    times = [float(r[0]) for r in rows]
    assert times[-1] > CLEAN_DURATION + OUTPUT_INTERVAL, "results.csv is the earlier run's"
    assert times[-1] < last_time_below, f"results.csv goes on to t = {times[-1]} s, after the fault"
    return summary


# -- kinds 1 and 4: a non-finite output ---------------------------------------------------------

@pytest.mark.parametrize("kind, value, ports", [
    (NAN_OUTPUTS, "nan", {p: v for p, v in C_PORTS.items() if p not in ("delta_front", "F_dist_front")}),
    (POS_Y_INF, "inf", {"Y": "pos_y"}),
], ids=["nan_outputs", "pos_y_inf"])
def test_non_finite_output_fails_naming_instance_port_value_and_time(kind, value, ports, c_vehicle,
                                                                     fmu_dir, tmp_path, capsys):
    _, line, out, earlier = _faulty_run(capsys, c_vehicle, fmu_dir, tmp_path, kind)
    assert line.startswith("cosim: failed:"), line
    assert "vehicle" in line, line
    named = [p for p, v in ports.items()
             if re.search(rf"\b{re.escape(p)}\b", line) or re.search(rf"\b{re.escape(v)}\b", line)]
    assert named, f"no port of {sorted(ports)} (nor its FMU variable) named in {line!r}"
    assert re.search(rf"\b{value}\b", line), f"value {value} not named in {line!r}"
    t = _fault_time_in(line)
    assert abs(t - FAULT_TIME) <= STEP + 1e-9, f"fault reported at t = {t} s, injected at {FAULT_TIME} s"
    assert str(out) in line                           # where the partial results are

    summary = _check_partial_outputs(out, earlier, last_time_below=FAULT_TIME + OUTPUT_INTERVAL + 1e-3)
    header, rows = _results(out / "results.csv")
    assert float(rows[-1][0]) < t, "a row at or after the reported fault time was recorded"
    message = summary["message"]
    assert "vehicle" in message, message
    assert any(re.search(rf"\b{re.escape(p)}\b", message) or re.search(rf"\b{re.escape(ports[p])}\b", message)
               for p in named), f"summary message does not name the port: {message!r}"


# -- kind 2: fmi2Discard with the FMU's own reason --------------------------------------------

def test_discarded_step_reports_the_fmus_own_reason(c_vehicle, fmu_dir, tmp_path, capsys):
    _, line, out, earlier = _faulty_run(capsys, c_vehicle, fmu_dir, tmp_path, STEP_DISCARD)
    assert line.startswith("cosim: failed:"), line
    assert DISCARD_REASON in line, line
    assert "vehicle" in line, line
    assert "('vehicle', 'fmi2DoStep')" not in line, line
    assert abs(_fault_time_in(line) - FAULT_TIME) <= STEP + 1e-9, line
    summary = _check_partial_outputs(out, earlier, last_time_below=FAULT_TIME + OUTPUT_INTERVAL + 1e-3)
    assert DISCARD_REASON in summary["message"], summary["message"]


# -- kind 3: fmi2Error without any message ------------------------------------------------------

def test_silent_step_error_names_instance_call_and_status(c_vehicle, fmu_dir, tmp_path, capsys):
    _, line, out, earlier = _faulty_run(capsys, c_vehicle, fmu_dir, tmp_path, STEP_ERROR_SILENT)
    assert line.startswith("cosim: failed:"), line
    for word in ("vehicle", "fmi2DoStep", "fmi2Error"):
        assert word in line, f"{word!r} not in {line!r}"
    assert "no message" in line, f"does not say the FMU logged no message: {line!r}"
    assert "('vehicle', 'fmi2DoStep'" not in line, line
    summary = _check_partial_outputs(out, earlier, last_time_below=FAULT_TIME + OUTPUT_INTERVAL + 1e-3)
    assert "fmi2DoStep" in summary["message"] and "vehicle" in summary["message"], summary["message"]


# -- kind 0: the control ------------------------------------------------------------------------

def test_no_fault_kind_with_a_fault_time_completes(c_vehicle, fmu_dir, tmp_path, capsys):
    folder, fmu = c_vehicle
    out = tmp_path / "out"
    code, _, err = _cosim_run(capsys, _fault_mapping(folder, fmu, NONE), fmu_dir, out, DURATION)
    assert code == 0, err
    assert err == ""
    summary = _strict_json(out / "summary.json")
    assert summary["status"] == "ok" and "partial" not in summary
    assert summary["parameters"]["vehicle"]["fault_kind"] == NONE
    assert summary["parameters"]["vehicle"]["fault_time"] == FAULT_TIME
    header, rows = _results(out / "results.csv")
    assert float(rows[-1][0]) == pytest.approx(DURATION)
    assert all(math.isfinite(float(cell)) for row in rows for cell in row)


def test_default_fault_parameters_mean_never(c_vehicle, fmu_dir, tmp_path, capsys):
    """Without fault_* in the mapping the FMU's defaults apply: kind 0, fault_time 1e300."""
    folder, fmu = c_vehicle
    mapping = tmp_path / "vehicle.toml"
    mapping.write_text(mapping_text(os.path.relpath(fmu, tmp_path)))
    code, _, err = _cosim_run(capsys, mapping, fmu_dir, tmp_path / "out", CLEAN_DURATION)
    assert code == 0, err
    params = _strict_json(tmp_path / "out" / "summary.json")["parameters"]["vehicle"]
    assert params["fault_kind"] == 0 and params["fault_time"] >= 1e300


def test_fault_kind_out_of_range_is_refused_by_the_fmu(c_vehicle, fmu_dir, tmp_path, capsys):
    """CBicycle refuses fault_kind 5 in fmi2ExitInitializationMode, logging why: a failed run
    before its first sample, the FMU's message on stderr."""
    folder, fmu = c_vehicle
    out = tmp_path / "out"
    code, _, err = _cosim_run(capsys, _fault_mapping(folder, fmu, 5), fmu_dir, out, DURATION)
    line = _one_line(err)
    assert code == 4, f"exit code {code}, stderr: {err!r}"
    assert "vehicle" in line and "fault_kind" in line and "got 5" in line, line
    assert not (out / "results.csv").exists()


# -- numpy warnings inside our FMUs: into summary.json, not onto stderr -------------------------

def test_numpy_warning_inside_an_fmu_goes_to_the_summary_not_stderr(tmp_path, capsys):
    """An FMU whose Python code makes numpy overflow in every step (the trivial FMU Warner, run
    with cosim simulate: no value of our FMUs' plausible ranges makes numpy warn, and a visual
    delay of 1e-300 s, which once did, is refused before the run, interpretation C10): numpy's
    RuntimeWarning goes into summary.json, never onto stderr."""
    from cosim.master import Instance, SystemStructure
    from cosim.master.ssp.write import write_ssp
    from trivial_fmus import build as build_trivial
    (tmp_path / "fmus").mkdir()
    fmus = build_trivial(tmp_path / "fmus", ["Warner"])
    ssp = write_ssp(tmp_path / "warner.ssp", "warner", SystemStructure({"warner": Instance("warner", fmus["Warner"], {})},
                                                                       ()), stop_time=0.1, step=0.01)
    out = tmp_path / "out"
    code = cli.main(["simulate", str(ssp), "--out", str(out)])
    err = capsys.readouterr().err
    assert "Warning" not in err, err
    assert code == 0, err
    assert err == ""
    summary = _strict_json(out / "summary.json")
    warnings_ = summary.get("warnings")
    assert warnings_, f"no 'warnings' in summary.json: {sorted(summary)}"
    assert any(w.startswith("RuntimeWarning: ") and "overflow" in w for w in warnings_), warnings_


def test_a_fault_in_the_identification_fails(c_vehicle, fmu_dir, tmp_path, capsys):
    """A swapped vehicle is probed and identified before the scenario runs (cosim/nms/vehicles/identify.py):
    an FMU that breaks there ends the command as a failed run (exit 4, not bad input), in one
    line naming the mapping file, the identification and the FMU's own reason; nothing written."""
    folder, fmu = c_vehicle
    mapping = tmp_path / "vehicle.toml"
    mapping.write_text(mapping_text(os.path.relpath(fmu, tmp_path)) + f"fault_kind = {STEP_DISCARD}\nfault_time = 0.5\n")
    out = tmp_path / "out"
    code, stdout, err = _cosim_run(capsys, mapping, fmu_dir, out, DURATION)
    line = _one_line(err)
    assert code == 4, line
    assert line.startswith(f"cosim: failed: {mapping}: the vehicle FMU failed in its identification run at t = 0.50"), line
    assert DISCARD_REASON in line and "nothing to show" in line, line
    assert not out.exists() or not (out / "results.csv").exists()
    code = cli.main(["identify", "--vehicle", str(mapping)])
    assert code == 4 and DISCARD_REASON in _one_line(capsys.readouterr().err)
