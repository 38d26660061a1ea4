"""A corpus of bad and hostile input to the `cosim` command line, as a new user would try it.

The contract every case asserts (README "Exit code ... 2 bad input, reported as one line naming
the file, the field and the fix"):

1. exit code 2; stderr is exactly ONE non-empty line that starts with ``cosim: error:``, has no
   traceback, and contains the file or flag the user wrote, the field and ``fix:``;
2. the refusal comes BEFORE any simulation starts: ``Execution.initialize`` and ``Batch.submit``
   raise ``RunStarted`` (a BaseException, so nothing swallows it) for the whole module, and an
   alarm stops a case that hangs;
3. earlier outputs are intact: an ``--out`` folder is seeded with results.csv, summary.json and
   path.png, which must stay byte-identical with nothing else left in the folder; no input
   file of the case may change and no new file may appear anywhere in the case's folder;
4. command line parsing errors (argparse) follow the same one-line rule.

Each case runs in its own neutral folder (``caseN``, the current directory during the call), so
no fragment can be matched by accident by the name of a temporary path. The assertion message of
a failing case is one line ``BAD-INPUT {json}`` with the kind of failure, the exit code and the
first lines of stderr.
"""
from __future__ import annotations

import hashlib
import json
import os
import shutil
import signal
import sys
import traceback
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import pytest

from cosim import resources
from cosim.cli import main
from cosim.master.execution import Execution
from cosim.studies import runs as study_runs
from cosim.studies.runs import Batch

HANG_SECONDS = 60


class RunStarted(BaseException):
    """A simulation was about to start: the bad input was not refused up front."""


class CaseHung(BaseException):
    """The call took longer than HANG_SECONDS."""


@pytest.fixture(autouse=True)
def no_simulation(monkeypatch, tmp_path_factory):
    def initialize(self, *args, **kwargs):
        raise RunStarted("Execution.initialize called: a simulation started")

    def submit(self, spec, *args, **kwargs):
        raise RunStarted(f"Batch.submit called with {spec!r}: a study run started")

    monkeypatch.setattr(Execution, "initialize", initialize)
    monkeypatch.setattr(Batch, "submit", submit)
    # never the clone's .cache/runs, whatever a case does
    monkeypatch.setattr(study_runs, "DEFAULT_CACHE", tmp_path_factory.mktemp("default_cache"))


# -- the texts the cases vary -----------------------------------------------------------------

HEAD = {"name": '"custom"', "description": '"a user scenario"', "thesis": '"6.2"', "duration": "0.3",
        "road": '"straight"'}


def scen(drop=(), tail="", **keys) -> str:
    """The small user scenario (as GOOD in test_cli.py) with [scenario] keys replaced, added
    (TOML literal text) or dropped, and `tail` appended after the [scenario] table."""
    head = {k: v for k, v in {**HEAD, **keys}.items() if k not in drop}
    return "[scenario]\n" + "".join(f"{k} = {v}\n" for k, v in head.items()) + tail


def sub(text: str, old: str, new: str) -> str:
    assert old in text, (old, text)
    return text.replace(old, new, 1)


def inp(body: str) -> str:
    return scen(tail="\n[[input]]\n" + body)


PULSE = 'target = "steering.F_rack_dist"\nshape = "pulse"\nstart = 0.1\nduration = 0.1\nedge = 0.02\namplitude = 100.0\n'
SINE = 'target = "steering.F_rack_dist"\nshape = "sine"\nstart = 0.0\nfrequency = 2.0\namplitude = 100.0\n'
TABLE = 'target = "steering.F_rack_dist"\nshape = "table"\ntime = [0.0, 0.1, 0.2]\nvalue = [0.0, 50.0, 0.0]\n'
CONSTANT = 'target = "steering.F_rack_dist"\nshape = "constant"\namplitude = 10.0\n'


def veh(ports='Y = "Y"\n', params="vx = 22.2\n", fmu='"MyCar.fmu"', extra="", top="") -> str:
    """A --vehicle mapping of MyCar.fmu (a copy of our VehicleBicycle, whose variables carry the
    canonical names)."""
    return (f"{top}[vehicle]\nfmu = {fmu}\n{extra}\n[vehicle.ports]\n{ports}\n"
            f"[vehicle.parameters]\n{params}")


SWEEP = '''[sweep]
name = "mine"
description = "my sweep"
thesis = "6.5"

[[environment]]
name = "lc"
label = "Lane change"
scenario = "dlc_80"

[[plant]]
name = "base"
label = "base"
set = []

[[parameter]]
name = "u_cc"
label = "u_cc"
target = "driver.u_cc"
values = [0.0, 0.5]
reference = 0.0
'''
SWEEP_SECOND_PARAMETER = '''
[[parameter]]
name = "u_spin"
label = "u_spin"
target = "driver.u_spin"
values = [0.0, 0.5]
reference = 0.0
'''

OPT = '''[optimize]
name = "mine"
description = "my optimisation"
thesis = "6.6"
base_set = []
moods = ["P"]

[[environment]]
name = "lc"
label = "Lane change"
scenario = "dlc_80"

[[parameter]]
name = "u_cc"
label = "u_cc"
target = "driver.u_cc"
bounds = [0.0, 1.0]
'''

BINARY = b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR\xff\xfe\x00\x01\x80\x81\xc3\x28"
VEHICLE_FMU = object()      # file content sentinels: a copy of one of the built FMUs
DRIVER_FMU = object()


# -- cases ------------------------------------------------------------------------------------

@dataclass
class Case:
    id: str
    argv: list
    fragments: tuple
    files: dict = field(default_factory=dict)   # name -> str | bytes | sentinel; "name/" -> folder
    setup: object = None                          # callable(work) after files and seeding
    skip: str | None = None
    no_dask: bool = False


def RUN(scenario="user.toml", *extra):
    return ["run", scenario, "--out", "out", "--fmus", "{fmus}", "--no-plots", *extra]


def STUDY(command, file="study.toml", *extra, out="out", cache="cache"):
    return [command, file, "--out", out, "--fmus", "{fmus}", "--cache", cache, "--no-progress", *extra]


def scenario_case(id, text, *fragments, files=None, **kw):
    """A scenario file user.toml, run with cosim run."""
    return Case(f"scenario/{id}", RUN(), ("user.toml", *fragments), {"user.toml": text, **(files or {})}, **kw)


SCENARIO_CASES = [
    # not UTF-8, empty, not TOML
    scenario_case("binary", BINARY, "UTF-8"),
    scenario_case("utf16-bom", scen().encode("utf-16"), "UTF-8"),
    scenario_case("latin1-umlaut", scen(description='"Größe"').encode("latin-1"), "UTF-8", "line 3"),
    scenario_case("empty-file", "", "[scenario]"),
    scenario_case("malformed-unclosed-string", scen(description='"a user scenario'), "TOML", "line 3"),
    scenario_case("malformed-duplicate-key", scen() + "duration = 1.0\n", "TOML", "line 7"),
    # missing tables and keys
    scenario_case("missing-scenario-table", "[driver]\nu_cc = 0.5\n", "[scenario]"),
    scenario_case("scenario-not-a-table", 'scenario = "dlc_80"\n', "[scenario]"),
    scenario_case("missing-name", scen(drop=("name",)), "scenario.name"),
    scenario_case("missing-description", scen(drop=("description",)), "scenario.description"),
    scenario_case("missing-thesis", scen(drop=("thesis",)), "scenario.thesis"),
    scenario_case("missing-duration", scen(drop=("duration",)), "scenario.duration"),
    # unknown keys at every level, near misses
    scenario_case("unknown-table-near-miss", scen(tail="[drivr]\nu_cc = 0.5\n"), "drivr", "driver"),
    scenario_case("unknown-key-in-scenario-near-miss", scen(outputinterval="0.01"), "scenario.outputinterval",
                  "output_interval"),
    scenario_case("unknown-key-in-input-near-miss", inp(sub(CONSTANT, "amplitude =", "amplitud =")), "input[0].amplitud",
                  "amplitude"),
    scenario_case("unknown-table-wheel", scen(tail="[wheel]\nradius = 0.19\n"), "wheel"),
    # wrong types
    scenario_case("type-string-for-float", scen(step='"1ms"'), "scenario.step"),
    scenario_case("type-bool-for-float", scen(duration="true"), "scenario.duration"),
    scenario_case("type-array-for-string", scen(description='["a", "b"]'), "scenario.description"),
    scenario_case("type-table-for-string", scen(road='{ file = "road.csv" }'), "scenario.road"),
    scenario_case("type-table-for-parameter", scen(tail="[driver.gains]\nP_y = 1.0\n"), "driver.gains"),
    # non-finite and absurd numbers
    scenario_case("duration-nan", scen(duration="nan"), "scenario.duration"),
    scenario_case("duration-inf", scen(duration="inf"), "scenario.duration"),
    scenario_case("duration-minus-inf", scen(duration="-inf"), "scenario.duration"),
    scenario_case("duration-zero", scen(duration="0"), "scenario.duration"),
    scenario_case("duration-negative", scen(duration="-1"), "scenario.duration"),
    scenario_case("duration-1e306", scen(duration="1e306"), "scenario.duration"),
    scenario_case("duration-1e7-too-many-steps", scen(duration="1e7"), "scenario.duration"),
    scenario_case("step-nan", scen(step="nan"), "scenario.step"),
    scenario_case("step-zero", scen(step="0"), "scenario.step"),
    scenario_case("step-1e-9-too-many-steps", scen(step="1e-9"), "scenario.step"),
    scenario_case("output_interval-nan", scen(output_interval="nan"), "scenario.output_interval"),
    scenario_case("output_interval-zero", scen(output_interval="0"), "scenario.output_interval"),
    scenario_case("output_interval-negative", scen(output_interval="-1"), "scenario.output_interval"),
    scenario_case("amplitude_window-nan", scen(amplitude_window="nan"), "scenario.amplitude_window"),
    scenario_case("amplitude_window-negative", scen(amplitude_window="-1"), "scenario.amplitude_window"),
    # names that would escape or hide the results folder
    scenario_case("name-parent-path", scen(name='"../../x"'), "scenario.name"),
    scenario_case("name-with-slash", scen(name='"a/b"'), "scenario.name"),
    scenario_case("name-empty", scen(name='""'), "scenario.name"),
    scenario_case("name-hidden", scen(name='".hidden"'), "scenario.name"),
    # choices and references
    scenario_case("reference-missing-scenario", scen(reference='"nope"'), "scenario.reference", "nope"),
    scenario_case("internal_model_copy-both", scen(internal_model_copy='"both"'), "scenario.internal_model_copy"),
    scenario_case("cocontraction-factor-2", scen(cocontraction_time_factor="2"), "scenario.cocontraction_time_factor"),
    scenario_case("cocontraction-factor-sometimes", scen(cocontraction_time_factor='"sometimes"'),
                  "scenario.cocontraction_time_factor"),
    # parameter tables
    scenario_case("vehicle-m-inf", scen(tail="[vehicle]\nm = inf\n"), "vehicle.m"),
    scenario_case("vehicle-m-nan", scen(tail="[vehicle]\nm = nan\n"), "vehicle.m"),
    scenario_case("vehicle-m-negative", scen(tail="[vehicle]\nm = -1\n"), "vehicle.m"),
    scenario_case("driver-u_cc-nan", scen(tail="[driver]\nu_cc = nan\n"), "driver.u_cc"),
    scenario_case("driver-u_cc-above-1", scen(tail="[driver]\nu_cc = 1.5\n"), "driver.u_cc"),
    scenario_case("driver-unknown-parameter", scen(tail="[driver]\nnope = 1\n"), "driver.nope"),
    scenario_case("steering-K_assist-string", scen(tail='[steering]\nK_assist = "x"\n'), "steering.K_assist"),
    scenario_case("driver-variant-unknown-choice", scen(tail='[driver]\nvariant = "robot"\n'), "driver.variant", "nms"),
    scenario_case("vehicle-tyre_model-near-miss", scen(tail='[vehicle]\ntyre_model = "pacejk"\n'), "vehicle.tyre_model",
                  "pacejka"),
    scenario_case("driver-boolean-as-number", scen(tail="[driver]\nenable_reflexes = 2\n"), "driver.enable_reflexes"),
    # [[input]]
    scenario_case("input-not-an-array", "input = 3\n" + scen(), "input"),
    scenario_case("input-unknown-shape-near-miss", inp(sub(SINE, '"sine"', '"sinus"')), "input[0].shape", "sine"),
    scenario_case("input-missing-target", inp(sub(CONSTANT, 'target = "steering.F_rack_dist"\n', "")), "input[0].target"),
    scenario_case("input-target-unknown-instance", inp(sub(CONSTANT, '"steering.F_rack_dist"', '"nope.x"')),
                  "input[0].target", "nope.x"),
    scenario_case("input-target-instance-only", inp(sub(CONSTANT, '"steering.F_rack_dist"', '"driver"')), "input[0].target"),
    scenario_case("input-target-unknown-port-near-miss", inp(sub(CONSTANT, "F_rack_dist", "F_rack_dsit")), "input[0].target",
                  "F_rack_dist"),
    scenario_case("input-front-axle-force-without-path", inp(sub(CONSTANT, '"steering.F_rack_dist"', '"front_axle_force"')),
                  "input[0].path"),
    scenario_case("input-negative-duration", inp(sub(PULSE, "duration = 0.1", "duration = -0.1")), "input[0].duration"),
    scenario_case("input-negative-frequency", inp(sub(SINE, "frequency = 2.0", "frequency = -2.0")), "input[0].frequency"),
    scenario_case("input-table-unequal-lengths", inp(sub(TABLE, "value = [0.0, 50.0, 0.0]", "value = [0.0, 50.0]")),
                  "input[0].time"),
    scenario_case("input-table-nan-value", inp(sub(TABLE, "value = [0.0, 50.0, 0.0]", "value = [0.0, nan, 0.0]")),
                  "input[0].value"),
    scenario_case("input-table-string-value", inp(sub(TABLE, "value = [0.0, 50.0, 0.0]", 'value = ["a", "b", "c"]')),
                  "input[0].value"),
    scenario_case("input-table-time-not-increasing", inp(sub(TABLE, "time = [0.0, 0.1, 0.2]", "time = [0.0, 0.2, 0.1]")),
                  "input[0].time"),
    scenario_case("input-amplitude-nan", inp(sub(CONSTANT, "amplitude = 10.0", "amplitude = nan")), "input[0].amplitude"),
    # names that cannot be a folder (letters of any script can: tests/cli/test_names.py)
    scenario_case("name-dot-dot", scen(name='".."'), "scenario.name"),
    scenario_case("name-dot", scen(name='"."'), "scenario.name"),
    scenario_case("name-leading-dash", scen(name='"-rf"'), "scenario.name"),
    scenario_case("name-backslash", scen(name='"a\\\\b"'), "scenario.name"),
    scenario_case("name-nul", scen(name='"a\\u0000b"'), "scenario.name", "U+0000"),
    scenario_case("name-tab", scen(name='"a\\tb"'), "scenario.name", "U+0009"),
    scenario_case("name-right-to-left-override", scen(name='"abc\\u202Etxt"'), "scenario.name", "U+202E"),
    scenario_case("name-trailing-space", scen(name='"lane change "'), "scenario.name"),
    scenario_case("name-256-bytes-of-umlauts", scen(name='"' + "\u00fc" * 128 + '"'), "scenario.name", "256 bytes"),
    # values that are no car, steering system or driver (interpretation C10)
    scenario_case("vehicle-m-1e-300", scen(tail="[vehicle]\nm = 1e-300\n"), "vehicle.m", "[1, 100000] kg"),
    scenario_case("vehicle-m-1e9", scen(tail="[vehicle]\nm = 1e9\n"), "vehicle.m", "[1, 100000] kg"),
    scenario_case("vehicle-vx-1e12", scen(tail="[vehicle]\nvx = 1e12\n"), "vehicle.vx", "[0.1, 100] m/s"),
    scenario_case("vehicle-Iz-1e-300", scen(tail="[vehicle]\nIz = 1e-300\n"), "vehicle.Iz"),
    scenario_case("vehicle-C_f-1e300", scen(tail="[vehicle]\nC_f = 1e300\n"), "vehicle.C_f"),
    scenario_case("vehicle-pac_E-minus-1e300", scen(tail="[vehicle]\npac_E = -1e300\n"), "vehicle.pac_E"),
    scenario_case("steering-J_s-1e-300", scen(tail="[steering]\nJ_s = 1e-300\n"), "steering.J_s"),
    scenario_case("steering-i_sw-1e6", scen(tail="[steering]\ni_sw = 1e6\n"), "steering.i_sw"),
    scenario_case("driver-P_psi-1e300", scen(tail="[driver]\nP_psi = 1e300\n"), "driver.P_psi", "[0, 1000]"),
    scenario_case("driver-K_cont-1e300", scen(tail="[driver]\nK_cont = 1e300\n"), "driver.K_cont"),
    scenario_case("driver-tau_visual-1e-300", scen(tail="[driver]\ntau_visual = 1e-300\n"), "driver.tau_visual"),
    scenario_case("driver-tau_corr-1e6", scen(tail="[driver]\ntau_corr = 1e6\n"), "driver.tau_corr"),
    scenario_case("driver-n_visual_stages-1e6", scen(tail="[driver]\nn_visual_stages = 1e6\n"),
                  "driver.n_visual_stages", "[1, 50]"),
    scenario_case("driver-road_x_start-1e300", scen(tail="[driver]\nroad_x_start = 1e300\n"), "driver.road_x_start"),
    scenario_case("driver-im_m-1e-300", scen(tail="[driver]\nim_m = 1e-300\n"), "driver.im_m", "[1, 100000] kg"),
    scenario_case("input-amplitude-1e308", inp(sub(CONSTANT, "amplitude = 10.0", "amplitude = 1e308")),
                  "input[0].amplitude", "1e+06 N"),
    scenario_case("input-front-axle-force-1e308", inp('target = "front_axle_force"\npath = "rack"\nshape = "constant"\n'
                                                      'amplitude = -1e308\n'), "input[0].amplitude", "front_axle_force"),
    scenario_case("input-table-value-1e300", inp(sub(TABLE, "value = [0.0, 50.0, 0.0]", "value = [0.0, 1e300, 0.0]")),
                  "input[0].value", "steering.F_rack_dist"),
    scenario_case("input-angle-1e4-rad", inp('target = "driver.sw_angle_command"\nshape = "constant"\namplitude = 1e4\n'),
                  "input[0].amplitude", "100 rad"),
]


def set_case(id, value, *fragments):
    """cosim run dlc_80 --set VALUE."""
    return Case(f"set/{id}", RUN("dlc_80", "--set", value), ("--set", *fragments))


SET_CASES = [
    set_case("no-equals", "driver.u_cc", "driver.u_cc"),
    set_case("no-dot", "u_cc=0.5", "u_cc"),
    set_case("empty-name", "=0.5", "=0.5"),
    set_case("unknown-instance-near-miss", "drvier.u_cc=0.5", "drvier", "driver"),
    set_case("unknown-parameter-near-miss", "driver.u_cx=0.5", "driver.u_cx", "u_cc"),
    set_case("unknown-vehicle-parameter", "vehicle.nope=1", "vehicle.nope"),
    set_case("u_cc-nan", "driver.u_cc=nan", "driver.u_cc"),
    set_case("u_cc-inf", "driver.u_cc=inf", "driver.u_cc"),
    set_case("u_cc-minus-inf", "driver.u_cc=-inf", "driver.u_cc"),
    set_case("vehicle-m-zero", "vehicle.m=0", "vehicle.m"),
    set_case("vehicle-m-negative", "vehicle.m=-3", "vehicle.m"),
    set_case("duration-nan", "scenario.duration=nan", "scenario.duration"),
    set_case("duration-zero", "scenario.duration=0", "scenario.duration"),
    set_case("duration-1e306", "scenario.duration=1e306", "scenario.duration"),
    set_case("step-nan", "scenario.step=nan", "scenario.step"),
    set_case("step-too-large", "scenario.step=0.02", "scenario.step"),
    set_case("name-not-settable", "scenario.name=x", "scenario.name"),
    set_case("road-missing-file", "scenario.road=missing.csv", "scenario.road", "missing.csv"),
    set_case("reference-missing-scenario", "scenario.reference=nope", "scenario.reference", "nope"),
    set_case("output_interval-zero", "scenario.output_interval=0", "scenario.output_interval"),
    set_case("internal_model_copy-both", "scenario.internal_model_copy=both", "scenario.internal_model_copy"),
    set_case("unknown-scenario-key", "scenario.nope=1", "scenario.nope"),
    set_case("u_cc-string", 'driver.u_cc="high"', "driver.u_cc"),
    set_case("u_cc-array", "driver.u_cc=[1,2]", "driver.u_cc"),
    set_case("u_cc-table", "driver.u_cc={a=1}", "driver.u_cc"),
    set_case("u_cc-empty-value", "driver.u_cc=", "driver.u_cc"),
    set_case("variant-unknown-choice", "driver.variant=robot", "driver.variant"),
    set_case("vehicle-m-1e-300", "vehicle.m=1e-300", "vehicle.m", "[1, 100000] kg"),
    set_case("vehicle-vx-1e12", "vehicle.vx=1e12", "vehicle.vx", "[0.1, 100] m/s"),
    set_case("driver-P_psi-1e300", "driver.P_psi=1e300", "driver.P_psi", "[0, 1000]"),
    set_case("driver-P_y-huge-negative", "driver.P_y=-1e300", "driver.P_y"),
    set_case("steering-k_s-1e300", "steering.k_s=1e300", "steering.k_s"),
    set_case("driver-im_vx-1e12", "driver.im_vx=1e12", "driver.im_vx"),
]


def flag_case(id, argv, *fragments, **kw):
    return Case(f"flags/{id}", argv, fragments, **kw)


FLAG_CASES = [
    flag_case("step-zero", RUN("dlc_80", "--step", "0"), "--step"),
    flag_case("step-negative", RUN("dlc_80", "--step", "-1"), "--step"),
    flag_case("step-nan", RUN("dlc_80", "--step", "nan"), "--step"),
    flag_case("step-inf", RUN("dlc_80", "--step", "inf"), "--step"),
    flag_case("step-not-a-number", RUN("dlc_80", "--step", "abc"), "--step", "abc"),
    flag_case("step-too-large", RUN("dlc_80", "--step", "0.02"), "--step"),
    flag_case("step-1e-9-too-many-steps", RUN("dlc_80", "--step", "1e-9"), "--step"),
    flag_case("export-step-zero", ["export", "dlc_80", "--ssp", "x.ssp", "--fmus", "{fmus}", "--step", "0"], "--step"),
    flag_case("output-interval-zero", RUN("dlc_80", "--output-interval", "0"), "--output-interval"),
    flag_case("output-interval-negative", RUN("dlc_80", "--output-interval", "-1"), "--output-interval"),
    flag_case("output-interval-nan", RUN("dlc_80", "--output-interval", "nan"), "--output-interval"),
    flag_case("output-interval-not-a-number", RUN("dlc_80", "--output-interval", "abc"), "--output-interval", "abc"),
    flag_case("output-interval-shorter-than-step", RUN("dlc_80", "--step", "0.002", "--output-interval", "0.001"),
              "--output-interval"),
    flag_case("workers-zero", STUDY("sweep", "table6", "--workers", "0"), "--workers"),
    flag_case("workers-negative", STUDY("sweep", "table6", "--workers", "-1"), "--workers"),
    flag_case("workers-not-a-number", STUDY("sweep", "table6", "--workers", "x"), "--workers", "x"),
    flag_case("workers-100000", STUDY("sweep", "table6", "--workers", "100000"), "--workers"),
    flag_case("scheduler-without-dask", STUDY("sweep", "table6", "--scheduler", "tcp://x:1"), "--scheduler", "dask",
              no_dask=True),
    flag_case("timeout-zero", RUN("dlc_80", "--timeout", "0"), "--timeout"),
    flag_case("timeout-negative", RUN("dlc_80", "--timeout", "-5"), "--timeout"),
    flag_case("timeout-nan", RUN("dlc_80", "--timeout", "nan"), "--timeout"),
    flag_case("timeout-inf", RUN("dlc_80", "--timeout", "inf"), "--timeout"),
    flag_case("timeout-not-a-number", RUN("dlc_80", "--timeout", "soon"), "--timeout", "soon"),
    flag_case("simulate-timeout-zero", ["simulate", "x.ssp", "--timeout", "0"], "--timeout"),
    flag_case("unknown-option", RUN("dlc_80", "--colour"), "--colour"),
    flag_case("set-without-value", RUN("dlc_80", "--set"), "--set"),
    flag_case("run-without-scenario", ["run"], "scenario"),
    flag_case("unknown-command-near-miss", ["rnu", "dlc_80"], "rnu", "run"),
    flag_case("no-command", [], "command"),
    flag_case("fmus-empty-folder", ["run", "dlc_80", "--out", "out", "--fmus", "emptyfmus", "--no-plots"],
              "emptyfmus", "cosim build", files={"emptyfmus/": None}),
    flag_case("fmus-is-a-file", ["run", "dlc_80", "--out", "out", "--fmus", "notadir.txt", "--no-plots"],
              "notadir.txt", "--fmus", files={"notadir.txt": "not a folder\n"}),
    flag_case("fmus-missing-folder", ["run", "dlc_80", "--out", "out", "--fmus", "nowhere", "--no-plots"],
              "nowhere", "cosim build"),
    flag_case("vehicle-missing-file", RUN("dlc_80", "--vehicle", "nosuch.toml"), "nosuch.toml", "--vehicle"),
    flag_case("simulate-missing-ssp", ["simulate", "missing.ssp", "--out", "out"], "missing.ssp"),
]


def _lock(work: Path):
    (work / "locked").chmod(0o500)


ROOT = os.geteuid() == 0 if hasattr(os, "geteuid") else False
ROOT_SKIP = "running as root: chmod 0o500 does not stop root from writing" if ROOT else None

OUTPUT_CASES = [
    Case("output/run-out-is-a-file", ["run", "dlc_80", "--out", "outfile", "--fmus", "{fmus}", "--no-plots"],
         ("--out", "outfile"), {"outfile": "my notes\n"}),
    Case("output/sweep-out-is-a-file", STUDY("sweep", out="outfile"), ("--out", "outfile"),
         {"study.toml": SWEEP, "outfile": "my notes\n"}),
    Case("output/optimize-out-is-a-file", STUDY("optimize", out="outfile"), ("--out", "outfile"),
         {"study.toml": OPT, "outfile": "my notes\n"}),
    Case("output/report-out-is-a-file", ["report", "--out", "outfile", "--fmus", "{fmus}", "--cache", "cache",
                                          "--no-progress"], ("--out", "outfile"), {"outfile": "my notes\n"}),
    Case("output/run-out-below-a-file", ["run", "dlc_80", "--out", "outfile/sub", "--fmus", "{fmus}", "--no-plots"],
         ("--out", "outfile/sub"), {"outfile": "my notes\n"}),
    Case("output/sweep-out-below-a-file", STUDY("sweep", out="outfile/sub"), ("--out", "outfile/sub"),
         {"study.toml": SWEEP, "outfile": "my notes\n"}),
    Case("output/optimize-out-below-a-file", STUDY("optimize", out="outfile/sub"), ("--out", "outfile/sub"),
         {"study.toml": OPT, "outfile": "my notes\n"}),
    Case("output/report-out-below-a-file", ["report", "--out", "outfile/sub", "--fmus", "{fmus}", "--cache",
                                             "cache", "--no-progress"], ("--out", "outfile/sub"),
         {"outfile": "my notes\n"}),
    Case("output/run-out-unwritable", ["run", "dlc_80", "--out", "locked", "--fmus", "{fmus}", "--no-plots"],
         ("--out", "locked"), setup=_lock, skip=ROOT_SKIP),
    Case("output/sweep-out-unwritable", STUDY("sweep", out="locked"), ("--out", "locked"), {"study.toml": SWEEP},
         setup=_lock, skip=ROOT_SKIP),
    Case("output/run-out-empty-string", ["run", "dlc_80", "--out", "", "--fmus", "{fmus}", "--no-plots"],
         ("--out",)),
    Case("output/sweep-cache-is-a-file", STUDY("sweep", cache="cachefile"), ("--cache", "cachefile"),
         {"study.toml": SWEEP, "cachefile": "not a folder\n"}),
    Case("output/optimize-cache-is-a-file", STUDY("optimize", cache="cachefile"), ("--cache", "cachefile"),
         {"study.toml": OPT, "cachefile": "not a folder\n"}),
    Case("output/report-cache-is-a-file", ["report", "--out", "out", "--fmus", "{fmus}", "--cache", "cachefile",
                                            "--no-progress"], ("--cache", "cachefile"),
         {"cachefile": "not a folder\n"}),
    Case("output/sweep-cache-below-a-file", STUDY("sweep", cache="cachefile/sub"), ("--cache", "cachefile/sub"),
         {"study.toml": SWEEP, "cachefile": "not a folder\n"}),
    Case("output/report-cache-below-a-file", ["report", "--out", "out", "--fmus", "{fmus}", "--cache",
                                               "cachefile/sub", "--no-progress"], ("--cache", "cachefile/sub"),
         {"cachefile": "not a folder\n"}),
    Case("output/export-ssp-is-a-folder", ["export", "dlc_80", "--ssp", "sspdir", "--fmus", "{fmus}"],
         ("--ssp", "sspdir"), {"sspdir/": None}),
    Case("output/export-ssp-below-a-file", ["export", "dlc_80", "--ssp", "notes.txt/x.ssp", "--fmus", "{fmus}"],
         ("--ssp", "notes.txt/x.ssp"), {"notes.txt": "my notes\n"}),
]


def vehicle_case(id, mapping, *fragments, scenario="dlc_80", files=None, extra=()):
    """cosim run SCENARIO --vehicle veh.toml with MyCar.fmu (a VehicleBicycle copy) beside it."""
    return Case(f"vehicle/{id}", RUN(scenario, "--vehicle", "veh.toml", *extra), fragments,
                {"MyCar.fmu": VEHICLE_FMU, "veh.toml": mapping, **(files or {})})


VEHICLE_CASES = [
    vehicle_case("binary", BINARY, "veh.toml", "UTF-8"),
    vehicle_case("malformed-toml", veh().replace("[vehicle.ports]", "[vehicle.ports"), "veh.toml", "TOML"),
    vehicle_case("missing-vehicle-table", "# my car\n", "veh.toml", "[vehicle]"),
    vehicle_case("unknown-top-table", veh(top='[car]\nname = "mine"\n'), "veh.toml", "car"),
    vehicle_case("missing-fmu", sub(veh(), 'fmu = "MyCar.fmu"\n', ""), "veh.toml", "vehicle.fmu"),
    vehicle_case("fmu-file-missing", veh(fmu='"NoCar.fmu"'), "veh.toml", "vehicle.fmu", "NoCar.fmu"),
    vehicle_case("fmu-not-a-zip", veh(fmu='"x.fmu"'), "veh.toml", "vehicle.fmu", "x.fmu", files={"x.fmu": "just text\n"}),
    vehicle_case("fmu-is-another-model", veh(fmu='"Other.fmu"'), "veh.toml", "vehicle.ports", "Other.fmu",
                 files={"Other.fmu": DRIVER_FMU}),
    vehicle_case("unknown-vehicle-key-near-miss", sub(veh(), "[vehicle.ports]", "[vehicle.port]"), "veh.toml", "vehicle.port",
                 "ports"),
    vehicle_case("ports-not-a-table", veh(ports="", extra='ports = "all"\n').replace("[vehicle.ports]\n", ""), "veh.toml",
                 "vehicle.ports"),
    vehicle_case("unknown-port-near-miss", veh(ports='yaw_rat = "yaw_rate"\n'), "veh.toml", "vehicle.ports.yaw_rat",
                 "yaw_rate"),
    vehicle_case("port-wrong-type", veh(ports="Y = 3\n"), "veh.toml", "vehicle.ports.Y"),
    vehicle_case("port-table-unknown-key", veh(ports='Y = { name = "Y", factr = 1.0 }\n'), "veh.toml",
                 "vehicle.ports.Y.factr", "factor"),
    vehicle_case("port-table-without-name", veh(ports="Y = { factor = 1.0 }\n"), "veh.toml", "vehicle.ports.Y.name"),
    vehicle_case("port-factor-zero", veh(ports='Y = { name = "Y", factor = 0.0 }\n'), "veh.toml", "vehicle.ports.Y.factor"),
    vehicle_case("port-factor-nan", veh(ports='Y = { name = "Y", factor = nan }\n'), "veh.toml", "vehicle.ports.Y.factor"),
    vehicle_case("port-factor-inf", veh(ports='Y = { name = "Y", factor = inf }\n'), "veh.toml", "vehicle.ports.Y.factor"),
    vehicle_case("port-offset-nan", veh(ports='Y = { name = "Y", offset = nan }\n'), "veh.toml", "vehicle.ports.Y.offset"),
    vehicle_case("port-to-missing-variable", veh(ports='Y = "pos_y"\n'), "veh.toml", "vehicle.ports.Y", "pos_y"),
    vehicle_case("port-wrong-causality", veh(ports='delta_front = "Y"\n'), "veh.toml", "vehicle.ports.delta_front"),
    vehicle_case("two-ports-one-variable", veh(ports='X = "Y"\nY = "Y"\n'), "veh.toml", "vehicle.ports.X"),
    vehicle_case("parameters-not-a-table", veh(extra="parameters = 3\n").replace("[vehicle.parameters]\nvx = 22.2\n", ""),
                 "veh.toml", "vehicle.parameters"),
    vehicle_case("parameter-not-in-fmu", veh(params="speed = 22.2\n"), "veh.toml", "vehicle.parameters.speed"),
    vehicle_case("parameter-nan", veh(params="vx = nan\n"), "veh.toml", "vehicle.parameters.vx"),
    vehicle_case("parameter-wrong-type", veh(params='vx = "fast"\n'), "veh.toml", "vehicle.parameters.vx"),
    vehicle_case("scenario-also-sets-vehicle", veh(), "user.toml", "veh.toml", "[vehicle.parameters]", scenario="user.toml",
                 files={"user.toml": scen(tail="[vehicle]\nm = 1500.0\n")}),
    vehicle_case("set-vehicle-with-swap", veh(), "--set", "vehicle.mass", "veh.toml", "MyCar.fmu",
                 extra=("--set", "vehicle.mass=1500")),
]


def sweep_case(id, text, *fragments, files=None):
    return Case(f"study/sweep-{id}", STUDY("sweep"), ("study.toml", *fragments), {"study.toml": text, **(files or {})})


def optimize_case(id, text, *fragments, files=None):
    return Case(f"study/optimize-{id}", STUDY("optimize"), ("study.toml", *fragments),
                {"study.toml": text, **(files or {})})


STUDY_CASES = [
    sweep_case("binary", BINARY, "UTF-8"),
    sweep_case("malformed-toml", sub(SWEEP, "values = [0.0, 0.5]", "values = [0.0, 0.5"), "TOML"),
    sweep_case("unknown-table-near-miss", SWEEP.replace("[[plant]]", "[[plants]]"), "plants", "plant"),
    sweep_case("missing-head-table", sub(SWEEP, '[sweep]\nname = "mine"\ndescription = "my sweep"\nthesis = "6.5"\n', ""),
               "[sweep]"),
    sweep_case("missing-head-name", sub(SWEEP, 'name = "mine"\n', ""), "sweep.name"),
    sweep_case("missing-head-description", sub(SWEEP, 'description = "my sweep"\n', ""), "sweep.description"),
    sweep_case("environment-not-an-array", sub(SWEEP, "[[environment]]", "[environment]"), "environment"),
    sweep_case("target-unknown-parameter", sub(SWEEP, '"driver.u_cc"', '"driver.nope"'), "parameter[0].target",
               "driver.nope"),
    sweep_case("target-unknown-instance", sub(SWEEP, '"driver.u_cc"', '"nope.u_cc"'), "parameter[0].target", "nope.u_cc"),
    sweep_case("target-without-instance", sub(SWEEP, '"driver.u_cc"', '"u_cc"'), "parameter[0].target"),
    sweep_case("one-typo-target-among-valid", SWEEP + SWEEP_SECOND_PARAMETER.replace('"driver.u_spin"', '"driver.u_spn"'),
               "parameter[1].target", "u_spin"),
    sweep_case("unknown-parameter-key-near-miss", sub(SWEEP, "values =", "valeus ="), "parameter[0].valeus", "values"),
    sweep_case("values-nan", sub(SWEEP, "values = [0.0, 0.5]", "values = [0.0, nan]"), "parameter[0].values"),
    sweep_case("values-inf", sub(SWEEP, "values = [0.0, 0.5]", "values = [0.0, inf]"), "parameter[0].values"),
    sweep_case("values-empty", sub(SWEEP, "values = [0.0, 0.5]", "values = []"), "parameter[0].values"),
    sweep_case("values-mixed-types", sub(SWEEP, "values = [0.0, 0.5]", 'values = [0.0, "half"]'), "parameter[0].values"),
    sweep_case("values-outside-physical-range",
               sub(sub(sub(SWEEP, '"driver.u_cc"', '"vehicle.m"'), "values = [0.0, 0.5]", "values = [1700.0, -1.0]"),
           "reference = 0.0", "reference = 1700.0"), "parameter[0].values", "vehicle.m"),
    sweep_case("reference-not-in-values", sub(SWEEP, "reference = 0.0", "reference = 0.25"), "parameter[0].reference"),
    sweep_case("reference-wrong-type", sub(SWEEP, "reference = 0.0", 'reference = "zero"'), "parameter[0].reference"),
    sweep_case("plant-set-unknown-parameter", sub(SWEEP, "set = []", 'set = ["driver.nope=1"]'), "plant[0].set",
               "driver.nope"),
    sweep_case("plant-set-garbage", sub(SWEEP, "set = []", 'set = ["garbage"]'), "plant[0].set"),
    sweep_case("plant-set-number", sub(SWEEP, "set = []", "set = [1]"), "plant[0].set"),
    sweep_case("plant-set-not-a-list", sub(SWEEP, "set = []", 'set = "driver.u_cc=1"'), "plant[0].set"),
    sweep_case("environment-scenario-missing", sub(SWEEP, 'scenario = "dlc_80"', 'scenario = "nope_scenario"'),
               "environment[0].scenario", "nope_scenario"),
    sweep_case("environment-scenario-broken", sub(SWEEP, 'scenario = "dlc_80"', 'scenario = "broken.toml"'),
               "environment[0].scenario", "broken.toml", files={"broken.toml": scen() + "duration = [\n"}),
    Case("study/sweep-given-an-optimize-file", STUDY("sweep", str(resources.OPTIMIZATIONS / "driver.toml")),
         ("driver.toml", "cosim optimize")),
    Case("study/sweep-missing-file", STUDY("sweep", "nosuch.toml"), ("nosuch.toml",)),
    optimize_case("utf16-bom", OPT.encode("utf-16"), "UTF-8"),
    optimize_case("missing-head-moods", sub(OPT, 'moods = ["P"]\n', ""), "optimize.moods"),
    optimize_case("moods-not-a-list", sub(OPT, 'moods = ["P"]', 'moods = "P"'), "optimize.moods"),
    optimize_case("mood-unknown-near-miss", sub(OPT, 'moods = ["P"]', 'moods = ["pw"]'), "optimize.moods", "PW"),
    optimize_case("moods-empty", sub(OPT, 'moods = ["P"]', "moods = []"), "optimize.moods"),
    optimize_case("base_set-unknown-parameter", sub(OPT, "base_set = []", 'base_set = ["driver.nope=1"]'),
                  "optimize.base_set", "driver.nope"),
    optimize_case("base_set-garbage", sub(OPT, "base_set = []", 'base_set = ["garbage"]'), "optimize.base_set"),
    optimize_case("target-unknown-parameter", sub(OPT, '"driver.u_cc"', '"driver.nope"'), "parameter[0].target",
                  "driver.nope"),
    optimize_case("bounds-reversed", sub(OPT, "bounds = [0.0, 1.0]", "bounds = [1.0, 0.0]"), "parameter[0].bounds"),
    optimize_case("bounds-nan", sub(OPT, "bounds = [0.0, 1.0]", "bounds = [0, nan]"), "parameter[0].bounds"),
    optimize_case("bounds-inf", sub(OPT, "bounds = [0.0, 1.0]", "bounds = [0, inf]"), "parameter[0].bounds"),
    optimize_case("bounds-one-value", sub(OPT, "bounds = [0.0, 1.0]", "bounds = [0]"), "parameter[0].bounds"),
    optimize_case("bounds-strings", sub(OPT, "bounds = [0.0, 1.0]", 'bounds = ["a", "b"]'), "parameter[0].bounds"),
    optimize_case("bounds-outside-physical-range",
                  sub(sub(OPT, '"driver.u_cc"', '"vehicle.m"'), "bounds = [0.0, 1.0]", "bounds = [-10, 10]"),
                  "parameter[0].bounds", "vehicle.m"),
]


def road_case(id, content, *fragments):
    """A scenario with road = "road.csv" beside it."""
    return Case(f"road/{id}", RUN(), ("road.csv", "scenario.road", *fragments),
                {"user.toml": scen(road='"road.csv"'), "road.csv": content})


ROAD_CASES = [
    road_case("binary", BINARY),
    road_case("utf16", "x,y\n0,0\n10,0\n20,0\n30,0\n".encode("utf-16")),
    road_case("empty-file", ""),
    road_case("header-only", "x,y\n"),
    road_case("one-point", "x,y\n0,0\n"),
    road_case("no-header", "0,0\n10,0\n20,0\n30,0\n"),
    road_case("wrong-header", "east,north\n0,0\n10,0\n20,0\n30,0\n"),
    road_case("non-numeric-cell", "x,y\n0,0\n10,abc\n20,0\n30,0\n", "line 3"),
    road_case("nan-cell", "x,y\n0,0\n10,nan\n20,0\n30,0\n", "line 3"),
    road_case("x-not-increasing", "x,y\n0,0\n10,0\n5,0\n20,0\n"),
    road_case("duplicate-x", "x,y\n0,0\n10,0\n10,1\n20,1\n"),
    road_case("wrong-column-count", "x,y\n0,0,0\n10,0,0\n20,0,0\n30,0,0\n"),
    road_case("semicolon-separated", "x;y\n0;0\n10;0\n20;0\n30;0\n"),
]

CASES = SCENARIO_CASES + SET_CASES + FLAG_CASES + OUTPUT_CASES + VEHICLE_CASES + STUDY_CASES + ROAD_CASES


# -- the runner -------------------------------------------------------------------------------

SEED = {"results.csv": b"OLD,CSV\n", "summary.json": b'{"status": "ok", "old": true}\n',
        "path.png": b"\x89PNG\r\n\x1a\nold"}


def _digest_tree(root: Path) -> dict:
    return {str(p.relative_to(root)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(root.rglob("*")) if p.is_file()}


def _entries(folder: Path) -> set:
    return {str(p.relative_to(folder)) for p in folder.rglob("*")} if folder.is_dir() else set()


def _invoke(argv: list):
    """(exit code, stdout, stderr, problem): main() in this process as the console script would
    run it; an exception leaving main is a traceback, warnings shown by default are stderr."""
    def hung(signum, frame):
        raise CaseHung(f"no answer after {HANG_SECONDS} s")
    old = signal.signal(signal.SIGALRM, hung)
    signal.alarm(HANG_SECONDS)
    problem, extra_err = None, ""
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("default")
            try:
                code = main(argv)
            except SystemExit as exc:       # argparse
                code = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
            except RunStarted as exc:
                code, problem = None, ("run started", f"{exc} (from {_where(exc)})")
            except CaseHung as exc:
                code, problem = None, ("hung", f"{exc} (in {_where(exc)})")
            except Exception as exc:        # would be a traceback and exit code 1
                code, problem = 1, ("traceback", f"{type(exc).__name__}: {exc} (raised in {_where(exc)})")
        for w in caught:
            if not issubclass(w.category, (DeprecationWarning, PendingDeprecationWarning, ImportWarning,
                                           ResourceWarning)):
                extra_err += warnings.formatwarning(w.message, w.category, w.filename, w.lineno, "")
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)
    return code, problem, extra_err


def _where(exc: BaseException) -> str:
    """The innermost frame of the package (cosim/, nms_models/) that the exception passed."""
    frames = [f for f in traceback.extract_tb(exc.__traceback__)
              if ("/cosim/" in f.filename or "/nms_models/" in f.filename) and "/tests/" not in f.filename]
    if not frames:
        return "?"
    f = frames[-1]
    return f"{Path(f.filename).parent.name}/{Path(f.filename).name}:{f.lineno} {f.name}"


def _materialise(work: Path, files: dict, fmu_dir: Path):
    for name, content in files.items():
        path = work / name
        if name.endswith("/"):
            path.mkdir(parents=True, exist_ok=True)
            continue
        path.parent.mkdir(parents=True, exist_ok=True)
        if content is VEHICLE_FMU:
            shutil.copyfile(fmu_dir / "VehicleBicycle.fmu", path)
        elif content is DRIVER_FMU:
            shutil.copyfile(fmu_dir / "DriverNMS.fmu", path)
        elif isinstance(content, bytes):
            path.write_bytes(content)
        else:
            path.write_text(content, encoding="utf-8")


def _option(argv, flag):
    return argv[argv.index(flag) + 1] if flag in argv and argv.index(flag) + 1 < len(argv) else None


def check_case(case: Case, work: Path, fmu_dir: Path, capfd, monkeypatch):
    if case.skip:
        pytest.skip(case.skip)
    monkeypatch.chdir(work)
    _materialise(work, case.files, fmu_dir)
    argv = [a.replace("{fmus}", str(fmu_dir)) for a in case.argv]
    out = _option(argv, "--out")
    seeded = None
    if out and not (work / out).exists() and (work / out).parent.is_dir():
        seeded = work / out
        seeded.mkdir(parents=True)
        for name, data in SEED.items():
            (seeded / name).write_bytes(data)
    if case.setup:
        case.setup(work)
    before = _digest_tree(work)
    if case.no_dask:
        monkeypatch.setitem(sys.modules, "dask.distributed", None)
    capfd.readouterr()
    code, problem, extra_err = _invoke(argv)
    captured = capfd.readouterr()
    err = captured.err + extra_err
    if seeded is not None and seeded.is_dir() and not os.access(seeded, os.W_OK | os.X_OK):
        seeded.chmod(0o700)

    kinds = []                          # (kind, detail), first = the main kind
    if problem:
        kinds.append(problem)
    if code != 2:
        kinds.append(("wrong exit code", f"exit code {code}, expected 2"))
    lines = [line for line in err.splitlines() if line.strip()]
    if "Traceback" in err and not problem:
        kinds.append(("traceback", "Traceback on stderr"))
    if len(lines) != 1:
        kinds.append(("several lines" if lines else "no error line", f"{len(lines)} stderr lines"))
    line = lines[0] if len(lines) == 1 else err
    if lines and not lines[0].startswith("cosim: error:"):
        kinds.append(("missing fragment", "does not start with 'cosim: error:'"))
    missing = [f for f in (*case.fragments, "fix:") if f not in line]
    if missing:
        kinds.append(("missing fragment", f"missing {missing}"))
    after = _digest_tree(work) if work.is_dir() else {}
    changed = sorted(k for k in before if after.get(k) != before[k])
    new = sorted(k for k in after if k not in before)
    new_in_out = sorted(_entries(seeded) - set(SEED)) if seeded is not None else []
    if changed or new or new_in_out:
        kinds.append(("earlier outputs changed",
                      f"changed {changed}, new files {new}, new entries in --out {new_in_out}"))
    _verdict(case.id, kinds, code, err, captured.out, list(case.fragments))


def _verdict(case_id, kinds, code, err, out, expected):
    """Fail with one line BAD-INPUT {json}; with $BAD_INPUT_LOG set, every case (passed or not)
    is also appended to that file as one JSON line, for a full review of the messages."""
    report = {"id": case_id, "kind": kinds[0][0] if kinds else "ok", "problems": [f"{k}: {d}" for k, d in kinds],
              "exit": code, "stderr": err.splitlines()[:2], "stdout_lines": len(out.splitlines()),
              "expected": expected}
    if os.environ.get("BAD_INPUT_LOG"):
        with open(os.environ["BAD_INPUT_LOG"], "a") as log:
            log.write(json.dumps(report) + "\n")
    if kinds:
        pytest.fail("BAD-INPUT " + json.dumps(report), pytrace=False)


@pytest.mark.parametrize("case", CASES, ids=[c.id for c in CASES])
def test_bad_input_is_refused_in_one_line_before_any_run(case, fmu_dir, tmp_path_factory, capfd, monkeypatch):
    work = tmp_path_factory.mktemp("case")
    check_case(case, work, fmu_dir, capfd, monkeypatch)


def test_the_guard_stops_a_good_run(fmu_dir, tmp_path_factory, monkeypatch, capfd):
    """Control: a good scenario gets through every check and is stopped by the guard, so a case
    that passes was refused up front and not merely stopped by a broken guard."""
    work = tmp_path_factory.mktemp("case")
    monkeypatch.chdir(work)
    (work / "user.toml").write_text(scen())
    code, problem, _ = _invoke(["run", "user.toml", "--out", "out", "--fmus", str(fmu_dir), "--no-plots"])
    assert problem is not None and problem[0] == "run started", (code, problem, capfd.readouterr().err)
    code, problem, _ = _invoke(["sweep", "table6", "--out", "out2", "--fmus", str(fmu_dir), "--cache", "cache",
                                "--no-progress"])
    assert problem is not None and problem[0] == "run started", (code, problem, capfd.readouterr().err)


def test_the_corpus_is_large_and_distinct():
    ids = [c.id for c in CASES] + [f"list/{k}" for k in LIST_CASES]
    assert len(ids) == len(set(ids))
    assert len(ids) >= 170
    keys = [(tuple(c.argv), tuple(sorted((k, v if isinstance(v, (str, bytes)) else id(v))
                                         for k, v in c.files.items()))) for c in CASES]
    assert len(keys) == len(set(keys)), "two cases test the same input"


# -- cosim list with broken files in the scenario folder ----------------------------------------

LIST_CASES = {
    "broken-toml": {"zz_broken.toml": scen() + "duration = [\n"},
    "binary": {"zz_binary.toml": BINARY},
    "no-scenario-table": {"zz_table.toml": "[driver]\nu_cc = 0.5\n"},
    "two-broken-files": {"zz_broken.toml": scen() + "duration = [\n", "zz_binary.toml": BINARY},
}
GOOD_LISTED = ("dlc_80", "ff_step", "hf_8Hz")


@pytest.mark.parametrize("kind", list(LIST_CASES), ids=[f"list/{k}" for k in LIST_CASES])
def test_list_reports_each_broken_scenario_file_and_lists_the_good_ones(kind, tmp_path_factory, capfd,
                                                                       monkeypatch):
    from cosim.nms.scenarios import listing as scenario
    folder = tmp_path_factory.mktemp("scenarios")
    for name in GOOD_LISTED:
        shutil.copyfile(resources.SCENARIOS / f"{name}.toml", folder / f"{name}.toml")
    broken = LIST_CASES[kind]
    _materialise(folder, broken, Path("."))
    monkeypatch.setattr(scenario, "SCENARIO_DIR", folder)
    work = tmp_path_factory.mktemp("case")
    monkeypatch.chdir(work)
    capfd.readouterr()
    code, problem, extra_err = _invoke(["list"])
    captured = capfd.readouterr()
    err = captured.err + extra_err
    kinds = []
    if problem:
        kinds.append(problem)
    if code != 2:
        kinds.append(("wrong exit code", f"exit code {code}, expected 2"))
    if "Traceback" in err and not problem:
        kinds.append(("traceback", "Traceback on stderr"))
    lines = [line for line in err.splitlines() if line.strip()]
    if len(lines) != len(broken):
        kinds.append(("several lines", f"{len(lines)} stderr lines, expected {len(broken)} (one per broken file)"))
    for name in broken:
        mine = [line for line in lines if name in line]
        if len(mine) != 1 or not mine[0].startswith("cosim: error:") or "fix:" not in mine[0]:
            kinds.append(("missing fragment", f"no one line 'cosim: error: ... {name} ... fix: ...'"))
    not_listed = [n for n in GOOD_LISTED if n not in captured.out]
    if not_listed:
        kinds.append(("good scenarios not listed", f"stdout lacks {not_listed}"))
    listed_broken = [n for n in broken if Path(n).stem in captured.out]
    if listed_broken:
        kinds.append(("broken file listed", f"stdout lists {listed_broken}"))
    _verdict(f"list/{kind}", kinds, code, err, captured.out, list(broken))
