"""The coupling error of a scenario run, into its summary (cosim/runner/coupling_error.py does
the arithmetic, generic): numerics.macro_steps (and the adaptive master's steps), the cheap
indicator of every run on the system's connections and the NMS power bonds, and with
--error-estimate the Richardson estimate of every recorded output from two companion runs."""
from __future__ import annotations

import copy

from ...master import AdaptiveStepAlgorithm, TimeSeries
from ...runner import coupling_error
from .build import prepare

# The power bonds of the NMS system (effort, flow, the flow is a rate): the hand on the wheel
# (hand torque x wheel rate) and the road wheels on the rack (tyre force x road-wheel rate: the
# trail makes the force a torque about the kingpin; a constant factor, so the residual's
# fraction is the same).
BONDS = (("driver.T_hand", "steering.sw_rate", True), ("vehicle.Fy_front", "steering.delta_front", False))
# what the one-line summary prints of the estimate
HEADLINE = ("vehicle.Y", "driver.T_hand")


class CouplingCheck:
    def __init__(self, sc, execution, fmu_dir, vehicle, error_estimate: bool):
        self.sc, self.execution, self.fmu_dir, self.vehicle = sc, execution, fmu_dir, vehicle
        self.error_estimate = error_estimate

    def record(self, summary, data, result):
        ex, numerics = self.execution, summary.record.setdefault("numerics", {})
        algorithm = ex.algorithm
        numerics["macro_steps"] = result.steps
        if isinstance(algorithm, AdaptiveStepAlgorithm):
            numerics["algorithm"] = algorithm.name
            numerics.update(algorithm.describe())
            if algorithm.notice:
                summary.record["coupling_notice"] = algorithm.notice
            step = None
        else:
            step = algorithm.h
        connections = [(f"{c.source[0]}.{c.source[1]}", f"{c.target[0]}.{c.target[1]}") for c in ex.system.connections]
        if step is not None:
            found = coupling_error.indicator(data, step, connections, BONDS)
            if not summary.ok:          # a run that failed says why; a warning would bury that line
                found["warnings"] = []
            summary.record["coupling_indicator"] = found
        if self.error_estimate:
            if step is None:
                summary.record["coupling_error"] = {"method": "not estimated: --error-estimate is for the fixed step"}
            elif summary.ok:
                summary.record["coupling_error"] = self.estimate(data, step, ex.every * step)

    def estimate(self, data, step, interval) -> dict:
        """Richardson from this run and two companions at the steps of companion_steps."""
        steps = coupling_error.companion_steps(step, interval, self.sc.numerics.max_stable_step)
        runs = {step: data}
        for s in steps:
            if s != step:
                runs[s] = self.companion(s, interval)
                if runs[s] is None:
                    return {"method": f"not estimated: the companion run at {s:g} s did not end ok"}
        return coupling_error.richardson(step, runs)

    def companion(self, step, interval):
        """The recorded series of the same scenario at another step (in memory), or None."""
        sc = copy.deepcopy(self.sc)
        sc.numerics.step, sc.numerics.output_interval = step, interval
        series = TimeSeries()
        execution, _, _ = prepare(sc, self.fmu_dir, observers=[series], vehicle=self.vehicle)
        result = execution.run(until=sc.experiment.duration)
        return series.table() if result.status == "ok" else None


def headline(summary) -> str | None:
    """The one line of the estimate for the path and the hand torque, or None."""
    est = summary.get("coupling_error") or {}
    parts = [f"{c} {est[c]['max_abs']:.3g} (order {est[c]['order']})" for c in HEADLINE
             if isinstance(est.get(c), dict)]
    return "coupling error (Richardson, max abs): " + ", ".join(parts) if parts else None
