"""Thesis claims of 6.6 and chapter 7, checked on optimisations of our model (issue 3).

Each test runs only the environments, parameter and mood its claim needs, from the same
optimisation files and with the same algorithm as `cosim optimize` and `cosim report`.
"""
from dataclasses import replace
from pathlib import Path

import pytest

from cosim.studies import optimize
from cosim.studies.runs import Batch

pytestmark = pytest.mark.slow
ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def optimum(fmu_dir, tmp_path_factory):
    batch = Batch(fmu_dir, tmp_path_factory.mktemp("claims_cache"), workers=2, progress=False)
    files = {name: optimize.load(str(ROOT / "optimizations" / f"{name}.toml")) for name in ("driver", "steering")}

    def run(name, envs, parameter, mood):
        opt = files[name]
        sub = replace(opt, moods=[mood], environments=[e for e in opt.environments if e["name"] in envs],
                      parameters=[p for p in opt.parameters if p["name"] == parameter])
        return {o["environment"]: o["optimum"] for o in optimize.run(sub, batch)}
    yield run
    batch.close()


def test_optimal_cocontraction_for_physical_workload_is_zero_everywhere(optimum):
    assert optimum("driver", ("dlc", "lane_keeping", "hf_8Hz"), "u_cc", "PW") == {
        "dlc": 0.0, "lane_keeping": 0.0, "hf_8Hz": 0.0}


def test_8_Hz_disturbance_lowers_the_performance_optimal_spindle_gain(optimum):
    o = optimum("driver", ("lane_keeping", "hf_8Hz"), "u_spin", "P")
    assert o["hf_8Hz"] < o["lane_keeping"]


@pytest.mark.xfail(strict=True, reason="expected disagreement (docs/results.md): in our model P under the "
                   "5000 N pulse keeps improving up to P_y = 12 rad/m, while the lane change saturates the "
                   "limiter and fails there; the thesis' delay-driven instability does not appear in lane keeping")
def test_disturbances_need_a_lower_lateral_error_gain_than_the_lane_change(optimum):
    o = optimum("driver", ("dlc", "lane_keeping", "hf_8Hz"), "P_y", "P")
    assert o["lane_keeping"] < o["dlc"] and o["hf_8Hz"] < o["dlc"]


def test_physical_workload_prefers_the_lowest_assist_in_the_80_kmh_lane_change(optimum):
    assert optimum("steering", ("dlc_80",), "K_assist", "PW")["dlc_80"] < 0.5


def test_without_disturbance_the_physical_workload_optimal_damping_is_zero(optimum):
    o = optimum("steering", ("dlc_20", "dlc_80"), "b_sw", "PW")
    # "0" to the optimiser's resolution: at 80 km/h the optimum is 0.044 Nm s/rad, where PW is
    # 1.4e-4 below its value at b_sw = 0 and rises by 2 % towards b_sw = 1 (measured)
    assert o["dlc_20"] < 0.05 and o["dlc_80"] < 0.05
