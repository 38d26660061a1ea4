"""What the wheel ships (pyproject.toml) and where the shipped files and the default folders are
(cosim/resources.py); the wheel itself is built and run in tests/packaging/test_wheel.py."""
import tomllib
from pathlib import Path

import pytest

from cosim import resources

ROOT = Path(__file__).resolve().parents[2]
SETUPTOOLS = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]


def test_every_code_package_is_listed_for_the_wheel():
    found = {".".join(p.parent.relative_to(ROOT).parts) for pkg in ("cosim", "nms_models")
             for p in (ROOT / pkg).rglob("__init__.py")}
    assert found <= set(SETUPTOOLS["packages"])
    assert "build_fmus" in SETUPTOOLS["py-modules"]


def test_every_data_folder_ships_whole_as_a_data_subpackage():
    mapping = SETUPTOOLS["package-dir"]
    for folder in resources.DATA_FOLDERS:
        package = f"cosim._data.{folder}"
        assert mapping[package] == folder and (ROOT / folder).is_dir()
        assert package in SETUPTOOLS["packages"] and SETUPTOOLS["package-data"][package] == ["*"]
    assert SETUPTOOLS["package-data"]["cosim.studies.data"] == ["*"]
    assert set(mapping) == {f"cosim._data.{f}" for f in resources.DATA_FOLDERS}


def test_in_the_clone_every_lookup_is_the_clone():
    assert resources.SOURCE_CHECKOUT and resources.ROOT == ROOT
    assert (resources.SCENARIOS, resources.SWEEPS, resources.OPTIMIZATIONS, resources.FMUS_SRC) == \
        (ROOT / "scenarios", ROOT / "sweeps", ROOT / "optimizations", ROOT / "fmus_src")
    assert resources.NMS_MODELS == ROOT / "nms_models"
    import build_fmus
    from cosim.nms.scenarios import listing as scenario
    from cosim.studies import runs
    assert (build_fmus.CORE, build_fmus.SRC) == (ROOT / "nms_models", ROOT / "fmus_src")
    assert scenario.SCENARIO_DIR == ROOT / "scenarios" and runs.CODE[-1] == ROOT / "nms_models"


def test_default_folders_clone_then_environment(monkeypatch):
    monkeypatch.delenv(resources.FMU_DIR_ENV, raising=False)
    monkeypatch.delenv(resources.CACHE_DIR_ENV, raising=False)
    assert resources.default_fmu_dir() == ROOT / "build" / "fmus"
    assert resources.default_cache_dir() == ROOT / ".cache" / "runs"
    monkeypatch.setenv(resources.FMU_DIR_ENV, "/somewhere/fmus")
    monkeypatch.setenv(resources.CACHE_DIR_ENV, "/somewhere/runs")
    assert resources.default_fmu_dir() == Path("/somewhere/fmus")
    assert resources.default_cache_dir() == Path("/somewhere/runs")


def test_default_folders_of_an_installed_wheel_are_per_user(monkeypatch, tmp_path):
    monkeypatch.setattr(resources, "SOURCE_CHECKOUT", False)
    for name in (resources.FMU_DIR_ENV, resources.CACHE_DIR_ENV, "XDG_DATA_HOME", "XDG_CACHE_HOME"):
        monkeypatch.delenv(name, raising=False)
    monkeypatch.setenv("HOME", str(tmp_path))
    assert resources.default_fmu_dir() == tmp_path / ".local" / "share" / "nms-cosim" / "fmus"
    assert resources.default_cache_dir() == tmp_path / ".cache" / "nms-cosim" / "runs"
    monkeypatch.setenv("XDG_DATA_HOME", str(tmp_path / "data"))
    monkeypatch.setenv("XDG_CACHE_HOME", "relative/is/ignored")           # as the XDG spec says
    assert resources.default_fmu_dir() == tmp_path / "data" / "nms-cosim" / "fmus"
    assert resources.default_cache_dir() == tmp_path / ".cache" / "nms-cosim" / "runs"
    monkeypatch.setenv(resources.FMU_DIR_ENV, str(tmp_path / "mine"))
    assert resources.default_fmu_dir() == tmp_path / "mine"
    assert resources.data_dir("scenarios") == resources.PACKAGE / "_data" / "scenarios"


def test_shipped_files_are_found_by_name_or_folder_path_from_any_folder(monkeypatch, tmp_path):
    monkeypatch.chdir(tmp_path)
    assert resources.find("table6", "sweeps") == ROOT / "sweeps" / "table6.toml"
    assert resources.find("sweeps/table6.toml", "sweeps") == ROOT / "sweeps" / "table6.toml"
    assert resources.find("optimizations/driver.toml", "optimizations") == ROOT / "optimizations" / "driver.toml"
    assert resources.find("scenarios/dlc_80.toml", "scenarios") == ROOT / "scenarios" / "dlc_80.toml"
    assert resources.find("mine.toml", "scenarios") == Path("mine.toml")           # a user file, as given
    assert resources.find("sweeps/other.toml", "sweeps") == Path("sweeps/other.toml")
    (tmp_path / "sweeps").mkdir()
    (tmp_path / "sweeps" / "table6.toml").write_text("")
    assert resources.find("sweeps/table6.toml", "sweeps") == Path("sweeps/table6.toml")   # the user's own first
    (tmp_path / "dlc_80").mkdir()                                # an output folder of the same name
    assert resources.find("dlc_80", "scenarios") == ROOT / "scenarios" / "dlc_80.toml"
    with pytest.raises(ValueError):
        resources.data_dir("results")


def test_missing_fmus_in_the_default_folder_name_it_and_the_build(monkeypatch, tmp_path):
    from cosim.master import UserError
    from cosim.nms.system import build
    monkeypatch.setattr(build, "DEFAULT_FMU_DIR", tmp_path)
    with pytest.raises(UserError) as err:
        build.check_built(tmp_path)
    text = str(err.value)
    assert str(tmp_path) in text and "default FMU folder" in text and resources.FMU_DIR_ENV in text
    assert "fix: run 'cosim build'" in text and "--out" not in text
    with pytest.raises(UserError, match=r"cosim build --out .*elsewhere"):
        build.check_built(tmp_path / "elsewhere")
