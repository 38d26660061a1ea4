"""The run cache: its key covers every input that can change a result (scenario text, road
files, overrides, step, FMU build, the code that sets up, runs and measures), entries survive
damage, and a Batch serves a repeated run from the cache without computing it again."""
import json
import shutil

import pytest

from cosim.studies import runs
from cosim.master import Slave
from cosim.studies.cache import RunCache
from cosim.studies.runs import Batch, RunSpec, run_one

ROAD = "x,y\n0,0\n50,0\n100,0.5\n150,1.0\n300,1.0\n"
SCENARIO = """[scenario]
name = "csv_road"
description = "a user road"
thesis = "test"
duration = 0.3
road = "road.csv"

[driver]
u_cc = 0.0
"""


@pytest.fixture
def user_scenario(tmp_path):
    (tmp_path / "road.csv").write_text(ROAD)
    path = tmp_path / "csv_road.toml"
    path.write_text(SCENARIO)
    return path


def test_the_key_changes_with_every_input_that_changes_a_result(user_scenario):
    spec = RunSpec(str(user_scenario))
    key = spec.key("build-1")
    assert spec.key("build-1") == key                                           # deterministic
    assert spec.key("build-2") != key                                           # FMU build
    assert RunSpec(str(user_scenario), ("driver.u_cc=0.5",)).key("build-1") != key      # override
    assert RunSpec(str(user_scenario), (), 0.0005).key("build-1") != key              # step
    user_scenario.write_text(SCENARIO.replace("duration = 0.3", "duration = 0.4"))
    assert spec.key("build-1") != key                                           # scenario text
    user_scenario.write_text(SCENARIO)
    (user_scenario.parent / "road.csv").write_text(ROAD.replace("150,1.0", "150,1.2"))
    assert spec.key("build-1") != key                                           # road file content


def test_overrides_that_change_no_value_give_the_key_of_the_run_without_them(user_scenario, fmu_dir):
    """A sweep's reference value, the scenario's own value or an FMU's start value set again is
    the same simulation: one key, computed once. An override that changes a value, the last of
    two to the same parameter, and scenario.KEY overrides (as written, in order) still count."""
    build = runs.fmu_build_id(fmu_dir)
    defaults = runs.fmu_defaults(str(fmu_dir.resolve()), build)
    T_prev = defaults["driver"]["T_prev"]

    def key(*sets):
        return RunSpec(str(user_scenario), sets).key(build, defaults)
    plain = key()
    assert key("driver.u_cc=0.0") == plain                                   # the scenario's value
    assert key(f"driver.T_prev={T_prev!r}") == plain == key("driver.T_prev=0.2")   # the FMU's start value
    assert key("driver.u_cc=0.5", "driver.u_cc=0.0") == plain                # the last one acts
    assert key("driver.u_cc=0.5") != plain and key("driver.u_cc=0.0", "driver.u_cc=0.5") == key("driver.u_cc=0.5")
    assert key("driver.T_prev=0.25") != plain
    assert key("driver.enable_reflexes=true") == plain != key("driver.enable_reflexes=false")
    assert key('scenario.duration=0.3') != plain                             # as written: never dropped
    assert RunSpec(str(user_scenario), ("driver.u_cc=0.0",)).key(build) != plain     # without defaults: as written
    # the premise: a model description's start value is the value the FMU starts with
    for inst, values in defaults.items():
        slave = Slave(inst, runs.wiring.fmu_path(fmu_dir, inst))
        slave.instantiate()
        slave.initialize({}, "test")
        reals = [n for n, v in values.items() if isinstance(v, float)]
        got = slave.fmu.getReal([slave.variables[n].valueReference for n in reals])
        assert got == [values[n] for n in reals], inst
        slave.close()


def test_a_batch_computes_a_sweep_cell_at_the_reference_value_and_the_reference_once(user_scenario, fmu_dir, tmp_path):
    with Batch(fmu_dir, tmp_path / "cache", workers=1, progress=False) as batch:
        reference, cell = batch.run([RunSpec(str(user_scenario)), RunSpec(str(user_scenario), ("driver.u_cc=0.0",))])
        assert batch.computed == 1 and cell == reference and reference["status"] == "ok"


@pytest.mark.parametrize("module, old, new", [
    ("nms/results/metrics.py", "np.mean(y_err ** 2)", "np.mean(np.abs(y_err))"),       # a cost definition
    ("nms_models/road.py", "SPACING = ", "SPACING = 0.5 * "),                     # the road lookup
])
def test_changing_the_cost_or_road_code_invalidates_the_cached_runs(user_scenario, tmp_path, monkeypatch,
                                                                     module, old, new):
    spec = RunSpec(str(user_scenario))
    key = spec.key("build")
    copies = []
    for folder in runs.CODE:
        copies.append(tmp_path / folder.parent.name / folder.name)
        shutil.copytree(folder, copies[-1], ignore=shutil.ignore_patterns("__pycache__"))
    monkeypatch.setattr(runs, "CODE", tuple(copies))
    runs.code_id.cache_clear()
    try:
        assert spec.key("build") == key                     # the same code: the same key
        top, _, inner = module.partition("/")
        path = next(c for c in copies if c.name == top) / inner
        assert old in path.read_text()
        path.write_text(path.read_text().replace(old, new, 1))
        runs.code_id.cache_clear()
        assert spec.key("build") != key
    finally:
        runs.code_id.cache_clear()


def test_a_damaged_entry_is_a_miss_and_entries_are_replaced_whole(tmp_path):
    cache = RunCache(tmp_path)
    assert cache.get("k") is None
    cache.put("k", {"status": "ok", "metrics": {"J_P": 1.5}})
    assert cache.get("k") == {"status": "ok", "metrics": {"J_P": 1.5}}
    (tmp_path / "k.json").write_text('{"status": "o')                          # truncated by a kill
    assert cache.get("k") is None
    assert not list(tmp_path.glob(".*.tmp"))


@pytest.mark.parametrize("entry", ['[1, 2]', '{"status": "ok"}', '{"status": "interrupted", "metrics": {}}',
                                   '{"status": "ok", "metrics": [], "message": ""}', '"ok"', 'null'])
def test_an_entry_of_the_wrong_shape_is_a_miss(tmp_path, entry):
    cache = RunCache(tmp_path)
    (tmp_path / "k.json").write_text(entry)
    assert cache.get("k") is None


def test_a_folder_in_place_of_an_entry_is_a_miss_and_is_replaced(tmp_path):
    cache = RunCache(tmp_path)
    (tmp_path / "k.json").mkdir()
    assert cache.get("k") is None
    assert cache.put("k", {"status": "ok", "metrics": {"J_P": 1.0}, "message": ""})
    assert cache.get("k")["metrics"] == {"J_P": 1.0}


def test_only_what_a_simulation_decided_is_cached(tmp_path):
    """An interrupted run (or one whose worker broke) says nothing about its inputs."""
    cache = RunCache(tmp_path)
    for status in ("ok", "uncontrollable", "failed"):
        assert cache.put(status, {"status": status, "metrics": {}, "message": ""})
        assert cache.get(status)["status"] == status
    assert not cache.put("i", {"status": "interrupted", "metrics": {}, "message": "SIGINT at t = 1 s"})
    assert cache.get("i") is None and not (tmp_path / "i.json").exists()


def test_a_batch_computes_a_run_once_and_then_serves_it_from_the_cache(user_scenario, fmu_dir, tmp_path):
    spec = RunSpec(str(user_scenario))
    with Batch(fmu_dir, tmp_path / "cache", workers=1, progress=False) as batch:
        first, again = batch.run([spec, spec])
        assert batch.computed == 1 and first == again and first["status"] == "ok"
    with Batch(fmu_dir, tmp_path / "cache", workers=1, progress=False) as batch:
        assert batch.run([spec]) == [first]
        assert (batch.computed, batch.cached) == (0, 1)


def test_bad_input_found_in_a_worker_reaches_the_caller_whole_and_nothing_waits_forever(user_scenario, fmu_dir, tmp_path):
    """A UserError raised in a worker process survives pickling (else it breaks the pool), and
    a point whose submission failed does not stay 'in flight' for ever."""
    import pickle
    from cosim.master import StopRun, UserError
    err = pickle.loads(pickle.dumps(UserError("f.toml", "driver.nope", "unknown", "fix it")))
    assert (err.where, err.field, err.problem, err.fix) == ("f.toml", "driver.nope", "unknown", "fix it")
    assert pickle.loads(pickle.dumps(StopRun("uncontrollable", "left the road"))).status == "uncontrollable"
    bad = RunSpec(str(user_scenario), ("driver.nope=1",))
    with Batch(fmu_dir, tmp_path / "cache", workers=1, progress=False) as batch:
        for _ in range(2):                                # the second try is not served a dead future
            with pytest.raises(UserError, match="nope"):
                batch.submit(bad).result(timeout=300)
        assert batch.run([RunSpec(str(user_scenario))])[0]["status"] == "ok"     # the pool still works


def test_runs_into_folders_go_to_the_workers_in_order_and_are_never_computed_twice(user_scenario, fmu_dir, tmp_path):
    """The report's time-series runs (Batch.run_into): written by the workers side by side,
    each summary beside its own folder's results. Their results go into the run cache, so the
    same spec submitted afterwards (a claim's run that is also a figure's) is not computed again,
    and what the cache serves is what computing it in memory gives."""
    jobs = [(RunSpec(str(user_scenario), (f"driver.u_cc={u}",)), tmp_path / f"run_{u}", False) for u in (0.0, 0.5)]
    with Batch(fmu_dir, tmp_path / "cache", workers=2, progress=False) as batch:
        summaries = batch.run_into(jobs)
        assert batch.computed == 0 and len(list((tmp_path / "cache").glob("*.json"))) == 2
        served = batch.run([spec for spec, _, _ in jobs])
        assert (batch.computed, batch.cached) == (0, 2)
    for (_, out, _), summary in zip(jobs, summaries):
        assert summary["status"] == "ok"
        assert (out / "results.csv").stat().st_size > 0
        assert json.loads((out / "summary.json").read_text())["parameters"]["driver"]["u_cc"] == summary["parameters"]["driver"]["u_cc"]
    assert [s["parameters"]["driver"]["u_cc"] for s in summaries] == [0.0, 0.5]
    computed = run_one(jobs[1][0], str(fmu_dir))
    assert served[1]["metrics"] == computed["metrics"] == summaries[1]["metrics"]
    assert served[1]["metrics"]["J_MW"] > 0
