"""cosim command line: build | list | run | identify | sweep | optimize | report | export | simulate.

The top layer: it reads arguments and calls down into the studies (sweep, optimize, report,
normalised costs), the NMS set-up (scenarios, one run) and the FMU build.

Exit codes: 0 ok, 2 bad input (one line on stderr naming the file or flag, the field and the
fix, nothing run, no earlier output touched), 3 uncontrollable, 4 failed (also a run beyond
--timeout), 128 + N for signal N (130 SIGINT, 143 SIGTERM: results so far kept, marked
interrupted). A run that hangs inside an FMU call is ended too, GRACE_SECONDS after the signal
or the timeout, by the watchdog (cosim/interrupt.py; _hung below)."""
from __future__ import annotations

import argparse
import os
import sys
from contextlib import contextmanager
from pathlib import Path

from . import interrupt, resources        # both light: the master, numpy and fmpy come after the handlers

from .runner.summary import RunSummary, Status     # light too: enum and dataclasses

STATUS_EXIT = {status.value: status.exit_code() for status in Status}   # an interrupted run: 128 + N (_outcome)


class _Parser(argparse.ArgumentParser):
    """argparse with its errors on one line, like every other bad input."""

    def error(self, message):
        self.exit(2, f"cosim: error: {self.prog}: {message} (fix: see '{self.prog} --help')\n")


MAX_WORKERS_PER_CORE = 8          # beyond this, processes only compete for the cores


def _workers(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
    limit = MAX_WORKERS_PER_CORE * (os.cpu_count() or 1)
    if not 1 <= value <= limit:
        raise argparse.ArgumentTypeError(f"must be from 1 to {limit} ({MAX_WORKERS_PER_CORE} per core), got {value}")
    return value


def _folder(text: str) -> str:
    if not text.strip():
        raise argparse.ArgumentTypeError("is empty")
    return text


MAX_TIMEOUT = 30 * 86400.0        # 30 days: beyond it, leave --timeout out


def _seconds(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number of seconds") from None
    if not 0 < value <= MAX_TIMEOUT:
        raise argparse.ArgumentTypeError(f"must be > 0 and at most {MAX_TIMEOUT:g} s (30 days), got {text}")
    return value


TIMEOUT_HELP = ("[s] wall time the command may take; beyond it the run ends as failed (exit 4), its results so "
                "far kept, also when an FMU call does not return")

# The help of the options a run and an export share (cosim run --help, cosim export --help)
STEP_HELP = ("[s] macro step (default: the scenario's step, else 0.001 s = 1 ms); at most 0.004 s (4 ms, the "
             "stable limit of the explicit coupling, docs/numerics.md), at least 1e-6 s")
SET_HELP = ("set any FMU parameter or scenario field, repeatable: driver.u_cc=0.5, steering.K_assist=2, "
            "driver.enable_reflexes=false (Booleans: true or false), driver.variant=\"original\", "
            "scenario.duration=5; the value is a TOML literal, checked against the parameter's range")
OUTPUT_INTERVAL_HELP = "[s] recording interval of results.csv (default: the scenario's, else 0.01 s); at least the step"
LIST_WIDTH = 32           # cosim list: columns up to this wide are aligned, a longer entry keeps two spaces
PIPE_CLOSED_EXIT = 141    # 128 + SIGPIPE, as a shell tool whose reader went away (cosim list | head -1)


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version
    try:
        return version("nms-cosim")
    except PackageNotFoundError:          # a clone on PYTHONPATH without pip install -e
        return "(not installed)"


@contextmanager
def _quiet_on_closed_pipe():
    """A reader that closed stdout early (| head) ends the command quietly: no BrokenPipeError
    traceback, now or when Python flushes stdout at exit (its output is pointed at devnull)."""
    try:
        try:
            yield
        finally:
            sys.stdout.flush()
    except BrokenPipeError:
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())


def main(argv=None) -> int:
    with _quiet_on_closed_pipe():
        return _main(argv)
    return PIPE_CLOSED_EXIT


def _main(argv) -> int:
    parser = _Parser(prog="cosim", description="NMS driver co-simulation")
    parser.add_argument("--version", action="version", version=f"cosim (nms-cosim) {_version()}")
    sub = parser.add_subparsers(dest="command", required=True)
    b = sub.add_parser("build", help="build the FMUs")
    b.add_argument("--out", default=None, help=f"FMU directory (default: {resources.fmu_dir_rule()})")
    b.add_argument("--standalone", action="store_true",
                   help="each FMU carries its own Python runtime and numpy: runs on Linux x86-64 without Python "
                        "(docs/importing.md)")
    sub.add_parser("list", help="list the scenarios, then the sweeps and optimisations (the name to type first)")
    r = sub.add_parser("run", help="run one scenario")
    r.add_argument("scenario", help="scenario name (cosim list) or TOML file")
    r.add_argument("--out", type=_folder, default=None, help="output directory (default results/SCENARIO)")
    r.add_argument("--step", type=float, default=None, help=STEP_HELP)
    r.add_argument("--set", action="append", default=[], metavar="INSTANCE.PARAM=VALUE", help=SET_HELP)
    r.add_argument("--vehicle", default=None, help="TOML mapping of your own vehicle FMU")
    r.add_argument("--fmus", default=None, help=f"directory of the built FMUs (default: {resources.fmu_dir_rule()})")
    r.add_argument("--output-interval", type=float, default=None, help=OUTPUT_INTERVAL_HELP)
    r.add_argument("--no-plots", action="store_true", help="write results.csv and summary.json only (faster; "
                   "the earlier run's plots in --out are removed)")
    r.add_argument("--no-progress", action="store_true",
                   help="no progress line (shown only on a terminal, for a run of more than 2 s)")
    r.add_argument("--allow-large", action="store_true",
                   help="run even beyond the size limits that refuse an absurd run before it starts")
    r.add_argument("--timeout", type=_seconds, default=None, help=TIMEOUT_HELP)
    r.add_argument("--error-estimate", action="store_true",
                   help="estimate the coupling error of every output (two companion runs; summary.json coupling_error)")
    r.add_argument("--algorithm", choices=("fixed", "adaptive"), default="fixed",
                   help="fixed macro step (default) or the error-controlled adaptive master")
    r.add_argument("--tolerance", type=float, default=None,
                   help="adaptive master: the tolerance of the coupling error per macro step (default 1e-3)")
    idf = sub.add_parser("identify", help="the equivalent linear bicycle of your vehicle FMU, for the driver")
    idf.add_argument("--vehicle", required=True, help="TOML mapping of your own vehicle FMU (cosim run --vehicle)")
    idf.add_argument("--speed", type=float, default=None,
                     help="[m/s] identify at this speed (needs [vehicle] speed_parameter); default: the file's")
    idf.add_argument("--no-write", action="store_true", help="print only; leave [identified] of the file as it is")
    for name, help_ in (("sweep", "run a sweep file (e.g. sweeps/table6.toml)"),
                        ("optimize", "run an optimisation file (e.g. optimizations/driver.toml)")):
        c = sub.add_parser(name, help=help_)
        c.add_argument("file", help=f"a name ('cosim list': {'table6' if name == 'sweep' else 'driver'}) or a TOML file")
        c.add_argument("--out", type=_folder, required=True, help="output directory")
        c.add_argument("--vehicle", default=None, help="TOML mapping of your own vehicle FMU, in every run "
                       "(wins over the file's vehicle)")
        _batch_options(c)
    rp = sub.add_parser("report", help="reproduce chapters 5-7 beside the thesis (HTML + Markdown)")
    rp.add_argument("--out", type=_folder, default="report", help="output directory (default report/)")
    _batch_options(rp)
    fe = sub.add_parser("feel", help="the ISO steering-feel tests and the lane change of one car beside Table 2's "
                        "and the typical car (HTML + Markdown)")
    fe.add_argument("--vehicle", default=None, help="TOML mapping of your own vehicle FMU (default: the built-in car)")
    fe.add_argument("--set", action="append", default=[], metavar="INSTANCE.PARAM=VALUE",
                    help="for the car under test (not for Table 2's and the typical car)")
    fe.add_argument("--out", type=_folder, default="feel", help="output directory (default feel/)")
    _batch_options(fe)
    ex = sub.add_parser("export", help="write a scenario as an SSP 1.0 archive")
    ex.add_argument("scenario", help="scenario name (cosim list) or TOML file")
    ex.add_argument("--ssp", type=_folder, required=True, help="the .ssp file to write")
    ex.add_argument("--set", action="append", default=[], metavar="INSTANCE.PARAM=VALUE", help=SET_HELP)
    ex.add_argument("--fmus", default=None, help="directory of the built FMUs (default: as for cosim run)")
    ex.add_argument("--step", type=float, default=None, help=STEP_HELP + "; into the default experiment")
    ex.add_argument("--output-interval", type=float, default=None, help=OUTPUT_INTERVAL_HELP)
    sm = sub.add_parser("simulate", help="run an SSP of FMI 2.0 co-simulation FMUs on the master")
    sm.add_argument("ssp", help="the .ssp file")
    sm.add_argument("--stop-time", type=float, default=None, help="[s] (default: the SSD's DefaultExperiment)")
    sm.add_argument("--step", type=float, default=None, help="macro step [s] (default: the SSD's annotation)")
    sm.add_argument("--output-interval", type=float, default=None,
                    help="[s] recording interval (default: the SSD's annotation, else every macro step)")
    sm.add_argument("--out", type=_folder, default=None, help="output directory (default results/NAME-OF-THE-SSP)")
    sm.add_argument("--allow-large", action="store_true", help="run even beyond the size limits")
    sm.add_argument("--timeout", type=_seconds, default=None, help=TIMEOUT_HELP)
    args = parser.parse_args(argv)
    with interrupt.handled():
        try:
            with interrupt.watchdog(_hung, timeout=getattr(args, "timeout", None)):
                return _checked(args)
        except interrupt.Interrupted as sig:
            kept = "the finished runs are in the run cache: the same command resumes" \
                if args.command in ("sweep", "optimize", "report") else "nothing was run"
            print(f"cosim: interrupted by {sig.name}: {kept}; no earlier output was replaced", file=sys.stderr)
            return sig.exit_code


def _checked(args) -> int:
    from .master import StopRun, UserError    # imported under the handlers: Ctrl-C here is clean too
    try:
        return _dispatch(args)
    except UserError as err:
        print(f"cosim: error: {err}", file=sys.stderr)
        return 2
    except StopRun as err:                    # cosim identify of an FMU that breaks
        print(f"cosim: {err.status}: {err.message}", file=sys.stderr)
        return STATUS_EXIT.get(err.status, 4)


def _batch_options(p):
    p.add_argument("--fmus", default=None, help=f"directory of the built FMUs (default: {resources.fmu_dir_rule()})")
    p.add_argument("--workers", type=_workers, default=None, help="local worker processes (default: all cores)")
    p.add_argument("--scheduler", default=None, help="dask.distributed scheduler address (e.g. tcp://host:8786)")
    p.add_argument("--cache", default=None, help=f"run cache directory (default: {resources.cache_dir_rule()})")
    p.add_argument("--no-progress", action="store_true", help="no progress bar of the runs (shown only on a terminal)")


def _batch(args):
    from .nms.system.build import DEFAULT_FMU_DIR
    from .studies.runs import DEFAULT_CACHE, Batch
    return Batch(Path(args.fmus) if args.fmus else DEFAULT_FMU_DIR, Path(args.cache) if args.cache else DEFAULT_CACHE,
                 workers=args.workers, scheduler=args.scheduler, progress=not args.no_progress)


def _dispatch(args) -> int:
    from .runner.outputs import OutputFolder, dumps, writable_folder
    if args.command == "build":
        from .master import UserError
        out = writable_folder(Path(args.out) if args.out else resources.default_fmu_dir(), "--out", "folder for the FMUs")
        sys.path.insert(0, str(resources.ROOT))      # build_fmus.py beside cosim/ (clone or site-packages)
        import build_fmus
        try:
            fmus = build_fmus.build(out, standalone=args.standalone)
        except OSError as err:                       # e.g. the disk filled up while the FMUs were written
            raise UserError("--out", str(out), f"cannot write the FMUs: {err.strerror or err}",
                            "give a folder for the FMUs on a file system with room you can write to") from None
        for fmu in fmus:
            print(fmu)
        return 0
    if args.command == "simulate":
        from .runner import ssp_run as ssp
        out = Path(args.out) if args.out else Path("results") / Path(args.ssp).stem
        summary = ssp.simulate(args.ssp, out, args.stop_time, args.step, args.output_interval,
                               allow_large=args.allow_large)
        print(dumps({"ssp": summary.record["ssp"], "status": summary.status.value}
                    | {k: summary.record[k] for k in ("stop_time", "step", "steps", "wall_seconds")}
                    | {"out": str(out)}, indent=1))
        return _outcome(summary, out)
    if args.command == "identify":
        return _identify(args)
    from .nms import scenarios
    if args.command == "list":
        found, problems = scenarios.list_scenarios()
        from .studies.files import list_studies
        rows = found + list_studies()            # first column: what to type after run / sweep / optimize
        first, width = (min(max((len(row[i]) for row in rows), default=0), LIST_WIDTH) for i in (0, 1))
        for name, thesis, description in rows:
            print(f"{name:{first}s}  {thesis:{width}s}  {description}")
        for err in problems:
            print(f"cosim: error: {err}", file=sys.stderr)
        return 2 if problems else 0
    if args.command in ("sweep", "optimize"):
        import importlib
        import time
        module = importlib.import_module(f".studies.{args.command}", __package__)   # load, run, write
        spec = module.load(args.file)
        if args.vehicle is not None:                   # --vehicle wins over the file's vehicle
            spec.vehicle = args.vehicle
        t0 = time.perf_counter()
        with _batch(args) as batch, OutputFolder(args.out, "--out", owned=module.OUTPUT_FILES) as folder:
            results = module.run(spec, batch)          # checks every run before the first starts
            module.write(spec, results, folder.staging)
            folder.commit()
            stats = (batch.computed, batch.cached, batch.uncached)
        print(f"{spec.name}: {len(results)} {'cells' if args.command == 'sweep' else 'optima'}, {stats[0]} runs "
              f"computed, {stats[1]} from the cache, {time.perf_counter() - t0:.1f} s -> {args.out}")
        _warn_uncached(stats[2])
        return 0
    if args.command == "feel":
        return _feel(args)
    from .nms.system import run
    from .nms.system.build import DEFAULT_FMU_DIR
    if args.command == "report":
        from .studies.report import build
        with _batch(args) as batch, OutputFolder(args.out, "--out", owned=build.OUTPUT_FILES) as folder:
            r = build.build(folder.staging, batch)          # the batch knows the FMU folder
            folder.commit()
            uncached = batch.uncached
        counts = {v: sum(1 for _, x, _ in r["verdicts"] if x == v) for v in ("holds", "does not hold", "not comparable")}
        print(f"report: {args.out}/index.html in {r['wall']:.0f} s; claims {counts}; Table 6 {r['counts']}")
        _warn_uncached(uncached)
        return 0
    sc = scenarios.Scenario.load(args.scenario, args.set, step=args.step, output_interval=args.output_interval,
                                 allow_large=getattr(args, "allow_large", False))
    if args.command == "export":
        from .nms.system.ssp_export import export
        info = export(sc, Path(args.ssp), Path(args.fmus) if args.fmus else DEFAULT_FMU_DIR)
        print(dumps(info, indent=1))
        return 0
    out = Path(args.out) if args.out else Path("results") / sc.name
    fmu_dir = Path(args.fmus) if args.fmus else DEFAULT_FMU_DIR
    from .studies.runs import reference_costs
    costs = reference_costs(sc, fmu_dir, vehicle=args.vehicle, sets=args.set)
    tolerance = _tolerance(args)
    summary = run.run(sc, out, fmu_dir=fmu_dir, vehicle_file=args.vehicle, plots=not args.no_plots,
                      extra_metrics=costs, progress=not args.no_progress,
                      error_estimate=args.error_estimate, tolerance=tolerance)
    for line in summary.record.get("vehicle", {}).get("warnings", ()):
        print(f"cosim: warning: {line}", file=sys.stderr)
    print(dumps({"scenario": summary.record["scenario"], "status": summary.status.value,
                 "out": str(out), **summary.metrics}, indent=1))
    _print_coupling(summary)
    return _outcome(summary, out)


def _tolerance(args) -> float | None:
    """--algorithm adaptive's tolerance (default 1e-3); --tolerance alone is refused."""
    from .master import UserError
    if args.algorithm == "fixed":
        if args.tolerance is not None:
            raise UserError("--tolerance", "--algorithm", "a tolerance is for the adaptive master only",
                            "add --algorithm adaptive, or leave out --tolerance")
        return None
    tolerance = 1e-3 if args.tolerance is None else args.tolerance
    if not 0 < tolerance < 1:
        raise UserError("--tolerance", "tolerance", f"must be in (0, 1), got {tolerance!r}", "give e.g. 1e-3")
    return tolerance


def _print_coupling(summary):
    """The coupling error's line (with --error-estimate) and the indicator's warnings (stderr)."""
    from .nms.system.coupling import headline
    line = headline(summary)
    if line:
        print(line)
    for warning in (summary.get("coupling_indicator") or {}).get("warnings", []):
        print(f"cosim: warning: {warning}", file=sys.stderr)
    if summary.get("coupling_notice"):
        print(f"cosim: note: {summary['coupling_notice']}", file=sys.stderr)


def _identify(args) -> int:
    """cosim identify: print the equivalent bicycle and its fit, and (for the file's own
    parameters) write them into the file's [identified] table, which `cosim run --vehicle` uses."""
    import datetime
    from .nms.vehicles import identify
    found = identify.identify_file(args.vehicle, args.speed, progress=True)
    swap, speed = found.swap, args.speed
    print(identify.report(swap, found.slave, found.result))
    poor = found.poor_fit()
    if poor:
        print(f"cosim: warning: the bicycle accounts for less than {identify.MIN_VAF:.0%} of {', '.join(poor)}: "
              f"cosim run will not let the driver believe it; give [driver] im_* in {swap.where} instead")
    if args.no_write:
        return 0
    if speed is None:
        identify.write_identified(swap, found.result, found.fmu_sha256, datetime.date.today().isoformat())
        print(f"-> [identified] of {swap.where}")
    else:
        print(f"(identified at --speed {speed:g}: cached for runs with --set vehicle.{swap.speed_parameter}={speed:g}; "
              f"[identified] of {swap.where} keeps the file's own speed)")
    return 0


def _feel(args) -> int:
    """cosim feel: the steering-feel page of one car; its headline numbers printed."""
    from .runner.outputs import OutputFolder
    from .studies import feel
    with _batch(args) as batch, OutputFolder(args.out, "--out", owned=feel.OUTPUT_FILES) as folder:
        page = feel.run(args.vehicle, tuple(args.set), batch, folder.staging)
        feel.write(page, folder.staging)
        folder.commit()
        uncached = batch.uncached
    print(f"feel: {args.out}/index.html ({args.out}/feel.md) for {page['car']['model']}, sha256 {page['car']['sha256'][:16]}")
    for line in feel.headline(page):
        print(f"  {line}")
    _warn_uncached(uncached)
    return 0


def _warn_uncached(n: int):
    if n:
        print(f"cosim: warning: {n} results could not be written to the run cache (full or read-only?); "
              "they are in the output but will be computed again next time", file=sys.stderr)


def _hung(where: tuple, signum: int | None):
    """The watchdog's end of a command whose main thread stays in one FMU call after a signal
    (signum) or the timeout (None): the runs in progress abandoned (their partial results
    committed), one line, the exit code, and the process ends at once (os._exit: the FMU call
    never returns)."""
    hang = f"{where[0]}.{where[1]}"
    ended = interrupt.abandon(hang)                                  # innermost run first
    t = next((t for t, _ in ended if t is not None), None)
    folder = next((f for _, f in reversed(ended) if f is not None), None)
    kept = f"(partial results in {folder})" if folder is not None else \
        "(nothing written: the earlier results, if any, are left as they were)"
    at = f"at t = {t:.3f} s; " if t is not None else ""
    late = f"({at}it did not return within {interrupt.GRACE_SECONDS:g} s"
    if signum is None:
        line, code = f"cosim: failed: timeout after {interrupt.STATE.timeout:g} s in {hang} {late}) {kept}", 4
    else:
        sig = interrupt.Interrupted(signum)
        line, code = f"cosim: interrupted by {sig.name} in {hang} {late} of the signal) {kept}", sig.exit_code
    try:
        sys.stdout.flush()
        print(line, file=sys.stderr, flush=True)
    finally:
        os._exit(code)


def _outcome(summary: RunSummary, out: Path) -> int:
    """The exit code of one run, and for anything but ok one line on what happened and where
    its results are."""
    where = f"(partial results in {out})" if summary.written else \
        f"(nothing to show: the earlier results in {out}, if any, are left as they were)"
    if interrupt.STATE.pending == interrupt.TIMEOUT and summary.ok:     # e.g. in its reference run
        print(f"cosim: failed: timeout after {interrupt.STATE.timeout:g} s (--timeout), after the run was "
              f"complete {where.replace('partial ', '')}", file=sys.stderr)
        return Status.FAILED.exit_code()
    if interrupt.STATE.pending not in (None, interrupt.TIMEOUT):
        sig = interrupt.Interrupted(interrupt.STATE.pending)
        done = "after the run was complete" if summary.ok else f"at t = {summary.t_end or 0.0:.3f} s"
        where = where.replace("partial ", "") if summary.ok else where
        print(f"cosim: interrupted by {sig.name} {done} {where}", file=sys.stderr)
        return sig.exit_code
    if not summary.ok:
        print(f"cosim: {summary.status.value}: {summary.message} {where}", file=sys.stderr)
    return summary.status.exit_code()
