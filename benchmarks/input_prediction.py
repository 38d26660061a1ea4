#!/usr/bin/env python
"""Can the master make the coupling more accurate by what it gives the inputs? Measured on
dlc_80 at fixed steps against a 0.25 ms run (max abs error of vehicle.Y and driver.T_hand at
the 10 ms output points).

    python benchmarks/input_prediction.py [--fmus DIR] [--steps 0.001 0.002]

Our FMUs extrapolate each input themselves, on the line through the last two samples they were
given (u_k-1 at t_k-1, u_k at t_k). What the master can change is the sample p_k it gives at
t_k, computed in the exchange from the source output's last accepted samples y_k, y_k-1, y_k-2
(the predict hook of cosim/master/algorithm._compile_exchange):

- ``as is``: p_k = y_k (the fixed-step master);
- ``midpoint``: the linear extrapolation of y at t_k + h/2 (what cancels a zero-order hold's
  half-step lag, as PyFMI, MasterSim and OMSimulator do for FMUs that hold their inputs);
- ``mean``: p_k such that the FMU's line has the mean over [t_k, t_k + h] of the quadratic
  through y_k, y_k-1, y_k-2 (p_k (1 + r/2) = mean + p_k-1 r/2, r = h / h_k-1);
- ``end``: p_k such that the FMU's line ends at that quadratic's value at t_k + h.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
MODES = ("as is", "midpoint", "mean", "end")


class InputPrediction:
    """predict(t, buffers) for a constant step h: the sample each connected output gives."""

    def __init__(self, mode: str, h: float):
        self.mode, self.h = mode, h
        self.history = None                    # per buffer, per output: [y_k, y_k-1, y_k-2]
        self.given = None                      # per buffer, per output: p_k-1

    def __call__(self, t, buffers):
        if self.history is None:
            self.history = [[[b[j]] for j in range(len(b))] for b in buffers]
            self.given = [[b[j] for j in range(len(b))] for b in buffers]
            return
        h = self.h
        for b, history, given in zip(buffers, self.history, self.given):
            for j in range(len(b)):
                samples = history[j]
                samples.insert(0, b[j])
                del samples[3:]
                if len(samples) < 3:
                    given[j] = b[j]
                    continue
                y0, y1, y2 = samples
                d1, d2 = (y0 - y1) / h, (y1 - y2) / h
                c = (d1 - d2) / (2 * h)        # Q(s) = y0 + d1 s + c s (s + h), s from t_k
                if self.mode == "midpoint":
                    p = y0 + d1 * h / 2
                elif self.mode == "mean":
                    p = (y0 + d1 * h / 2 + c * (h * h / 3 + h * h / 2) + given[j] / 2) / 1.5
                else:                          # end
                    p = (y0 + d1 * h + 2 * c * h * h + given[j]) / 2
                given[j] = b[j] = p


def run(fmu_dir, step, mode):
    from cosim.master import TimeSeries
    from cosim.master import algorithm as master_algorithm
    from cosim.nms import scenarios
    from cosim.nms.system.build import prepare
    sc = scenarios.Scenario.load("dlc_80", [], step=step)
    series = TimeSeries()
    execution, _, _ = prepare(sc, fmu_dir, observers=[series])
    if mode != "as is":
        algorithm, plain_setup = execution.algorithm, execution.algorithm.setup

        def setup(system, slaves, manipulators):
            plain_setup(system, slaves, manipulators)
            algorithm.exchange = master_algorithm._compile_exchange(system, slaves, manipulators,
                                                                    InputPrediction(mode, step))
        algorithm.setup = setup
    result = execution.run(until=sc.experiment.duration)
    return series.table() if result.status == "ok" else result.message


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--fmus", default=str(ROOT / "build" / "fmus"))
    parser.add_argument("--steps", nargs="+", type=float, default=[1e-3, 2e-3])
    args = parser.parse_args(argv)
    sys.path.insert(0, str(ROOT))
    sys.path.insert(0, str(HERE))
    from work_precision import errors
    truth = run(Path(args.fmus), 0.25e-3, "as is")
    for step in args.steps:
        for mode in MODES:
            table = run(Path(args.fmus), step, mode)
            if isinstance(table, str):
                print(f"{step * 1e3:g} ms  {mode:9s} failed: {table}")
                continue
            e = errors(table, truth)
            print(f"{step * 1e3:g} ms  {mode:9s} Y {e['vehicle.Y'] * 1e3:.4g} mm  T_hand {e['driver.T_hand']:.4g} Nm",
                  flush=True)


if __name__ == "__main__":
    main()
