"""Wall time of a sweep with 1 and with N local workers, fresh caches, measured in one run.

    python benchmarks/bench_sweep.py [--sweep sweeps/table6.toml] [--workers 2] [--fmus DIR]

bench_cosim.py runs timed() on benchmarks/sweep_bench.toml, in rounds of alternating order.
"""
from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from cosim.nms.system.run import DEFAULT_FMU_DIR    # noqa: E402
from cosim.studies import sweep  # noqa: E402
from cosim.studies.runs import Batch  # noqa: E402


def timed(spec, fmu_dir, workers):
    with tempfile.TemporaryDirectory() as cache:
        t0 = time.perf_counter()
        with Batch(fmu_dir, Path(cache), workers=workers, progress=False) as batch:
            rows = sweep.run(spec, batch)
            runs = batch.computed
        return time.perf_counter() - t0, runs, rows


def compare(spec, fmu_dir, workers) -> dict:
    """The same sweep on 1 worker, then on `workers`, each with a fresh empty cache."""
    t1, runs, rows1 = timed(spec, fmu_dir, 1)
    tn, _, rows_n = timed(spec, fmu_dir, workers)
    return {"runs": runs, "cells": len(rows1), "workers": workers, "one_worker_seconds": t1,
            "workers_seconds": tn, "speedup": t1 / tn, "identical": rows1 == rows_n}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sweep", default=str(ROOT / "sweeps" / "table6.toml"))
    ap.add_argument("--workers", type=int, default=os.cpu_count())
    ap.add_argument("--fmus", default=str(DEFAULT_FMU_DIR))
    args = ap.parse_args()
    spec = sweep.load(args.sweep)
    r = compare(spec, args.fmus, args.workers)
    runs, t1, tn = r["runs"], r["one_worker_seconds"], r["workers_seconds"]
    print(f"{spec.name}: {runs} runs, {r['cells']} cells")
    print(f"  1 worker : {t1:7.1f} s  ({t1 / runs:.2f} s per run)")
    print(f"  {args.workers} workers: {tn:7.1f} s  ({tn / runs:.2f} s per run)")
    print(f"  speed-up {r['speedup']:.2f}x on {os.cpu_count()} cores; identical results: {r['identical']}")


if __name__ == "__main__":
    main()
