#!/usr/bin/env python
"""Do two builds of the FMUs give the same results? Every output of every FMU at every macro
step, full double precision (the CSV's 10 digits would hide a change), on a set of scenarios
that exercises every code path of the steppers.

    python benchmarks/compare_builds.py --before DIR --after DIR [--tolerance 1e-12] [--only NAME]

For a speed change that must not change a result (issue 10: beyond 1e-12). Per case it prints
the largest difference of any output relative to that output's largest magnitude in the run
(floored at 1e-3 of the unit so that an output that stays near zero is not divided by zero), and
the output where it happens. Exit 1 when any case exceeds --tolerance.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from cosim.master import Execution, FixedStepAlgorithm  # noqa: E402
from cosim.nms.system import build
from cosim.nms.scenarios import Scenario    # noqa: E402

# (label, scenario, --set overrides, step): the driver's variants and delays, both tyre models,
# imposed inputs and disturbances, three macro steps
CASES = [
    ("dlc_80", "dlc_80", (), None),
    ("dlc_80 2 ms", "dlc_80", (), 2e-3),
    ("dlc_80 4 ms", "dlc_80", (), 4e-3),
    ("dlc_80 0.5 ms", "dlc_80", ("scenario.duration=3",), 5e-4),
    ("dlc_80 smith", "dlc_80", ("driver.visual_delay=smith",), None),
    ("dlc_80 transport", "dlc_80", ("driver.visual_delay=transport", "scenario.duration=4"), None),
    ("dlc_80 no visual delay", "dlc_80", ("driver.visual_delay=none",), None),
    ("dlc_80 angle_servo", "dlc_80", ("driver.variant=angle_servo",), None),
    ("dlc_80 original", "dlc_80", ("driver.variant=original",), None),
    ("dlc_80 no D_corr, clipped", "dlc_80", ("driver.D_corr=0", "driver.T_limit=3"), None),
    ("dlc_80_pacejka", "dlc_80_pacejka", (), None),
    ("dlc_80_pacejka_preview_only", "dlc_80_pacejka_preview_only", (), None),
    ("dlc_80_im_second_order", "dlc_80_im_second_order", (), None),
    ("ff_step", "ff_step", (), None),
    ("ff_step_original", "ff_step_original", (), None),
    ("rack_force", "rack_force", (), None),
    ("lane_keeping_20", "lane_keeping_20", ("scenario.duration=6",), None),
    ("hf_8Hz", "hf_8Hz", ("scenario.duration=3",), None),
    ("weave_100 (steering robot)", "weave_100", ("scenario.duration=6",), None),
]


class Recorder:
    """Every sample in memory, as floats."""

    def start(self, columns):
        self.columns, self.rows = columns, []

    def observe(self, t, values):
        self.rows.append(values)

    def stop(self, result):
        self.result = result


def trace(fmu_dir: Path, name, sets, step):
    sc = Scenario.load(name, sets, step=step)
    system, manipulators = build.build_system(sc, fmu_dir)
    rec = Recorder()
    h = sc.numerics.step
    result = Execution(system, FixedStepAlgorithm(h), h, manipulators, [rec]).run(until=sc.experiment.duration)
    if result.status != "ok":
        raise SystemExit(f"compare_builds: {name} {sets} on {fmu_dir}: {result.status}: {result.message}")
    return rec.columns, rec.rows


def compare(before, after):
    """(largest relative difference, where: the output, its absolute difference and its peak)."""
    (cols, a), (cols_b, b) = before, after
    if cols != cols_b or len(a) != len(b):
        return float("inf"), "the recorded columns or lengths differ"
    worst, where = 0.0, ""
    for j, col in enumerate(cols):
        peak = max(abs(row[j]) for row in a)
        diff = max(abs(ra[j] - rb[j]) for ra, rb in zip(a, b))
        d = diff / max(1e-3, peak)
        if d > worst:
            worst, where = d, f"{col} (differs by {diff:.2g}, peak {peak:.3g})"
    return worst, where


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--before", required=True, help="folder of the reference build's FMUs")
    ap.add_argument("--after", default=str(build.DEFAULT_FMU_DIR), help="folder of the new build (default build/fmus)")
    ap.add_argument("--tolerance", type=float, default=1e-12)
    ap.add_argument("--only", help="run only the cases whose label contains this text")
    args = ap.parse_args(argv)
    failed = 0
    for label, name, sets, step in CASES:
        if args.only and args.only not in label:
            continue
        d, where = compare(trace(Path(args.before), name, sets, step), trace(Path(args.after), name, sets, step))
        failed += d > args.tolerance
        print(f"{label:32s} max relative difference {d:9.2e}  {where}{'  EXCEEDS' if d > args.tolerance else ''}")
    print(f"{failed} case(s) beyond {args.tolerance:g}")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
