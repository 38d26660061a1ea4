"""Damaged files where the tool reads them: one line, never a traceback, nothing that hangs.

Every file `cosim` reads is damaged in several ways: truncated, overwritten with random bytes,
emptied, replaced by a folder or by a FIFO (which would block a reader for ever); an archive also
keeps its directory but loses its data (one member's bytes flipped: a bad CRC); a text file
also becomes 65 MiB of zeros (more than any scenario, study, mapping or road file may have). The tests run as
root, so unreadable permissions cannot be tried; the folder and the FIFO stand in for them.

- A file the user names (scenario, road, sweep, optimisation, --vehicle mapping and its FMU,
  the FMUs of --fmus for run, sweep, report and export, an SSP) gives bad input: exit 2 and ONE
  line "cosim: error: ..." naming the file and a fix, before any simulation starts (the guard of
  the bad-input corpus: Execution.initialize and Batch.submit raise), the earlier results in
  --out untouched.
- The files of cosim's own (a run-cache entry, an identification-cache entry) are a miss when
  damaged (also valid JSON that is not what was written, e.g. status ok without metrics): the
  run is computed again and the command succeeds with the clean results.
- cosim's own files in an output folder (its lock, its list of files) as a folder or a FIFO, and
  `cosim build --out` into a folder that cannot hold files, are one line too.
"""
from __future__ import annotations

import json
import os
import random
import shutil
import signal
import sys
import zipfile
from pathlib import Path

import pytest

from cosim import cli, resources
from cosim.master.execution import Execution
from cosim.studies.runs import Batch

from c_vehicle_mapping import mapping_text
from build_c_vehicle import build_c_vehicle_fmu

HANG_SECONDS = 60
SCENARIO = """[scenario]
name = "custom"
description = "a user scenario on a CSV road"
thesis = "6.2"
duration = 0.3
road = "road.csv"

[[input]]
target = "steering.F_rack_dist"
shape = "pulse"
start = 0.05
duration = 0.1
edge = 0.02
amplitude = 100.0
"""
ROAD = "x,y\n" + "".join(f"{10 * i},0\n" for i in range(60))
SWEEP = """[sweep]
name = "mine"
description = "my sweep"
thesis = "6.5"

[[environment]]
name = "lc"
label = "Lane change"
scenario = "user.toml"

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
"""
OPTIMISATION = """[optimize]
name = "mine"
description = "my optimisation"
thesis = "6.6"
base_set = []
moods = ["P"]

[[environment]]
name = "lc"
label = "Lane change"
scenario = "user.toml"

[[parameter]]
name = "u_cc"
label = "u_cc"
target = "driver.u_cc"
bounds = [0.0, 1.0]
"""
VEHICLE = '[vehicle]\nfmu = "MyCar.fmu"\n\n[vehicle.ports]\nY = "Y"\n\n[vehicle.parameters]\nvx = 22.2\n'
SEED = {"results.csv": b"OLD,CSV\n", "summary.json": b'{"status": "ok", "old": true}\n'}


class RunStarted(BaseException):
    """A simulation was about to start: the damaged file was not refused up front."""


class Hung(BaseException):
    """The command took longer than HANG_SECONDS."""


# -- the damage ---------------------------------------------------------------------------------

def bad_crc(path: Path):
    """One member's compressed bytes flipped in the middle: the archive's directory reads, its
    data does not (zipfile: 'Bad CRC-32', zlib: 'invalid ...')."""
    data = bytearray(path.read_bytes())
    with zipfile.ZipFile(path) as z:
        info = max(z.infolist(), key=lambda i: i.compress_size)
    start = info.header_offset + 30 + len(info.filename.encode()) + len(info.extra) + info.compress_size // 2
    for k in range(64):
        data[start + k] ^= 0x5A
    path.write_bytes(bytes(data))


def damage(path: Path, kind: str):
    good = path.read_bytes()
    path.unlink()
    if kind == "truncated":
        path.write_bytes(good[: len(good) // 2])
    elif kind == "random":
        path.write_bytes(random.Random(kind + path.name).randbytes(max(64, min(len(good), 4096))))
    elif kind == "empty":
        path.write_bytes(b"")
    elif kind == "folder":
        path.mkdir()
    elif kind == "fifo":
        os.mkfifo(path)
    elif kind == "bad-crc":
        path.write_bytes(good)
        bad_crc(path)
    elif kind == "huge":                           # 65 MiB of zeros, sparse: more than any file of cosim's
        with open(path, "wb") as f:
            f.truncate(65 * 2**20)
    else:
        raise ValueError(kind)


TEXT = ("truncated", "random", "empty", "folder", "fifo", "huge")
ARCHIVE = TEXT + ("bad-crc",)


# -- the work folder -----------------------------------------------------------------------------

@pytest.fixture(scope="module")
def exported_ssp(fmu_dir, tmp_path_factory):
    ssp = tmp_path_factory.mktemp("ssp") / "dlc.ssp"
    assert cli.main(["export", "dlc_80", "--ssp", str(ssp), "--fmus", str(fmu_dir)]) == 0
    return ssp


def work_folder(root: Path, fmu_dir: Path, ssp: Path) -> Path:
    (root / "user.toml").write_text(SCENARIO)
    (root / "road.csv").write_text(ROAD)
    (root / "study.toml").write_text(SWEEP)
    (root / "opt.toml").write_text(OPTIMISATION)
    (root / "veh.toml").write_text(VEHICLE)
    shutil.copyfile(fmu_dir / "VehicleBicycle.fmu", root / "MyCar.fmu")
    shutil.copytree(fmu_dir, root / "fmus")
    shutil.copyfile(ssp, root / "x.ssp")
    (root / "out").mkdir()
    for name, data in SEED.items():
        (root / "out" / name).write_bytes(data)
    return root


def invoke(argv):
    """(exit code, problem): cli.main in this process, an alarm against a hang."""
    def hung(signum, frame):
        raise Hung(f"no answer after {HANG_SECONDS} s")
    old = signal.signal(signal.SIGALRM, hung)
    signal.alarm(HANG_SECONDS)
    try:
        return cli.main(argv), None
    except SystemExit as exc:
        return exc.code, None
    except (RunStarted, Hung) as exc:
        return None, f"{type(exc).__name__}: {exc}"
    except Exception as exc:                       # a traceback for a user
        return None, f"traceback: {type(exc).__name__}: {exc}"
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)


@pytest.fixture
def no_simulation(monkeypatch):
    def initialize(self, *args, **kwargs):
        raise RunStarted("Execution.initialize called")

    def submit(self, spec, *args, **kwargs):
        raise RunStarted(f"Batch.submit called with {spec!r}")
    monkeypatch.setattr(Execution, "initialize", initialize)
    monkeypatch.setattr(Batch, "submit", submit)


def assert_refused_in_one_line(code, problem, err, *fragments):
    assert problem is None, problem
    lines = [line for line in err.splitlines() if line.strip()]
    assert code == 2 and len(lines) == 1 and "Traceback" not in err, (code, err)
    assert lines[0].startswith("cosim: error:") and "fix:" in lines[0], lines[0]
    for fragment in fragments:
        assert fragment in lines[0], (fragment, lines[0])


RUN = ["run", "user.toml", "--out", "out", "--fmus", "fmus", "--no-plots"]
STUDY = ["--out", "out", "--fmus", "fmus", "--cache", "cache", "--no-progress"]
USER_FILES = {        # the file, the command that reads it, the damages
    "scenario": ("user.toml", RUN, TEXT),
    "road": ("road.csv", RUN, TEXT),
    "sweep": ("study.toml", ["sweep", "study.toml", *STUDY], TEXT),
    "optimisation": ("opt.toml", ["optimize", "opt.toml", *STUDY], TEXT),
    "vehicle-mapping": ("veh.toml", [*RUN, "--vehicle", "veh.toml"], TEXT),
    "vehicle-fmu": ("MyCar.fmu", ["run", "dlc_80", "--vehicle", "veh.toml", "--out", "out", "--fmus", "fmus",
                                  "--no-plots"], ARCHIVE),
    "fmus-run": ("fmus/VehicleBicycle.fmu", RUN, ARCHIVE),
    "fmus-sweep": ("fmus/DriverNMS.fmu", ["sweep", "study.toml", *STUDY], ("truncated", "bad-crc")),
    "fmus-report": ("fmus/SteeringSystem.fmu", ["report", "--out", "out", "--fmus", "fmus", "--cache", "cache",
                                                "--no-progress"], ("random", "bad-crc")),
    "fmus-export": ("fmus/SteeringSystem.fmu", ["export", "dlc_80", "--ssp", "y.ssp", "--fmus", "fmus"],
                    ("truncated", "bad-crc")),
    "ssp": ("x.ssp", ["simulate", "x.ssp", "--out", "out", "--stop-time", "0.2"], ARCHIVE),
}
USER_CASES = [(what, kind) for what, (_, _, kinds) in USER_FILES.items() for kind in kinds]


@pytest.mark.parametrize("what, kind", USER_CASES, ids=[f"{w}-{k}" for w, k in USER_CASES])
def test_a_damaged_file_the_user_names_is_one_line_before_any_run(what, kind, fmu_dir, exported_ssp, tmp_path,
                                                                  monkeypatch, capfd, no_simulation):
    rel, argv, _ = USER_FILES[what]
    work = work_folder(tmp_path, fmu_dir, exported_ssp)
    monkeypatch.chdir(work)
    monkeypatch.setenv(resources.CACHE_DIR_ENV, str(work / "default-cache"))
    damage(work / rel, kind)
    capfd.readouterr()
    code, problem = invoke(argv)
    err = capfd.readouterr().err
    assert_refused_in_one_line(code, problem, err, Path(rel).name)
    assert {p.name: p.read_bytes() for p in (work / "out").iterdir()} == SEED      # the earlier results


@pytest.mark.parametrize("own, kind", [(o, k) for o in (".cosim.lock", ".cosim-files.json") for k in ("folder", "fifo")])
def test_cosims_own_file_in_the_output_folder_damaged_is_one_line(own, kind, fmu_dir, exported_ssp, tmp_path,
                                                                   monkeypatch, capfd, no_simulation):
    work = work_folder(tmp_path, fmu_dir, exported_ssp)
    monkeypatch.chdir(work)
    (work / "out" / own).write_text("1")
    damage(work / "out" / own, kind)
    capfd.readouterr()
    code, problem = invoke(RUN)
    assert_refused_in_one_line(code, problem, capfd.readouterr().err, own, "--out")


@pytest.mark.parametrize("out", ["/proc/nms-cosim-fmus", "/proc", "/proc/self", "/sys/kernel", "/dev/null/fmus"])
def test_build_into_a_folder_that_cannot_hold_files_is_one_line(out, capfd, no_simulation):
    capfd.readouterr()
    code, problem = invoke(["build", "--out", out])
    line = capfd.readouterr().err
    assert_refused_in_one_line(code, problem, line, "--out")
    assert out in line or str(Path(out).parent) in line, line


# -- the caches: a damaged entry is a miss ---------------------------------------------------------

CACHE_DAMAGE = TEXT + ("json:[1, 2]", 'json:{"status": "ok", "message": ""}',
                       'json:{"status": "ok", "message": "", "metrics": {}}', "edited-metric")


def damage_entry(path: Path, kind: str):
    if kind.startswith("json:"):
        path.write_text(kind[5:])
    elif kind == "edited-metric":                   # valid, of the right shape, but not what was written
        entry = json.loads(path.read_text())
        entry["metrics"] = {k: (v * 2 if isinstance(v, float) else v) for k, v in entry["metrics"].items()}
        path.write_text(json.dumps(entry))
    else:
        damage(path, kind)


@pytest.fixture(scope="module")
def clean_sweep(fmu_dir, exported_ssp, tmp_path_factory):
    """A work folder whose sweep ran once into cache/ (its entries), and the clean table."""
    work = work_folder(tmp_path_factory.mktemp("clean_sweep"), fmu_dir, exported_ssp)
    old = os.getcwd()
    os.chdir(work)
    try:
        assert cli.main(["sweep", "study.toml", *STUDY, "--workers", "1"]) == 0
    finally:
        os.chdir(old)
    entries = sorted(p.name for p in (work / "cache").glob("*.json"))
    assert len(entries) == 2
    return work, entries, (work / "out" / "results.csv").read_bytes()


@pytest.mark.parametrize("kind", CACHE_DAMAGE)
def test_a_damaged_run_cache_entry_is_computed_again(kind, clean_sweep, tmp_path, monkeypatch, capfd):
    source, entries, table = clean_sweep
    work = tmp_path / "work"
    shutil.copytree(source, work, symlinks=True)
    monkeypatch.chdir(work)
    for name in entries:
        damage_entry(work / "cache" / name, kind)
    capfd.readouterr()
    code, problem = invoke(["sweep", "study.toml", *STUDY, "--workers", "1"])
    captured = capfd.readouterr()
    assert problem is None and code == 0, (problem, captured.err)
    assert "2 runs computed, 0 from the cache" in captured.out, captured.out
    assert (work / "out" / "results.csv").read_bytes() == table
    for name in entries:                               # written anew, whole
        assert json.loads((work / "cache" / name).read_text())["status"] == "ok"


@pytest.fixture(scope="module")
def identified_once(fmu_dir, tmp_path_factory):
    """A folder with the C vehicle and its mapping, identified once into cache/identified/."""
    work = tmp_path_factory.mktemp("identified")
    fmu = build_c_vehicle_fmu(work)
    (work / "car.toml").write_text(mapping_text(fmu.name))
    env = os.environ.get(resources.CACHE_DIR_ENV)
    os.environ[resources.CACHE_DIR_ENV] = str(work / "cache")
    try:
        assert cli.main(["run", "dlc_80", "--vehicle", str(work / "car.toml"), "--fmus", str(fmu_dir), "--out",
                         str(work / "out"), "--no-plots", "--set", "scenario.duration=0.2"]) == 0
    finally:
        os.environ.pop(resources.CACHE_DIR_ENV) if env is None else os.environ.__setitem__(resources.CACHE_DIR_ENV, env)
    entries = sorted((work / "cache" / "identified").glob("*.json"))
    assert len(entries) == 1
    return work


@pytest.mark.parametrize("kind", CACHE_DAMAGE[:-3] + ('json:{"key": 1}',))
def test_a_damaged_identification_cache_entry_is_identified_again(kind, identified_once, fmu_dir, tmp_path,
                                                                 monkeypatch, capfd):
    work = tmp_path / "work"
    shutil.copytree(identified_once, work, symlinks=True)
    monkeypatch.setenv(resources.CACHE_DIR_ENV, str(work / "cache"))
    (entry,) = (work / "cache" / "identified").glob("*.json")
    damage_entry(entry, kind)
    capfd.readouterr()
    code, problem = invoke(["run", "dlc_80", "--vehicle", str(work / "car.toml"), "--fmus", str(fmu_dir), "--out",
                            str(work / "out"), "--no-plots", "--set", "scenario.duration=0.2"])
    captured = capfd.readouterr()
    assert problem is None and code == 0, (problem, captured.err)
    summary = json.loads((work / "out" / "summary.json").read_text())
    assert summary["vehicle"]["identified"]["source"] == "identified"        # not "identified (cache ...)"
    if kind not in ("folder", "fifo"):                                          # stored anew, whole
        assert json.loads(entry.read_text())["driver"]


def test_the_damage_itself_is_what_the_tests_say(tmp_path):
    """Control: each kind of damage does damage (a reader of the good file fails on it)."""
    good = tmp_path / "good.zip"
    with zipfile.ZipFile(good, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("a.txt", random.Random(1).randbytes(20000))
    for kind in ARCHIVE:
        p = tmp_path / f"{kind}.zip"
        shutil.copyfile(good, p)
        damage(p, kind)
        if kind == "folder":
            assert p.is_dir()
        elif kind == "fifo":
            assert p.exists() and not p.is_file()
        else:
            with pytest.raises(Exception):
                with zipfile.ZipFile(p) as z:
                    assert z.testzip() is None
                    z.read("a.txt")
    assert sys.platform.startswith("linux")            # FIFOs and /proc: these tests are Linux's
