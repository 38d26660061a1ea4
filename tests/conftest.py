"""Shared fixtures: the three FMUs are built once per test session into a temporary folder."""
from __future__ import annotations

import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
# the test FMUs and helpers every test folder may use: trivial FMUs, the C vehicle FMU, its mapping
FIXTURES = ROOT / "tests" / "fixtures"
sys.path[1:1] = [str(FIXTURES), str(FIXTURES / "c_vehicle")]


@pytest.fixture(scope="session")
def fmu_dir(tmp_path_factory) -> Path:
    import build_fmus
    out = tmp_path_factory.mktemp("fmus")
    build_fmus.build(out)
    return out


@pytest.fixture(scope="session")
def run_scenario(fmu_dir, tmp_path_factory):
    """run_scenario(name, **overrides) -> (summary, results table); cached per arguments."""
    from cosim.master import read_results
    from cosim.nms.system import run as nms_run
    from cosim.nms.scenarios import Scenario
    cache = {}

    def run(name, step=None, sets=(), output_interval=None, vehicle_file=None):
        key = (name, step, tuple(sets), output_interval, vehicle_file)
        if key not in cache:
            sc = Scenario.load(name, sets, step=step, output_interval=output_interval)
            out = tmp_path_factory.mktemp(name)
            summary = nms_run.run(sc, out, fmu_dir=fmu_dir, plots=False, vehicle_file=vehicle_file)
            cache[key] = (summary, read_results(out / "results.csv"), out)
        return cache[key]
    return run
