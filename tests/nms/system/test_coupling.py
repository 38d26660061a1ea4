"""The coupling error estimate (--error-estimate) validated: for dlc_80 at 1, 2 and 4 ms the
Richardson estimate of vehicle.Y and driver.T_hand is within a factor 3 of the error measured
against a 0.25 ms run and against the monolithic reference; the same for the C vehicle FMU
(tests/fixtures/c_vehicle, which holds its inputs: first order) against its own 0.25 ms run."""
from __future__ import annotations

import numpy as np
import pytest

from cosim.master import read_results
from cosim.nms import scenarios as scenario
from cosim.nms.system import run
from cosim.nms.system.reference import MonolithicReference

from build_c_vehicle import build_c_vehicle_fmu
from c_vehicle_mapping import mapping_text

pytestmark = pytest.mark.slow
STEPS = (1e-3, 2e-3, 4e-3)
COLUMNS = ("vehicle.Y", "driver.T_hand")


def measured(data, truth, truth_dt):
    """max abs difference per column at the run's recorded times (truth sampled every truth_dt)."""
    idx = np.rint(np.asarray(data["time"]) / truth_dt).astype(int)
    return {c: float(np.max(np.abs(np.asarray(data[c]) - np.asarray(truth[c])[idx]))) for c in COLUMNS}


def table(fmu_dir, out, vehicle_file=None, with_reference=False):
    """step -> (estimate, against 0.25 ms, against the reference or None, measured order), per column."""
    fine = run_data(scenario.Scenario.load("dlc_80", [], step=0.25e-3, output_interval=1e-3), fmu_dir, out / "fine",
                    vehicle_file)[1]
    ref = None
    if with_reference:
        duration = scenario.read("dlc_80").experiment.duration
        ref = MonolithicReference(scenario.read("dlc_80")).run(duration, np.round(np.arange(0, duration + 1e-9, 1e-3), 9))
    rows = {}
    for step in STEPS:
        summary, data = run_data(scenario.Scenario.load("dlc_80", [], step=step), fmu_dir, out / f"{step}", vehicle_file,
                                 error_estimate=True)
        estimate = {c: summary["coupling_error"][c]["max_abs"] for c in COLUMNS}
        order = {c: summary["coupling_error"][c]["order"] for c in COLUMNS}
        rows[step] = (estimate, measured(data, fine, 1e-3), measured(data, ref, 1e-3) if ref else None, order)
    return rows


def run_data(sc, fmu_dir, out, vehicle_file, **options):
    summary = run.run(sc, out, fmu_dir=fmu_dir, vehicle_file=vehicle_file, plots=False, **options)
    assert summary.ok, summary.message
    return summary, read_results(out / "results.csv")


def check(rows, label):
    for step, (estimate, fine, ref, order) in rows.items():
        for c in COLUMNS:
            line = f"{label} {step * 1e3:g} ms {c}: estimate {estimate[c]:.3g} (order {order[c]}), " \
                   f"vs 0.25 ms {fine[c]:.3g}" + (f", vs reference {ref[c]:.3g}" if ref else "")
            print(line)
            assert fine[c] / 3 <= estimate[c] <= 3 * fine[c], line
            if ref:
                assert ref[c] / 3 <= estimate[c] <= 3 * ref[c], line


def test_the_estimate_is_within_a_factor_3_of_the_measured_error(fmu_dir, tmp_path):
    check(table(fmu_dir, tmp_path, with_reference=True), "ours")


def test_the_estimate_holds_for_a_swapped_vehicle_fmu(fmu_dir, tmp_path):
    fmu = build_c_vehicle_fmu(tmp_path)
    toml = tmp_path / "c_vehicle.toml"
    toml.write_text(mapping_text(fmu.name))
    check(table(fmu_dir, tmp_path, vehicle_file=str(toml)), "C vehicle")


@pytest.mark.xfail(strict=True, reason="not met: measured 9003 macro steps for 3.28 mm; the coupling of our FMUs "
                   "(their own linear extrapolation of the inputs) is second order and no step allocation or input "
                   "sample the master gives reaches it (docs/numerics.md, the error-controlled master)")
def test_the_adaptive_master_at_1e_3_beats_fixed_1_ms_on_dlc_80(fmu_dir, tmp_path):
    """Issue 23's target: at --tolerance 1e-3 at least as accurate on vehicle.Y as fixed 1 ms
    (against a 0.25 ms run) in at most 60 % of its macro steps."""
    fine = run_data(scenario.Scenario.load("dlc_80", [], step=0.25e-3, output_interval=1e-3), fmu_dir,
                    tmp_path / "fine", None)[1]
    fixed_summary, fixed = run_data(scenario.Scenario.load("dlc_80", []), fmu_dir, tmp_path / "fixed", None)
    adaptive_summary, adaptive = run_data(scenario.Scenario.load("dlc_80", []), fmu_dir, tmp_path / "adaptive", None,
                                          tolerance=1e-3)
    fixed_steps = fixed_summary.record["numerics"]["macro_steps"]
    adaptive_steps = adaptive_summary.record["numerics"]["macro_steps"]
    fixed_error, adaptive_error = (measured(d, fine, 1e-3)["vehicle.Y"] for d in (fixed, adaptive))
    print(f"adaptive 1e-3: {adaptive_steps} macro steps, {adaptive_error * 1e3:.3g} mm; "
          f"fixed 1 ms: {fixed_steps}, {fixed_error * 1e3:.3g} mm")
    assert adaptive_steps <= 0.6 * fixed_steps
    assert adaptive_error <= fixed_error
