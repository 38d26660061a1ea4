"""cosim run --error-estimate, --algorithm adaptive --tolerance: what the user sees."""
import json

import numpy as np

from cosim import cli
from cosim.master import read_results

SHORT = ["--set", "scenario.duration=1.5", "--no-plots"]


def test_the_estimate_is_in_the_summary_and_on_one_line(fmu_dir, tmp_path, capsys):
    out = tmp_path / "run"
    assert cli.main(["run", "dlc_80", "--out", str(out), "--fmus", str(fmu_dir), "--error-estimate", *SHORT]) == 0
    line = [x for x in capsys.readouterr().out.splitlines() if x.startswith("coupling error")]
    assert len(line) == 1 and "vehicle.Y" in line[0] and "driver.T_hand" in line[0]
    summary = json.loads((out / "summary.json").read_text())
    est = summary["coupling_error"]["vehicle.Y"]
    assert est["method"] == "richardson" and est["max_abs"] > 0 and 1.5 < est["order"] < 2.5
    assert summary["numerics"]["macro_steps"] == 1500
    assert "driver.T_hand x steering.sw_rate" in summary["coupling_indicator"]["energy_residual"]


def test_the_adaptive_master_records_its_steps_on_the_output_points(fmu_dir, tmp_path, capsys):
    out = tmp_path / "adaptive"
    assert cli.main(["run", "dlc_80", "--out", str(out), "--fmus", str(fmu_dir), "--algorithm", "adaptive",
                     "--tolerance", "1e-2", *SHORT]) == 0
    numerics = json.loads((out / "summary.json").read_text())["numerics"]
    assert numerics["algorithm"] == "adaptive Jacobi" and numerics["rollback"] is True
    assert numerics["macro_steps"] == numerics["accepted"] + numerics["rejected"] < 1500
    assert numerics["max_step_taken"] <= 0.004
    t = read_results(out / "results.csv")["time"]
    np.testing.assert_allclose(t, np.arange(len(t)) * 0.01, atol=1e-12)
    assert t[-1] == 1.5


def test_a_tolerance_without_the_adaptive_master_is_refused(fmu_dir, tmp_path, capsys):
    code = cli.main(["run", "dlc_80", "--out", str(tmp_path / "x"), "--fmus", str(fmu_dir), "--tolerance", "1e-3"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "--algorithm adaptive" in err[0]
