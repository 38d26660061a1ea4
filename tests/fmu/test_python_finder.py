"""Which Python the FMU loader starts in a C host (fmus_src/loader.c, docs/importing.md "Which
Python an FMU uses"): the build's; else NMS_COSIM_PYTHON; else python3.MINOR / python3 on PATH.

The FMUs are built by a venv of their own whose numpy, pythonfmu, fmpy ... lie inside it (symlinks
to this interpreter's site-packages, so no download), then that venv is moved: the module search
path compiled into the loader is gone. The C host of test_other_hosts.py runs them under an empty
environment. Before: "fmi2Instantiate failed" and nothing else."""
import shutil
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

import fmpy
import pytest

from test_other_hosts import H, PROBES, STEPS, host, printed  # noqa: F401 (host: the compiled C host)

ROOT = Path(__file__).resolve().parents[2]
MODELS = tuple(PROBES)
MM = "%d.%d" % sys.version_info[:2]

pytestmark = pytest.mark.skipif(shutil.which("gcc") is None or sys.platform != "linux",
                                reason="the loader is built on Linux with gcc")


def _venv(path: Path, packages: Path | None):
    subprocess.run([sys._base_executable, "-m", "venv", "--without-pip", str(path)], check=True,
                   capture_output=True)
    if packages is not None:
        site = Path(sysconfig.get_paths(vars={"base": str(path), "platbase": str(path)})["purelib"])
        for entry in packages.iterdir():
            if entry.suffix != ".pth" and not entry.name.startswith("__") and not (site / entry.name).exists():
                (site / entry.name).symlink_to(entry)
    return path


@pytest.fixture(scope="module")
def moved(tmp_path_factory):
    """(root, moved venv, host arguments, outputs of the host before the move)."""
    import numpy
    import pythonfmu
    packages = Path(sysconfig.get_paths()["purelib"])
    if not all(Path(m.__file__).resolve().is_relative_to(packages.resolve()) for m in (numpy, pythonfmu, fmpy)):
        pytest.skip(f"numpy, pythonfmu and fmpy are not all in {packages}")
    root = tmp_path_factory.mktemp("finder")
    venv = _venv(root / "venv", packages)
    proc = subprocess.run([str(venv / "bin" / "python"), "-c", "import sys, build_fmus; build_fmus.build(sys.argv[1])",
                           str(root / "fmus")], env={"PATH": "/usr/bin:/bin:" + str(Path(shutil.which("gcc")).parent),
                                                     "PYTHONPATH": str(ROOT)},
                          cwd=root, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    args = []
    for model in MODELS:
        fmu = root / "fmus" / f"{model}.fmu"
        with zipfile.ZipFile(fmu) as z:
            assert "binaries/linux64/pythonfmu-export.so" in z.namelist(), "built without the loader"
        md = fmpy.read_model_description(str(fmu))
        vr = {v.name: v.valueReference for v in md.modelVariables}
        out, inp, amplitude = PROBES[model]
        args += [fmpy.extract(str(fmu), unzipdir=str(root / "x" / model)), model, md.guid, str(vr[out]),
                 str(vr[inp]), str(amplitude)]
    return root, venv, args


def run(host, args, cwd, mode="plain", **env):
    argv = [str(host), str(STEPS), repr(H), mode, *args]
    return subprocess.run(argv, env={"PATH": "/usr/bin:/bin", **env}, cwd=cwd, capture_output=True, text=True,
                          timeout=300)


@pytest.fixture(scope="module")
def before_and_after(moved, host):
    """The host's outputs with the venv where it was built, then the venv moved away."""
    root, venv, args = moved
    before = run(host, args, root)
    assert before.returncode == 0, before.stderr[-2000:]
    assert "logStatusWarning" not in before.stderr          # the build's Python, as ever, silently
    gone = root / "moved_venv"
    venv.rename(gone)
    return root, venv, gone, args, printed(before.stdout)


def test_moved_venv_without_a_hint_fails_naming_each_place_tried_and_the_fix(before_and_after, host):
    root, venv, gone, args, _ = before_and_after
    empty = root / "empty_bin"
    empty.mkdir(exist_ok=True)
    proc = run(host, args, root, PATH=str(empty))
    assert proc.returncode == 1 and "fmi2Instantiate failed" in proc.stderr
    message = proc.stderr
    assert f"no usable Python {MM} with numpy and pythonfmu for this FMU. Tried: the build's Python {venv} (missing: " in message
    assert str(venv / "lib" / f"python{MM}" / "site-packages") in message
    assert "numpy, pythonfmu not on its module search path" in message
    assert "NMS_COSIM_PYTHON unset" in message
    assert f"python{MM} on PATH ({empty}): not found; python3 on PATH: not found" in message
    assert f"Set NMS_COSIM_PYTHON to a Python {MM} executable" in message


def test_unusable_pythons_are_named_with_what_they_lack(before_and_after, host):
    root, venv, gone, args, _ = before_and_after
    bare, on_path = root / "bare", root / "bare_on_path"    # Pythons of the right version, no numpy
    for path in (bare, on_path):
        if not path.exists():
            _venv(path, None)
    bin_dir = on_path / "bin"
    fake = root / "fake_python"
    fake.write_text("#!/bin/sh\necho nms:version 3.99\n")
    fake.chmod(0o755)
    cases = {str(bare / "bin" / "python"): "(numpy not importable: No module named 'numpy'; "
                                           "pythonfmu not importable: No module named 'pythonfmu')",
             str(fake): f"(Python 3.99, not {MM})",
             str(root / "nowhere" / "python"): "(not found)",
             str(root): f"(no bin/python{MM}, bin/python3 or bin/python in it)"}
    for value, why in cases.items():
        proc = run(host, args[:6], root, PATH=str(bin_dir), NMS_COSIM_PYTHON=value)
        assert proc.returncode == 1, value
        assert f"NMS_COSIM_PYTHON={value}" in proc.stderr and why in proc.stderr, proc.stderr
        assert f"python{MM} on PATH ({bin_dir}): {bin_dir / f'python{MM}'} (numpy not importable" in proc.stderr
        assert f"python3 on PATH: {bin_dir / 'python3'} (the same Python as above)" in proc.stderr


@pytest.mark.parametrize("how", ["executable", "prefix", "this_python", "path"])
def test_moved_venv_runs_again_with_nms_cosim_python_or_on_path(before_and_after, host, how):
    """The same numbers as before the move, in full precision; a warning says which Python runs."""
    root, venv, gone, args, expected = before_and_after
    env = {"executable": {"NMS_COSIM_PYTHON": str(gone / "bin" / "python")},
           "prefix": {"NMS_COSIM_PYTHON": str(gone)},
           "this_python": {"NMS_COSIM_PYTHON": sys.executable},
           "path": {"PATH": f"{gone / 'bin'}:/usr/bin:/bin"}}[how]
    proc = run(host, args, root, **env)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert printed(proc.stdout) == expected
    assert proc.stderr.count("logStatusWarning") == 1       # once: the first FMU starts Python
    assert f"the build's Python {venv} (missing: " in proc.stderr
    assert f"instead, found by {'PATH' if how == 'path' else 'NMS_COSIM_PYTHON'}" in proc.stderr


@pytest.mark.parametrize("mode", ["threads", "state"])
def test_the_python_found_steps_from_worker_threads_and_restores_states(before_and_after, host, mode):
    root, venv, gone, args, expected = before_and_after
    proc = run(host, args, root, mode=mode, NMS_COSIM_PYTHON=str(gone / "bin" / "python"))
    assert proc.returncode == 0, proc.stderr[-3000:]
    values = printed(proc.stdout)
    if mode == "threads":
        assert values == expected
    else:
        assert all(v[0] == v[1] == v[2] == expected[m][0] for m, v in values.items()) and len(values) == 3
