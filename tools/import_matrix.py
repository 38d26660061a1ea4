#!/usr/bin/env python
"""Which tool runs which of our FMUs and scenarios, found by running each: the matrix of
docs/importing.md ("Tested tools").

    python tools/import_matrix.py [--fmus DIR] [--standalone DIR] [--scenarios NAME,...]
                                  [--third-party NAME,...] [--write docs/importing.md]

FMUs: FMPy's validation and simulate_fmu, our C host (tests/fmu/c_host/host.c) with an empty
environment and in a mount namespace without any Python (tests/fmu/c_host/without_python.sh,
needs root), a Python host of another minor version (ctypes_host.py), for the regular and the
standalone build (built into a temporary folder unless given). Scenarios: each of cosim list
exported to SSP (cosim export), run by cosim simulate and compared with what cosim run computes
(every step, full double precision; calibrated amplitudes found by each); FMPy's SSP runner
(the recipe of docs/importing.md) and libcosim (libcosimpy, if installed) on --third-party (one
scenario per kind of input by default). --write replaces the part of the file between the
markers <!-- import-matrix:begin --> and <!-- import-matrix:end -->; else the Markdown is printed.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import fmpy  # noqa: E402
import numpy as np  # noqa: E402
from fmpy.validation import validate_fmu  # noqa: E402

import build_fmus  # noqa: E402
from cosim.master import TimeSeries  # noqa: E402
from cosim.nms import scenarios  # noqa: E402
from cosim.nms.system import build as nms_build  # noqa: E402
from cosim.nms.system.calibrate import calibrate  # noqa: E402
from cosim.nms.system.ssp_export import export  # noqa: E402
from cosim.nms.system.wiring import MODEL_OF, SIGNAL_SOURCE  # noqa: E402
from cosim.runner import ssp_run  # noqa: E402

C_HOST = ROOT / "tests" / "fmu" / "c_host"
MODELS = tuple(MODEL_OF.values())
PROBES = {"DriverNMS": ("T_hand", "sw_angle", 0.1), "SteeringSystem": ("sw_angle", "T_hand", 2.0),
          "VehicleBicycle": ("Y", "delta_front", 0.01)}      # as tests/fmu/test_other_hosts.py
# one scenario per kind of input: none, smooth step (calibrated too), pulse on the rack path,
# sine with an end, sine from 0, tapered sine (calibrated), sweep (calibrated), table
THIRD_PARTY = ("dlc_80", "ff_step", "step_steer_80", "lane_keeping_20", "hf_8Hz", "lissajous_80", "weave_100",
               "freq_response_80", "steady_state_circle")
BEGIN, END = "<!-- import-matrix:begin -->", "<!-- import-matrix:end -->"

LIBCOSIM_RUN = """
import json, sys
from libcosimpy.CosimExecution import CosimExecution
from libcosimpy.CosimObserver import CosimObserver
from libcosimpy.CosimLogging import log_output_level, CosimLogLevel
log_output_level(CosimLogLevel.ERROR)
ex = CosimExecution.from_ssp_file(ssp_path=sys.argv[1], step_size=int(round(float(sys.argv[3]) * 1e9)))
observer = CosimObserver.create_last_value()
ex.add_observer(observer=observer)
assert ex.simulate_until(target_time=int(round(float(sys.argv[2]) * 1e9)))
out = {}
for slave in ex.slave_infos():
    variables = [v for v in ex.slave_variables(slave.index) if v.causality == 2 and v.type == 0]
    values = observer.last_real_values(slave_index=slave.index, variable_references=[v.reference for v in variables])
    out.update({f"{slave.name.decode()}.{v.name.decode()}": x for v, x in zip(variables, values)})
print(json.dumps(out))
"""
FMPY_SIMULATE = """
import os, sys
import numpy as np
from fmpy import simulate_fmu
np.save(sys.argv[2], simulate_fmu(sys.argv[1], stop_time=1.0, output_interval=1e-3))
sys.stdout.flush()
os._exit(0)
"""


def run(argv, timeout=1800, **kw):
    return subprocess.run(argv, capture_output=True, text=True, timeout=timeout, **kw)


def last_line(text: str) -> str:
    lines = [line for line in text.strip().splitlines() if line.strip()]
    return lines[-1][:300] if lines else ""


def fmpy_recipe() -> str:
    """The FMPy SSP script of docs/importing.md, as written there."""
    section = (ROOT / "docs" / "importing.md").read_text().split("\n## SSP\n", 1)[1]
    blocks = [b.split("```", 1)[0] for b in section.split("```python\n")[1:]]
    return next(b for b in blocks if "simulate_ssp(" in b)


# -- FMUs ---------------------------------------------------------------------------------------------
def host_args(folder: Path, root: Path) -> dict:
    args = {}
    for model, (out, inp, amplitude) in PROBES.items():
        md = fmpy.read_model_description(str(folder / f"{model}.fmu"))
        vr = {v.name: v.valueReference for v in md.modelVariables}
        unzipped = fmpy.extract(str(folder / f"{model}.fmu"), unzipdir=str(root / model))
        args[model] = [str(unzipped), model, md.guid, str(vr[out]), str(vr[inp]), str(amplitude)]
    return args


def c_host_runs(exe: Path, args: dict, wrap=()) -> tuple[str, dict]:
    """(outcome, printed values) of the three FMUs in one C host process, empty environment."""
    argv = [*wrap, str(exe), "1000", "0.001", "plain", *[a for m in MODELS for a in args[m]]]
    done = run(argv, env={}, cwd=tempfile.gettempdir())
    values = {line.split()[0]: line.split()[1] for line in done.stdout.splitlines() if len(line.split()) == 2}
    if done.returncode == 0:
        return "ok", values
    return f"fails (exit {done.returncode}: {last_line(done.stderr)})", values


def fmu_matrix(builds: dict, work: Path) -> list[str]:
    exe = work / "host"
    run(["gcc", "-O1", "-Wall", f"-I{build_fmus._fmi2_headers()}", "-o", str(exe), str(C_HOST / "host.c"), "-ldl",
         "-lm", "-lpthread"]).check_returncode()
    rows, c_values, fmpy_results = [], {}, {}
    namespace = os.geteuid() == 0 and shutil.which("unshare")
    other = next((str(e) for e in sorted(Path("/root/.pyenv/versions").glob("3.*/bin/python3"))
                  if e.parent.parent.name.split(".")[1].isdigit() and int(e.parent.parent.name.split(".")[1]) >= 8
                  and int(e.parent.parent.name.split(".")[1]) != sys.version_info.minor), None)
    for label, folder in builds.items():
        sizes = ", ".join(f"{m} {(folder / f'{m}.fmu').stat().st_size / 1e6:.1f} MB" for m in (*MODELS, SIGNAL_SOURCE))
        rows.append(f"| {label} | size | {sizes} |")
        problems = {m: validate_fmu(str(folder / f"{m}.fmu")) for m in (*MODELS, SIGNAL_SOURCE)}
        rows.append(f"| {label} | FMPy `validate_fmu` | " + ", ".join(
            f"{m} {'ok' if not p else 'fails: ' + p[0]}" for m, p in problems.items()) + " |")
        outcomes = []
        for model in (*MODELS, SIGNAL_SOURCE):
            out = work / f"{label}_{model}.npy"
            done = run([sys.executable, "-c", FMPY_SIMULATE, str(folder / f"{model}.fmu"), str(out)], cwd=work)
            if done.returncode == 0 and out.is_file():
                fmpy_results[label, model] = np.load(out)
                same = "" if label == "regular" else (
                    ", = regular" if all(np.array_equal(fmpy_results[label, model][n], fmpy_results["regular", model][n])
                                         for n in fmpy_results[label, model].dtype.names) else ", differs from regular")
                outcomes.append(f"{model} ok{same}")
            else:
                outcomes.append(f"{model} fails ({last_line(done.stderr)})")
        rows.append(f"| {label} | FMPy {fmpy.__version__} `simulate_fmu`, 1 s, in Python {platform.python_version()} | "
                    + ", ".join(outcomes) + " |")
        args = host_args(folder, work / label)
        outcome, c_values[label] = c_host_runs(exe, args)
        same = "" if label == "regular" or outcome != "ok" else (
            ", the regular build's numbers" if c_values[label] == c_values["regular"] else ", other numbers than regular")
        rows.append(f"| {label} | C host (`host.c`), `env -i`, the three in one process, 1000 steps | {outcome}{same} |")
        if namespace:
            outcome, values = c_host_runs(exe, args, wrap=["unshare", "-m", str(C_HOST / "without_python.sh")])
            same = ", the regular build's numbers" if outcome == "ok" and values == c_values["regular"] else ""
            rows.append(f"| {label} | C host, `env -i`, mount namespace without any Python | {outcome}{same} |")
        if other:
            directory, model, guid = args["DriverNMS"][:3]
            done = run([other, str(C_HOST / "ctypes_host.py"), directory, model, guid])
            version = run([other, "-c", "import platform; print(platform.python_version())"]).stdout.strip()
            said = done.stdout.strip().splitlines()
            what = ("instantiated" if said[:1] == ["instance"] else f"refused: \"{said[1].split(' ', 1)[1]}\""
                    if len(said) > 1 else "`fmi2Instantiate` returns NULL, nothing logged" if said == ["NULL"]
                    else f"fails (exit {done.returncode}: {last_line(done.stderr)})")
            rows.append(f"| {label} | Python {version} host (ctypes), DriverNMS `fmi2Instantiate` | {what} |")
    return rows


# -- scenarios --------------------------------------------------------------------------------------
def cosim_run_every_step(name: str, fmu_dir: Path) -> tuple[dict, object]:
    """What cosim run computes (run.run: the calibration, then build.prepare), every step. The
    calibration with the scenario's own output interval, as cosim run (and cosim export) does:
    it measures ay on the recorded samples."""
    own = scenarios.Scenario.load(name, [])
    for i, spec in enumerate(own.experiment.inputs):
        if "calibrate" in spec:
            calibrate(own, i, fmu_dir)
    sc = scenarios.Scenario.load(name, [], output_interval=own.numerics.step)
    for spec, found in zip(sc.experiment.inputs, own.experiment.inputs):
        spec["fields"] = dict(found["fields"])
    series = TimeSeries()
    execution, _, _ = nms_build.prepare(sc, fmu_dir, observers=[series])
    result = execution.run(until=sc.experiment.duration)
    return series.table(), result, sc


def max_difference(ours: dict, theirs, shift: int = 0) -> float:
    """Over every output of ours; theirs row k against ours row k + shift (both as long as theirs)."""
    columns = [c for c in ours if c != "time"]
    n = min(len(ours["time"]) - shift, len(theirs[columns[0]]))
    return max(float(np.max(np.abs(np.asarray(theirs[c][:n]) - ours[c][shift:shift + n]))) for c in columns)


def scenario_matrix(fmu_dir: Path, names: list, third_party: set, work: Path) -> list[str]:
    try:
        import libcosimpy  # noqa: F401
        libcosim = True
    except ImportError:
        libcosim = False
    recipe = fmpy_recipe()
    rows = []
    for name in names:
        t0 = time.perf_counter()
        ssp = work / f"{name}.ssp"
        sc = scenarios.Scenario.load(name, [])
        info = export(sc, ssp, fmu_dir)
        ours, result, run_sc = cosim_run_every_step(name, fmu_dir)
        series = TimeSeries()
        summary = ssp_run.simulate(ssp, work / f"sim_{name}", output_interval=run_sc.numerics.step, observers=[series])
        sim = series.table()
        sources = ", ".join(f"{s} ({v['shape']})" for s, v in
                            ((s, sc_input(run_sc, s)) for s in info["signal_sources"])) or "none"
        calibrated = [c["amplitude"] for c in info.get("calibration", [])]
        run_amplitudes = [spec["fields"]["amplitude"] for spec in run_sc.experiment.inputs if "calibrate" in spec]
        amplitude = "" if not calibrated else (
            f"; amplitude {calibrated[0]:.6g} found at export, {'the same' if calibrated == run_amplitudes else 'not the same'}"
            " in cosim run")
        if summary.status.value == "ok" and result.status == "ok" and len(sim["time"]) == len(ours["time"]):
            simulated = f"{max_difference(ours, sim):.3g}"
        elif summary.status.value == "ok" and result.status == "uncontrollable":
            # cosim run's controllability watch stopped it; an SSP runner has none and runs on
            simulated = (f"{max_difference(ours, sim):.3g} to t = {ours['time'][-1]:g} s, where cosim run stops "
                         "(uncontrollable)")
        else:
            simulated = f"simulate {summary.status.value} / run {result.status}"
        fmpy_cell = libcosim_cell = "not run"
        if name in third_party:
            out = work / f"fmpy_{name}.npy"
            h, stop = run_sc.numerics.step, run_sc.experiment.duration
            done = run([sys.executable, "-c", recipe, str(ssp), repr(stop), repr(h), str(out)], cwd=work)
            if done.returncode == 0 and out.is_file():
                theirs = np.load(out)        # row k: the values after the step to t_k+1 (docs: FMPy point 7)
                fmpy_cell = f"{max_difference(ours, theirs, 1):.3g} ({len(theirs)} rows)"
            else:
                fmpy_cell = f"fails ({last_line(done.stderr)})"
            if libcosim:
                done = run([sys.executable, "-c", LIBCOSIM_RUN, str(ssp), repr(stop), repr(h)], cwd=work)
                if done.returncode == 0:
                    last = json.loads(done.stdout.strip().splitlines()[-1])
                    libcosim_cell = f"{max(abs(last[c] - ours[c][-1]) for c in ours if c != 'time'):.3g} (last values)"
                else:
                    libcosim_cell = f"fails ({last_line(done.stderr)})"
            else:
                libcosim_cell = "libcosimpy not installed"
        rows.append(f"| {name} | {sources}{amplitude} | {run_sc.experiment.duration:g} s | {simulated} | {fmpy_cell} "
                    f"| {libcosim_cell} |")
        print(f"{name}: {time.perf_counter() - t0:.0f} s  {rows[-1]}", file=sys.stderr, flush=True)
    return rows


def sc_input(sc, source: str) -> dict:
    """The [[input]] behind a source instance input<i>[_<instance>]."""
    return sc.experiment.inputs[int(source.removeprefix("input").split("_")[0])]


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--fmus", help="the regular build (default: built into a temporary folder)")
    parser.add_argument("--standalone", help="the standalone build (default: built into a temporary folder)")
    parser.add_argument("--scenarios", help="comma-separated (default: every scenario of cosim list)")
    parser.add_argument("--third-party", default=",".join(THIRD_PARTY),
                        help="the scenarios FMPy's SSP runner and libcosim run (default: one per kind of input)")
    parser.add_argument("--write", help="the Markdown file whose matrix block to replace (docs/importing.md)")
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="import_matrix_") as tmp:
        work = Path(tmp)
        builds = {"regular": Path(args.fmus).resolve() if args.fmus else None,
                  "standalone": Path(args.standalone).resolve() if args.standalone else None}
        for label, folder in builds.items():
            if folder is None:
                builds[label] = work / label
                build_fmus.build(builds[label], standalone=label == "standalone")
        names = args.scenarios.split(",") if args.scenarios else [n for n, _, _ in scenarios.list_scenarios()[0]]
        fmu_rows = fmu_matrix(builds, work)
        scenario_rows = scenario_matrix(builds["regular"], names, set(args.third_party.split(",")), work)
    text = "\n".join([
        BEGIN,
        f"Produced by `python tools/import_matrix.py` on {platform.system()} {platform.machine()}, Python "
        f"{platform.python_version()}, FMPy {fmpy.__version__}, on {time.strftime('%Y-%m-%d')}.",
        "", "| build | tool, what was run | result |", "|---|---|---|", *fmu_rows, "",
        "Scenarios: max abs difference from what `cosim run` computes, every output at every step in full "
        "double precision (FMPy's rows shifted by one step; libcosim: the last values).", "",
        "| scenario | inputs as sources | duration | `cosim simulate` | FMPy `simulate_ssp` | libcosim |",
        "|---|---|---|---|---|---|", *scenario_rows, END])
    if args.write:
        path = Path(args.write)
        page = path.read_text()
        head, rest = page.split(BEGIN, 1)
        path.write_text(head + text + rest.split(END, 1)[1])
    else:
        print(text)


if __name__ == "__main__":
    main()
