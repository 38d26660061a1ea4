"""Many runs: a disk cache of completed runs and parallel executors (local processes or Dask).

A run is a RunSpec (scenario + --set overrides + step). Its cache key covers every input that
can change its result: the scenario file's text, the content of a road CSV it uses, the
overrides, the step, the FMU build (the bytes of the three FMUs) and the source of the code
that sets up, runs and measures it (cosim/master, cosim/nms, nms_models). A rerun or a sweep that was
killed resumes without recomputing anything it finished; a changed cost definition or road
file is computed anew. Each entry is written atomically (temporary file + rename): a kill
never leaves half an entry. Simulations are deterministic, so the executor changes no number.
"""
from __future__ import annotations

import functools
import hashlib
import json
import os
import shutil
import tempfile
import threading
from concurrent.futures import Future, ProcessPoolExecutor
from dataclasses import dataclass
from multiprocessing import get_context
from pathlib import Path

from .. import resources
from ..master import UserError
from ..nms import metrics, run, scenario, wiring

DEFAULT_CACHE = resources.default_cache_dir()      # .cache/runs of a clone (cosim/resources.py)
CODE = (resources.PACKAGE / "master", resources.PACKAGE / "nms", resources.NMS_MODELS)   # what code_id hashes


@functools.lru_cache(maxsize=1)
def code_id() -> str:
    """Hash of the code below the studies: master, NMS set-up (metrics, wiring, run) and the
    physics cores the set-up calls directly (roads, input shapes), rebuilt FMUs or not."""
    h = hashlib.sha256()
    for folder in CODE:
        for path in sorted(folder.glob("*.py")):
            h.update(path.name.encode())
            h.update(path.read_bytes())
    return h.hexdigest()[:16]


@dataclass(frozen=True)
class RunSpec:
    scenario: str                    # name in scenarios/ or a TOML path
    sets: tuple[str, ...] = ()       # INSTANCE.PARAM=VALUE (or scenario.KEY=VALUE)
    step: float | None = None

    def load(self) -> scenario.Scenario:
        sc = scenario.load(self.scenario)
        scenario.apply_overrides(sc, list(self.sets))
        scenario.set_numerics(sc, step=self.step)
        return sc

    def key(self, build: str) -> str:
        sc = self.load()
        road = sc.experiment.road
        driver_road = sc.parameters.values["driver"].get("road", road)
        roads = [Path(r).read_text() for r in {road, driver_road} if r not in ("iso3888_1", "straight")]
        blob = json.dumps([sc.file.read_text(), sorted(roads), sorted(self.sets), self.step, build, code_id()])
        return hashlib.sha256(blob.encode()).hexdigest()[:24]


def fmu_build_id(fmu_dir: Path) -> str:
    """Hash of the FMU files: a rebuilt FMU invalidates the cache."""
    h = hashlib.sha256()
    run.check_built(fmu_dir)
    for instance in wiring.INSTANCES:
        h.update(run.file_digest(wiring.fmu_path(fmu_dir, instance)).encode())
    return h.hexdigest()[:16]


def cached_run(spec: RunSpec, fmu_dir: Path, cache_dir: Path = DEFAULT_CACHE) -> dict:
    """One run in this process, through the cache (e.g. a scenario's reference run)."""
    cache = RunCache(cache_dir)
    key = spec.key(fmu_build_id(fmu_dir))
    hit = cache.get(key)
    if hit is None:
        hit = run_one(spec, str(fmu_dir))
        cache.put(key, hit)
    return hit


def run_one(spec: RunSpec, fmu_dir: str) -> dict:
    """One simulation, no plots, results.csv in a temporary folder: status, message, metrics."""
    sc = spec.load()
    out = Path(tempfile.mkdtemp(prefix="nmsrun_"))
    try:
        summary = run.run(sc, out, fmu_dir=Path(fmu_dir), plots=False)
    finally:
        shutil.rmtree(out, ignore_errors=True)
    return {"status": summary["status"], "message": summary.get("message", ""),
            "metrics": summary["metrics"], "wall_seconds": summary.get("wall_seconds")}


def normalised_costs(m: dict, reference: str, step: float, fmu_dir: Path, cache_dir=None) -> dict:
    """P, MW, PW and TOT of a run's metrics against its reference run (computed once, cached);
    empty when the reference run is not ok."""
    ref = cached_run(RunSpec(reference, (), step), Path(fmu_dir), cache_dir or DEFAULT_CACHE)
    if ref["status"] != "ok":
        return {}
    return {**metrics.normalised(m, ref["metrics"]), "reference_run": reference}


class RunCache:
    def __init__(self, directory: Path):
        self.dir = Path(directory)
        self.dir.mkdir(parents=True, exist_ok=True)

    def get(self, key: str) -> dict | None:
        path = self.dir / f"{key}.json"
        try:
            return json.loads(path.read_text())
        except (OSError, ValueError):
            return None

    def put(self, key: str, result: dict):
        tmp = self.dir / f".{key}.{os.getpid()}.{threading.get_ident()}.tmp"
        tmp.write_text(json.dumps(result))
        os.replace(tmp, self.dir / f"{key}.json")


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
        self.cache = RunCache(cache_dir)
        self.computed = self.cached = 0
        self._lock = threading.Lock()
        self._inflight: dict[str, Future] = {}
        self._progress = progress
        self._bar = None
        self.client = None
        if scheduler:
            from dask.distributed import Client
            self.client = Client(scheduler)
            self.pool = None
        else:
            self.pool = ProcessPoolExecutor(max_workers=workers or os.cpu_count(),
                                            mp_context=get_context("spawn"))

    def close(self):
        if self.pool is not None:
            self.pool.shutdown(cancel_futures=True)
        if self.client is not None:
            self.client.close()
        if self._bar is not None:
            self._bar.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    # -- submitting -------------------------------------------------------------------
    def submit(self, spec: RunSpec) -> Future:
        key = spec.key(self.build)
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
            inner = self.client.submit(run_one, spec, self.fmu_dir, pure=False) if self.client else \
                self.pool.submit(run_one, spec, self.fmu_dir)
        except BaseException:                  # a broken pool: no point may wait forever on it
            with self._lock:
                del self._inflight[key]
            raise

        def finish(f):
            # every path sets `done`: a callback's exception would be swallowed, its waiters hang
            try:
                result = f.result()
                self.cache.put(key, result)
            except UserError as err:           # bad input found in the worker: the caller's error
                with self._lock:
                    del self._inflight[key]
                done.set_exception(err)
                return
            except Exception as err:           # the worker itself broke: keep it as a failed run
                result = {"status": "failed", "message": f"worker: {err}", "metrics": {}}
            with self._lock:
                self.computed += 1
                self._tick(done=1)
            done.set_result(result)
        inner.add_done_callback(finish)
        return done

    def run(self, specs: list[RunSpec]) -> list[dict]:
        futures = [self.submit(s) for s in specs]
        return [f.result() for f in futures]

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

