"""A C++ co-simulation master, libcosim (Open Simulation Platform, through libcosimpy), runs
the SSP of `cosim export` and computes what `cosim run` computes."""
import subprocess
import sys

import pytest

from cosim import cli
from cosim.master import read_results

pytest.importorskip("libcosimpy")

LIBCOSIM_RUN = """
import json, sys
from libcosimpy.CosimExecution import CosimExecution
from libcosimpy.CosimObserver import CosimObserver
from libcosimpy.CosimLogging import log_output_level, CosimLogLevel
log_output_level(CosimLogLevel.ERROR)
ex = CosimExecution.from_ssp_file(ssp_path=sys.argv[1], step_size=int(1e6))      # 1 ms in ns
observer = CosimObserver.create_last_value()
ex.add_observer(observer=observer)
assert ex.simulate_until(target_time=int(float(sys.argv[2]) * 1e9))
out = {}
for slave in ex.slave_infos():
    name = slave.name.decode()
    variables = [v for v in ex.slave_variables(slave.index) if v.causality == 2 and v.type == 0]  # Real outputs
    values = observer.last_real_values(slave_index=slave.index, variable_references=[v.reference for v in variables])
    out.update({f"{name}.{v.name.decode()}": x for v, x in zip(variables, values)})
print(json.dumps(out))
"""


def test_libcosim_runs_the_exported_ssp_to_cosim_runs_results(fmu_dir, tmp_path, capsys):
    """A C++ master needs no LD_PRELOAD of a libpython; libcosim hands the FMUs steps computed
    from nanoseconds (jitter of 1e-16 s), which must not count as step changes."""
    sets = ["--set", "scenario.duration=2"]
    assert cli.main(["export", "dlc_80", "--ssp", str(tmp_path / "dlc.ssp"), "--fmus", str(fmu_dir), *sets]) == 0
    assert cli.main(["run", "dlc_80", "--out", str(tmp_path / "run"), "--fmus", str(fmu_dir), "--no-plots",
                     "--output-interval", "0.5", *sets]) == 0
    capsys.readouterr()
    proc = subprocess.run([sys.executable, "-c", LIBCOSIM_RUN, str(tmp_path / "dlc.ssp"), "2"], cwd=tmp_path,
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
    import json
    theirs = json.loads(proc.stdout.strip().splitlines()[-1])
    ours = read_results(tmp_path / "run" / "results.csv")
    compared = [c for c in ours if c != "time"]
    assert set(compared) <= set(theirs)
    assert abs(ours["vehicle.Y"][-1]) > 0.1
    for column in compared:                          # results.csv holds 10 significant digits
        assert theirs[column] == pytest.approx(ours[column][-1], rel=1e-8, abs=1e-12), column
