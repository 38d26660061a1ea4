"""A scenario as data: four separate parts, and the one call that builds it valid.

    Experiment      what is done and measured: road, inputs, duration, amplitude window
    ParameterValues the FMU parameter values per instance, and the driver's plant copy (D8)
    Numerics        macro step, output interval, and the coupling (fixed, documented here)
    CostSettings    the reference run and the co-contraction time factor of the costs (D9)

Scenario.load(name_or_path, overrides, step, output_interval, allow_large) reads the file
(reading.py), applies the --set overrides (overrides.py) and the command line's numerics
(numerics.py) with the checks of each, in that order; Scenario.read is the file alone.
Every key and its allowed values: docs/scenarios.md.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass, field
from pathlib import Path

from ..system import wiring
from .listing import resolve
from .numerics import DEFAULT_STEP, MAX_STABLE_STEP, set_numerics
from .overrides import apply_overrides
from .reading import read_into
from .values import check_boost_curve_speed


@dataclass
class Experiment:
    name: str
    file: Path
    description: str
    thesis: str
    duration: float
    road: str = "straight"
    inputs: list = field(default_factory=list)
    amplitude_window: float | None = None     # measure amplitudes over the last ... s
    analysis: str | None = None               # an ISO steering-feel analysis of the run (iso_tests.py)
    parameter_set: str = "table2"             # the defaults under the file's values (nms_models/parameter_sets.py)


@dataclass
class ParameterValues:
    values: dict = field(default_factory=lambda: {k: {} for k in wiring.INSTANCES})
    internal_model_copy: str = "adapted"      # "adapted": the driver knows the plant values set (D8)
    origin: dict = field(default_factory=dict)    # (instance, name) -> the file or --set that set it


@dataclass
class Numerics:
    step: float = DEFAULT_STEP
    output_interval: float = 0.01
    allow_large: bool = False                 # --allow-large: run beyond the size limits
    # The coupling is fixed: recorded in every summary so that a result says how it was made.
    algorithm: str = "fixed-step Jacobi"
    input_extrapolation: str = "linear from the last two samples, inside each FMU (interpretation H1)"
    max_stable_step: float = MAX_STABLE_STEP


@dataclass
class CostSettings:
    reference: str | None = None              # scenario whose costs normalise P, MW, PW (D9)
    cocontraction_time_factor: object = 1.0   # "measured" or a number in [0, 1]


@dataclass
class Scenario:
    experiment: Experiment
    parameters: ParameterValues
    numerics: Numerics
    costs: CostSettings
    overrides: list = field(default_factory=list)
    origin: dict = field(default_factory=dict)     # [scenario] key -> the file or flag that set it

    @classmethod
    def read(cls, name_or_path: str) -> Scenario:
        """The scenario file alone (a name from scenarios/ or a TOML path), checked."""
        path = resolve(name_or_path)
        sc = cls(Experiment(name="", file=path, description="", thesis="", duration=0.0),
                 ParameterValues(), Numerics(), CostSettings())
        read_into(sc, path)
        return sc

    @classmethod
    def load(cls, name_or_path: str, overrides=(), step: float | None = None,
             output_interval: float | None = None, allow_large: bool = False) -> Scenario:
        """A scenario ready to run: the file, then the --set overrides, then --step,
        --output-interval and --allow-large and the size of the run, each checked and a problem
        blamed on the file or flag that set the value."""
        sc = cls.read(name_or_path)
        sc.apply_overrides(overrides)
        set_numerics(sc, step=step, output_interval=output_interval, allow_large=allow_large)
        check_boost_curve_speed(sc)
        return sc

    def apply_overrides(self, sets) -> None:
        """More --set INSTANCE.PARAM=VALUE or scenario.KEY=VALUE, checked like the file's values."""
        apply_overrides(self, list(sets))

    @property
    def name(self) -> str:
        return self.experiment.name

    @property
    def file(self) -> Path:
        return self.experiment.file

    def describe(self) -> dict:
        """What a summary records of the scenario."""
        return {"file": str(self.file), "experiment": {k: v for k, v in asdict(self.experiment).items()
                                                        if k not in ("file", "inputs")},
                "inputs": [{k: v for k, v in i.items()} for i in self.experiment.inputs],
                "numerics": asdict(self.numerics), "costs": asdict(self.costs), "overrides": list(self.overrides)}
