"""`cosim optimize OPTFILE --out DIR`: one-parameter optima per environment and driver mood
(thesis 6.6, Figs. 31-35; chapter 7, Figs. 37, 39, 40).

For each environment and parameter, a grid over the bounds is run first (in parallel); a
mood whose cost is flat over the grid is "indifferent" (the thesis' negative bars), else
scipy's bounded scalar minimiser refines around the best grid point. All four moods draw
on one evaluation cache: a point any mood asked for is never run twice. A run that is
uncontrollable costs PENALTY.

    [optimize]       name, description, thesis, base_set = [...], moods = ["P", "MW", "PW", "TOT"],
                     vehicle (optional: a --vehicle mapping, relative to this file: your car in every run)
    [[environment]]  name, label, scenario
    [[parameter]]    name, label, target, bounds = [lo, hi]

A feel target instead of the moods (moods = ["feel"]): the parameter value whose run of the
environment `environment` gives `metric` = `value` (e.g. the weave's torque gradient at 0 g =
20 Nm/g), among the values whose run of `cost_environment` costs at most `max_cost` of mood
`cost` (normalised by its reference run): the relative miss |metric / value - 1| minimised,
PENALTY where the constraint is broken.

    [optimize] feel_target = { environment, metric, value, cost_environment, cost, max_cost }
"""
from __future__ import annotations

import csv
import math
import threading
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.optimize import minimize_scalar

from ..master import UserError
from ..nms.results.metrics import COSTS, normalised
from ..nms.results.plots import pyplot
from ..runner.outputs import dumps
from ..runner.summary import Status
from .files import OptionalKey, blame, literal, read_study, study_path, vehicle_file
from .runs import Batch, RunSpec, vehicle_record

PENALTY = 1e6
GRID = 9
FLAT = 1e-3          # relative spread below which a cost is indifferent
MOODS = COSTS                  # an optimisation minimises one cost: its mood
OUTPUT_FILES = ("optima.csv", "optima.json", "optimum_*.png")
FIELDS = {"optimize": {"name": str, "description": str, "thesis": str, "base_set": list, "moods": list,
                       "feel_target": OptionalKey(dict, None), "vehicle": OptionalKey(str, None)},
          "environment": {"name": str, "label": str, "scenario": str},
          "parameter": {"name": str, "label": str, "target": str, "bounds": list}}
FEEL_TARGET = {"environment": str, "metric": str, "value": float, "cost_environment": str, "cost": str,
               "max_cost": float}


@dataclass
class Optimisation:
    name: str
    description: str
    thesis: str
    base_set: list
    moods: list
    environments: list
    parameters: list
    file: str = "optimisation"       # the file it was read from, for errors
    feel_target: dict | None = None  # FEEL_TARGET's keys: the "feel" mood
    vehicle: str | None = None       # a --vehicle mapping: your vehicle FMU in every run


def load(path: str) -> Optimisation:
    head, tables = read_study(path, "optimize", FIELDS)
    where = str(path)
    target = _feel_target(head["feel_target"], tables["environment"], where)
    moods = ("feel",) if target else MOODS
    if not head["moods"]:
        raise UserError(where, "optimize.moods", "is empty", f"name one or more of {', '.join(moods)}")
    for m in head["moods"]:
        if m not in moods:
            raise UserError(where, "optimize.moods", f"unknown mood {m!r}" + (" with a feel_target" if target else ""),
                            f"use {', '.join(moods)}")
    for i, p in enumerate(tables["parameter"]):
        b = p["bounds"]
        if len(b) != 2 or not all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in b) \
                or not b[0] < b[1] or not all(map(math.isfinite, b)):
            raise UserError(where, f"parameter[{i}].bounds", f"{b!r} is not [lo, hi] with lo < hi", "e.g. [0.0, 1.0]")
    file = study_path(path, "optimize")
    return Optimisation(head["name"], head["description"], head["thesis"], head["base_set"], head["moods"],
                        tables["environment"], tables["parameter"], file, target, vehicle_file(head["vehicle"], file))


def _feel_target(target, environments, where):
    """[optimize] feel_target, checked: its keys and types, environments named in the file."""
    if target is None:
        return None
    for key in target:
        if key not in FEEL_TARGET:
            raise UserError(where, f"optimize.feel_target.{key}", "unknown key", f"allowed: {', '.join(FEEL_TARGET)}")
    out = {}
    for key, typ in FEEL_TARGET.items():
        value = target.get(key)
        if typ is float and isinstance(value, int) and not isinstance(value, bool):
            value = float(value)
        if not isinstance(value, typ):
            raise UserError(where, f"optimize.feel_target.{key}", "missing" if value is None else f"expected {typ.__name__}",
                            f"give {key} ({typ.__name__})")
        out[key] = value
    names = [e["name"] for e in environments]
    for key in ("environment", "cost_environment"):
        if out[key] not in names:
            raise UserError(where, f"optimize.feel_target.{key}", f"no [[environment]] named {out[key]!r}",
                            f"name one of {', '.join(names)}")
    if out["cost"] not in MOODS:
        raise UserError(where, "optimize.feel_target.cost", f"{out['cost']!r} is not a cost", f"use {', '.join(MOODS)}")
    return out


def check(opt: Optimisation, batch: Batch):
    """Every run the optimisation can ask for, checked before the first starts: each
    environment, the base overrides, each parameter's target and both ends of its bounds (the
    range checks are intervals, so the ends stand for every point between)."""
    env0, base, car = opt.environments[0]["scenario"], tuple(opt.base_set), opt.vehicle
    blame(opt.file, "optimize.base_set", lambda: batch.check(RunSpec(env0, base, vehicle=car)))
    for i, env in enumerate(opt.environments):
        blame(opt.file, f"environment[{i}].scenario", lambda: batch.check(RunSpec(env["scenario"], base, vehicle=car)))
    for i, p in enumerate(opt.parameters):
        batch.check_target(p["target"], opt.file, f"parameter[{i}].target", car)
        for x in p["bounds"]:
            blame(opt.file, f"parameter[{i}].bounds",
                  lambda: batch.check(RunSpec(env0, base + (f"{p['target']}={literal(float(x))}",), vehicle=car)))


class Costs:
    """Mood costs of one (environment, parameter) as a function of the parameter value;
    thread-safe and cached, normalised by the environment's reference run (interpretation D9)."""

    def __init__(self, batch: Batch, opt: Optimisation, env: dict, par: dict, reference: bool = True):
        self.batch, self.opt, self.env, self.par = batch, opt, env, par
        self.ref = batch.submit(RunSpec(env["scenario"], vehicle=opt.vehicle)).result() if reference else None
        self.points: dict[float, dict] = {}
        self._lock = threading.Lock()

    def spec(self, x: float) -> RunSpec:
        return RunSpec(self.env["scenario"], tuple(self.opt.base_set) + (f"{self.par['target']}={literal(x)}",),
                       vehicle=self.opt.vehicle)

    def prefetch(self, xs):
        for x in xs:
            self.batch.submit(self.spec(float(x)))

    def result(self, x: float) -> dict:
        return self.batch.submit(self.spec(x)).result()

    def __call__(self, x: float, mood: str) -> float:
        x = round(float(x), 12)
        res = self.result(x)
        cost = self._mood(res, mood)
        with self._lock:
            self.points.setdefault(x, {})[mood] = cost
        return cost

    def _mood(self, res: dict, mood: str) -> float:
        if res["status"] != Status.OK or self.ref["status"] != Status.OK:
            return PENALTY
        return normalised(res["metrics"], self.ref["metrics"])[mood]


class FeelTarget:
    """The "feel" mood of one parameter: |metric / value - 1| of the feel environment's run,
    PENALTY where the cost environment's run costs more than max_cost (or is not ok). Same
    interface as Costs (one parameter, called with the mood), so optimise_one serves both."""

    def __init__(self, batch: Batch, opt: Optimisation, par: dict):
        envs = {e["name"]: e for e in opt.environments}
        self.target, self.par = opt.feel_target, par
        self.env = envs[self.target["environment"]]
        self.feel = Costs(batch, opt, self.env, par, reference=False)
        self.cost = Costs(batch, opt, envs[self.target["cost_environment"]], par)
        self.points = {}

    def prefetch(self, xs):
        self.feel.prefetch(xs)
        self.cost.prefetch(xs)

    def __call__(self, x: float, mood: str = "feel") -> float:
        x = round(float(x), 12)
        res = self.feel.result(x)
        value = res["metrics"].get(self.target["metric"]) if res["status"] == Status.OK else None
        cost = self.cost(x, self.target["cost"])
        miss = PENALTY if value is None or cost > self.target["max_cost"] else abs(value / self.target["value"] - 1.0)
        self.points[x] = {"feel": miss, self.target["metric"]: value, self.target["cost"]: cost}
        return miss


def optimise_one(costs: Costs, mood: str) -> dict:
    lo, hi = costs.par["bounds"]
    grid = np.linspace(lo, hi, GRID)
    values = np.array([costs(x, mood) for x in grid])
    finite = values[values < PENALTY]
    result = {"environment": costs.env["name"], "mood": mood, "parameter": costs.par["name"]}
    if len(finite) == len(values) and np.ptp(values) <= FLAT * max(np.mean(np.abs(values)), 1e-12):
        return {**result, "optimum": "indifferent", "cost": float(np.mean(values))}
    i = int(np.argmin(values))
    a, b = grid[max(i - 1, 0)], grid[min(i + 1, GRID - 1)]
    sol = minimize_scalar(lambda x: costs(x, mood), bounds=(a, b), method="bounded",
                          options={"xatol": 0.01 * (hi - lo), "maxiter": 10})
    x, f = (float(sol.x), float(sol.fun)) if sol.fun <= values[i] else (float(grid[i]), float(values[i]))
    if f >= PENALTY:       # a feel target: no value meets the cost constraint (or every run failed)
        return {**result, "optimum": "infeasible" if mood == "feel" else "uncontrollable", "cost": None}
    return {**result, "optimum": x, "cost": f}


def run(opt: Optimisation, batch: Batch) -> list[dict]:
    """One optimum per (environment, parameter, mood); grids of all pairs go out together.
    Interrupted, the batch is stopped first: the mood threads then end at once instead of
    waiting for (and submitting) more runs."""
    check(opt, batch)
    pairs = [FeelTarget(batch, opt, par) for par in opt.parameters] if opt.feel_target else \
        [Costs(batch, opt, env, par) for env in opt.environments for par in opt.parameters]
    for c in pairs:
        c.prefetch(np.linspace(*c.par["bounds"], GRID))
    jobs = [(c, mood) for c in pairs for mood in opt.moods]
    pool = ThreadPoolExecutor(max_workers=max(4, 2 * len(opt.moods)))
    try:
        optima = list(pool.map(lambda job: optimise_one(*job), jobs))
        if opt.feel_target:                   # what the target was chosen from, for the plot
            for o, c in zip(optima, pairs):
                o["points"] = [{"value": x, **c.points[x]} for x in sorted(c.points)]
        return optima
    except BaseException:
        batch.abort()
        raise
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


def write(opt: Optimisation, optima: list[dict], out: Path):
    out.mkdir(parents=True, exist_ok=True)
    with open(out / "optima.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=["environment", "mood", "parameter", "optimum", "cost"], extrasaction="ignore")
        w.writeheader()
        w.writerows(optima)
    (out / "optima.json").write_text(dumps({"optimisation": opt.name, "thesis": opt.thesis, "optima": optima,
                                            **vehicle_record(opt.vehicle)}, indent=1))
    if opt.feel_target:
        plot_feel_target(opt, optima, out)
    else:
        plot_bars(opt, optima, out)


def plot_feel_target(opt: Optimisation, optima: list[dict], out: Path):
    """Per parameter: the feel metric and the constrained cost over the values run, the target,
    the cost limit and the value chosen."""
    plt = pyplot()
    t = opt.feel_target
    for o, par in zip(optima, opt.parameters):
        pts = o["points"]
        xs = [p["value"] for p in pts]
        fig, ax = plt.subplots(figsize=(7.5, 4))
        ax.plot(xs, [p[t["metric"]] for p in pts], "bo-", label=t["metric"])
        ax.axhline(t["value"], color="b", ls=":", label=f"target {t['value']:g}")
        ax.set(xlabel=par["label"], ylabel=t["metric"], title=f"{opt.name}: {par['label']} = {fmt_optimum(o['optimum'])}")
        cost = ax.twinx()
        cost.plot(xs, [p[t["cost"]] for p in pts], "rs--", label=f"{t['cost_environment']} {t['cost']}")
        cost.axhline(t["max_cost"], color="r", ls=":", label=f"max {t['max_cost']:g}")
        cost.set_ylabel(f"{t['cost_environment']} {t['cost']}")
        if isinstance(o["optimum"], float):
            ax.axvline(o["optimum"], color="k", lw=1)
        lines = ax.get_legend_handles_labels()
        more = cost.get_legend_handles_labels()
        ax.legend(lines[0] + more[0], lines[1] + more[1], fontsize=8, loc="best")
        ax.grid(alpha=.3)
        fig.tight_layout()
        fig.savefig(out / f"optimum_{par['name']}.png", dpi=110)
        plt.close(fig)


def fmt_optimum(x) -> str:
    return f"{x:.4g}" if isinstance(x, float) else str(x)


def plot_bars(opt: Optimisation, optima: list[dict], out: Path):
    """Thesis Figs. 31-35 / 37, 39, 40: optimum per environment (groups) and mood (bars);
    indifferent moods as a short negative bar, uncontrollable ones as a cross."""
    plt = pyplot()
    from matplotlib.patches import Patch
    for par in opt.parameters:
        lo, hi = par["bounds"]
        fig, ax = plt.subplots(figsize=(7.5, 4))
        width = 0.8 / len(opt.moods)
        for j, mood in enumerate(opt.moods):
            for i, env in enumerate(opt.environments):
                o = next(r for r in optima if r["environment"] == env["name"] and r["mood"] == mood
                         and r["parameter"] == par["name"])
                x = i + (j - (len(opt.moods) - 1) / 2) * width
                if o["optimum"] == "indifferent":
                    ax.bar(x, -0.05 * (hi - lo), width, color=f"C{j}", hatch="//", alpha=0.6)
                elif o["optimum"] == "uncontrollable":
                    ax.plot(x, 0, "kx")
                else:
                    ax.bar(x, o["optimum"], width, color=f"C{j}")
                    ax.plot([x - width / 2, x + width / 2], [o["optimum"]] * 2, color=f"C{j}", lw=2.5)
        handles = [Patch(color=f"C{j}", label=m) for j, m in enumerate(opt.moods)] + \
            [Patch(facecolor="white", edgecolor="grey", hatch="//", label="indifferent")]
        ax.set_xticks(range(len(opt.environments)), [e["label"].replace(", ", "\n") for e in opt.environments],
                      fontsize=8)
        ax.set(ylabel=par["label"], ylim=(-0.1 * (hi - lo), hi * 1.05),
               title=f"{opt.name}: optimal {par['label']} ({opt.thesis})")
        ax.legend(handles=handles, title="mood", fontsize=8, loc="upper left", bbox_to_anchor=(1.0, 1.0))
        ax.grid(axis="y", alpha=.3)
        fig.tight_layout()
        fig.savefig(out / f"optimum_{par['name']}.png", dpi=110)
        plt.close(fig)
