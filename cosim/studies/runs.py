"""Many runs: a disk cache of completed runs and parallel executors (local processes or Dask).

A run is a RunSpec (scenario + --set overrides + step). Its cache key covers every input that
can change its result: the scenario file's text, the content of a road CSV it uses, the
overrides as they act (an INSTANCE.PARAM override that sets the value the run has anyway, such
as a sweep's reference value, is none: that simulation is computed once), the step, the FMU
build (the bytes of the three FMUs) and the source of the code that sets up, runs and measures
it (cosim/master, cosim/nms, nms_models). A rerun or a sweep that was
killed resumes without recomputing anything it finished; a changed cost definition or road
file is computed anew. Each entry is written atomically (temporary file + rename): a kill
never leaves half an entry; an entry of the wrong shape is recomputed. Only what a simulation
decided is cached (ok, uncontrollable, failed), never a run that was interrupted or whose
worker broke. Simulations are deterministic, so the executor changes no number.

Interruption: the workers ignore SIGINT (the terminal sends it to the whole process group; the
parent decides), the parent stops them when a study is interrupted (Batch.abort), and a worker
whose parent died ends itself within a second, so that no worker outlives a killed study.
"""
from __future__ import annotations

import functools
import hashlib
import json
import os
import threading
import time
from concurrent.futures import Future, ProcessPoolExecutor
from dataclasses import dataclass
from multiprocessing.context import SpawnContext, SpawnProcess
from pathlib import Path

from nms_models.road import NAMED_ROADS

from .. import interrupt, resources
from ..master import UserError
from ..master.model_description import ModelDescription, file_digest
from ..nms import scenarios
from ..nms.results import metrics
from ..nms.system import build, run, wiring
from ..nms.vehicles.mapping import load_vehicle_swap
from ..nms.vehicles.swapped import swapped_vehicle
from ..runner.summary import RunSummary, Status
from .cache import CACHEABLE, RunCache

DEFAULT_CACHE = resources.default_cache_dir()      # .cache/runs of a clone (cosim/resources.py)
CODE = (resources.PACKAGE / "master", resources.PACKAGE / "runner", resources.PACKAGE / "nms",
        resources.NMS_MODELS)   # what code_id hashes


@functools.lru_cache(maxsize=1)
def code_id() -> str:
    """Hash of the code below the studies: master, NMS set-up (metrics, wiring, run) and the
    physics cores the set-up calls directly (roads, input shapes), rebuilt FMUs or not."""
    h = hashlib.sha256()
    for folder in CODE:
        for path in sorted(folder.rglob("*.py")):
            h.update(path.relative_to(folder).as_posix().encode())
            h.update(path.read_bytes())
    return h.hexdigest()[:16]


@dataclass(frozen=True)
class RunSpec:
    scenario: str                    # name in scenarios/ or a TOML path
    sets: tuple[str, ...] = ()       # INSTANCE.PARAM=VALUE (or scenarios.KEY=VALUE)
    step: float | None = None
    vehicle: str | None = None       # a --vehicle file: your vehicle FMU in place of ours

    def load(self) -> scenarios.Scenario:
        return scenarios.Scenario.load(self.scenario, self.sets, step=self.step)

    def key(self, build: str, defaults: dict | None = None) -> str:
        """defaults: instance -> {parameter: start value} of the FMUs (fmu_defaults); with them,
        overrides that change no value the run uses (a sweep's reference value, the scenario's
        own value) give the key of the run without them: the same simulation is computed once."""
        sc = self.load()
        road = sc.experiment.road
        driver_road = sc.parameters.values["driver"].get("road", road)
        roads = [Path(r).read_text() for r in {road, driver_road} if r not in NAMED_ROADS]
        vehicle = None
        if self.vehicle is not None:        # the mapping file's text and the bytes of its FMU
            swap = load_vehicle_swap(self.vehicle)
            vehicle = [swap.path.read_text(), file_digest(swap.instance.fmu)]
        # a swapped vehicle's parameters are its FMU's, whose defaults are not ours: every --set of them acts
        sets = sorted(self.sets) if defaults is None else \
            self.acting_sets(sc, defaults if self.vehicle is None else {**defaults, "vehicle": {}})
        blob = json.dumps([sc.file.read_text(), sorted(roads), sets, self.step, build, code_id()]
                          + ([vehicle] if vehicle else []))
        return hashlib.sha256(blob.encode()).hexdigest()[:24]

    def acting_sets(self, sc: scenarios.Scenario, defaults: dict) -> list[str]:
        """The overrides as they act on the run (sc: this spec loaded): the scenarios.KEY ones as
        written and in their order (each may change anything), then every start value that differs
        from the one without any INSTANCE.PARAM override (the scenario's, else the FMU's)."""
        scenario_sets = [s for s in self.sets if s.partition(".")[0].strip() == "scenario"]
        if len(scenario_sets) == len(self.sets):
            return scenario_sets
        base = scenarios.Scenario.load(self.scenario, scenario_sets, step=self.step)   # sc's numerics: checked alike
        acting = []
        for inst, values in sc.parameters.values.items():
            for name, value in values.items():
                before = base.parameters.values[inst].get(name, defaults.get(inst, {}).get(name, _UNSET))
                if not _same_value(value, before):
                    acting.append(f"{inst}.{name}={value!r}")
        return scenario_sets + sorted(acting)


_UNSET = object()


def _same_value(a, b) -> bool:
    """Equal as start values: numbers by value (a TOML 1 is the FMU's 1.0), else equal and of one type."""
    numbers = all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in (a, b))
    return float(a) == float(b) if numbers else (type(a) is type(b) and a == b)


@functools.lru_cache(maxsize=8)
def fmu_defaults(fmu_dir: str, build: str) -> dict:
    """instance -> {parameter: start value} of the FMUs of a build, from their model descriptions."""
    return {inst: ModelDescription.read(wiring.fmu_path(Path(fmu_dir), inst), field=f"{inst}.fmu").parameter_values({})
            for inst in wiring.INSTANCES}


def fmu_build_id(fmu_dir: Path) -> str:
    """Hash of the FMU files: a rebuilt FMU invalidates the cache."""
    h = hashlib.sha256()
    build.check_built(fmu_dir)
    for instance in wiring.INSTANCES:
        h.update(file_digest(wiring.fmu_path(fmu_dir, instance)).encode())
    return h.hexdigest()[:16]


def cached_run(spec: RunSpec, fmu_dir: Path, cache_dir: Path = DEFAULT_CACHE) -> dict:
    """One run in this process, through the cache (e.g. a scenario's reference run)."""
    cache = RunCache(cache_dir, "--cache")
    build = fmu_build_id(fmu_dir)
    key = spec.key(build, fmu_defaults(str(Path(fmu_dir).resolve()), build))
    hit = cache.get(key)
    if hit is None:
        hit = run_one(spec, str(fmu_dir), str(cache.identified))
        cache.put(key, hit)
    return hit


def run_one(spec: RunSpec, fmu_dir: str, identify_cache: str | None = None) -> dict:
    """One simulation in memory (no files, no plots): status, message, metrics; a swapped
    vehicle's identification cached in identify_cache (the run cache's identified/)."""
    return result_of(run.run(spec.load(), None, fmu_dir=Path(fmu_dir), vehicle_file=spec.vehicle, plots=False,
                             identify_cache=Path(identify_cache) if identify_cache else None))


def result_of(summary: RunSummary) -> dict:
    """What the cache keeps of a run's summary: a plain dict of strings and numbers (JSON on
    disk, pickled to and from the workers), the status as its string."""
    return {"status": summary.status.value, "message": summary.message,
            "metrics": summary.metrics, "wall_seconds": summary.record.get("wall_seconds")}


def run_into(spec: RunSpec, out: str, fmu_dir: str, plots: bool, identify_cache: str | None = None) -> dict:
    """One simulation written to a folder (results.csv, summary.json, plots): its summary."""
    return run.run(spec.load(), Path(out), fmu_dir=Path(fmu_dir), vehicle_file=spec.vehicle, plots=plots,
                   identify_cache=Path(identify_cache) if identify_cache else None)


class _QuietSpawnProcess(SpawnProcess):
    """A worker that starts with SIGINT and SIGTERM blocked, until its initializer ignores SIGINT
    (interrupt.ignore_in_worker): the executor starts workers whenever it wants more, also at
    the moment a Ctrl-C reaches the process group."""

    def start(self):
        with interrupt.blocked_while_starting_a_worker():
            super().start()


class _QuietSpawn(SpawnContext):
    Process = _QuietSpawnProcess


def _worker_start(parent: int):
    """Initialiser of a worker process: SIGINT is the parent's to handle, and the worker ends
    itself once its parent is gone (reparented: SIGKILL of the parent leaves no orphan)."""
    interrupt.ignore_in_worker()

    def watch():
        while os.getppid() == parent:
            time.sleep(0.5)
        os._exit(1)
    threading.Thread(target=watch, name="parent-watch", daemon=True).start()


def normalised_costs(m: dict, reference: str, step: float, fmu_dir: Path, cache_dir=None,
                     vehicle: str | None = None, sets: tuple = ()) -> dict:
    """P, MW, PW and TOT of a run's metrics against its reference run (computed once, cached);
    empty when the reference run is not ok. With a swapped vehicle the reference drives the
    same vehicle (the --vehicle file and the --set vehicle.* values given in sets)."""
    ref = cached_run(RunSpec(reference, tuple(sets), step, vehicle), Path(fmu_dir), cache_dir or DEFAULT_CACHE)
    if ref["status"] != Status.OK:
        return {}
    return {**metrics.normalised(m, ref["metrics"]), "reference_run": reference,
            **({"reference_vehicle": vehicle} if vehicle else {})}


def reference_costs(sc: scenarios.Scenario, fmu_dir: Path, vehicle: str | None = None, sets=(), cache_dir=None):
    """run.run's extra_metrics for a scenario with a reference run: summary -> the run's
    normalised costs (normalised_costs); None when the scenario names no reference run. With a
    swapped vehicle the reference drives it too, with the --set vehicle.* values among `sets`."""
    if not sc.costs.reference:
        return None
    vehicle_sets = tuple(x for x in sets if x.startswith("vehicle.")) if vehicle else ()
    return lambda summary: normalised_costs(summary["metrics"], sc.costs.reference, sc.numerics.step, fmu_dir,
                                            cache_dir, vehicle=vehicle, sets=vehicle_sets)


def vehicle_record(vehicle: str | None) -> dict:
    """{"vehicle": mapping file, FMU, its sha256} of a study's swapped vehicle; {} for ours."""
    if vehicle is None:
        return {}
    swap = load_vehicle_swap(vehicle)
    return {"vehicle": {"file": str(swap.path), "fmu": str(swap.instance.fmu), "sha256": file_digest(swap.instance.fmu)}}


class Batch:
    """Submit RunSpecs; cached results return at once, the rest run on the executor.

    workers: local processes (default: all cores); scheduler: a dask.distributed address
    (the workers must see the same FMU folder). Thread-safe: optimisations of several moods
    submit concurrently, and a point already in flight is computed once.
    """

    def __init__(self, fmu_dir: Path, cache_dir: Path = DEFAULT_CACHE, workers: int | None = None,
                 scheduler: str | None = None, progress: bool = True):
        self.fmu_dir = str(Path(fmu_dir).resolve())
        self.build = fmu_build_id(self.fmu_dir)
        self.defaults = fmu_defaults(self.fmu_dir, self.build)
        self.cache = RunCache(cache_dir, "--cache")
        self.computed = self.cached = 0
        self.uncached = 0                 # results the cache could not store
        self._lock = threading.Lock()
        self._inflight: dict[str, Future] = {}
        self._progress = progress
        self._bar = None
        self._closed = False
        self.client = None
        if scheduler:
            try:
                from dask.distributed import Client
            except ImportError:
                raise UserError("--scheduler", scheduler, "dask.distributed is not installed",
                                "pip install 'nms-cosim[cluster]', or leave out --scheduler for local workers") from None
            try:
                self.client = Client(scheduler, timeout=10)
            except OSError as err:
                raise UserError("--scheduler", scheduler, f"cannot reach the scheduler: {err}",
                                "give the address of a running dask scheduler (tcp://host:8786)") from None
            self.pool = None
        else:
            self.pool = ProcessPoolExecutor(max_workers=workers or os.cpu_count(), mp_context=_QuietSpawn(),
                                            initializer=_worker_start, initargs=(os.getpid(),))

    def close(self):
        """Wait for the runs in flight, then stop the workers."""
        self._closed = True
        if self.pool is not None:
            self.pool.shutdown(cancel_futures=True)
        self._close_rest()

    def abort(self):
        """Stop at once (an interrupted or failed study): queued runs cancelled, workers killed;
        what they were computing is reported "interrupted" and never cached."""
        self._closed = True
        if self.pool is not None:
            workers = list((self.pool._processes or {}).values())    # the executor has no public kill
            self.pool.shutdown(wait=False, cancel_futures=True)
            for p in workers:
                p.terminate()
            for p in workers:
                p.join(timeout=5)
        self._close_rest()

    def _close_rest(self):
        if self.client is not None:
            self.client.close()
        if self._bar is not None:
            self._bar.close()

    def __enter__(self):
        return self

    def __exit__(self, exc_type, *exc):
        self.abort() if exc_type is not None else self.close()

    def check(self, spec: RunSpec):
        """Everything about a run that can be checked without running it: the scenario, its
        overrides and size, every parameter name against the FMUs; a swapped vehicle identified
        here (into the cache's identified/, a progress line on a terminal), once per car."""
        sc = spec.load()
        vehicle = swapped_vehicle(sc, spec.vehicle, self.cache.identified, self._progress) if spec.vehicle else None
        build.prepare(sc, Path(self.fmu_dir), vehicle=vehicle)

    def check_target(self, target: str, where: str, field: str, vehicle: str | None = None):
        """A study's INSTANCE.PARAM names a parameter of one of our FMUs (vehicle.*: of the
        swapped vehicle's FMU, with a --vehicle mapping)."""
        inst, _, name = target.partition(".")
        if inst not in wiring.INSTANCES or not name:
            raise UserError(where, field, f"'{target}' is not INSTANCE.PARAMETER",
                            f"e.g. driver.u_cc (instances: {', '.join(wiring.INSTANCES)})")
        fmu = load_vehicle_swap(vehicle).instance.fmu if vehicle and inst == "vehicle" else \
            wiring.fmu_path(self.fmu_dir, inst)
        try:
            ModelDescription.read(fmu, field=f"{inst}.fmu").variable(name, ("parameter",), where, field)
        except UserError as err:
            raise UserError(where, field, f"{target}: {err.problem}", err.fix) from None

    # -- submitting -------------------------------------------------------------------
    def submit(self, spec: RunSpec) -> Future:
        if self._closed:
            raise RuntimeError("the batch is closed: no run can be submitted")
        key = spec.key(self.build, self.defaults)
        with self._lock:
            if key in self._inflight:
                return self._inflight[key]
            done = Future()
            self._inflight[key] = done
            hit = self.cache.get(key)
            if hit is not None:
                self.cached += 1
                done.set_result(hit)
                self._tick(total=1, done=1)
                return done
            self._tick(total=1)
        try:
            identified = str(self.cache.identified)
            inner = self.client.submit(run_one, spec, self.fmu_dir, identified, pure=False) if self.client else \
                self.pool.submit(run_one, spec, self.fmu_dir, identified)
        except BaseException:                  # a broken pool: no point may wait forever on it
            with self._lock:
                del self._inflight[key]
            raise

        def finish(f):
            # every path sets `done`: a callback's exception would be swallowed, its waiters hang
            try:
                result = f.result()
            except UserError as err:           # bad input found in the worker: the caller's error
                with self._lock:
                    del self._inflight[key]
                done.set_exception(err)
                return
            except BaseException as err:       # a worker that broke or was stopped: nothing to cache
                with self._lock:
                    del self._inflight[key]
                status = (Status.INTERRUPTED if self._closed else Status.FAILED).value
                done.set_result({"status": status, "message": f"worker: {type(err).__name__}: {err}", "metrics": {}})
                return
            stored = self.cache.put(key, result)
            with self._lock:
                self.computed += 1
                self.uncached += not stored and result.get("status") in CACHEABLE
                if result.get("status") not in CACHEABLE:
                    del self._inflight[key]    # e.g. interrupted in the worker: run it again next time
                self._tick(done=1)
            done.set_result(result)
        inner.add_done_callback(finish)
        return done

    def run(self, specs: list[RunSpec]) -> list[dict]:
        futures = [self.submit(s) for s in specs]
        return [f.result() for f in futures]

    def run_into(self, jobs: list[tuple[RunSpec, Path, bool]]) -> list[dict]:
        """(spec, output folder, plots) runs written to their folders (the report's time series),
        always computed, on the local workers side by side; in this process with a scheduler,
        whose workers may not see the folders. Their summaries, in order; their results are
        cached like submitted runs'."""
        if self._closed:
            raise RuntimeError("the batch is closed: no run can be submitted")
        if self.pool is None:
            summaries = [run_into(spec, str(out), self.fmu_dir, plots, str(self.cache.identified))
                         for spec, out, plots in jobs]
        else:
            futures = [self.pool.submit(run_into, spec, str(out), self.fmu_dir, plots, str(self.cache.identified))
                       for spec, out, plots in jobs]
            summaries = [f.result() for f in futures]
        # the same simulation as the spec's in-memory run (files and plots change no number): a
        # later submit of the spec finds it in the cache instead of computing it again
        for (spec, _, _), summary in zip(jobs, summaries):
            result = result_of(summary)
            if result["status"] in CACHEABLE:
                self.cache.put(spec.key(self.build, self.defaults), result)
        return summaries

    def _tick(self, total: int = 0, done: int = 0):
        if not self._progress:
            return
        if self._bar is None:
            from tqdm import tqdm
            self._bar = tqdm(total=0, unit="run", desc="runs", smoothing=0.1, mininterval=0.5,
                             disable=None)           # off when stderr is not a terminal
        if total:
            self._bar.total += total
        if done:
            self._bar.update(done)

