"""Output folders written as a whole (runner/outputs.py): the lock, the staging folder, the
commit that replaces an earlier run's files and folders and removes its stale ones, and
strict JSON."""
import json
import os

import pytest

from cosim.master import UserError
from cosim.runner.outputs import LOCK, MANIFEST, OutputFolder, dumps, usable_folder, write_json


def write(folder, name, text):
    path = folder.staged(name)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)


def test_nothing_changes_until_commit_and_nothing_stays_behind(tmp_path):
    (tmp_path / "results.csv").write_text("old")
    with OutputFolder(tmp_path, owned=("results.csv",)) as folder:
        write(folder, "results.csv", "new")
        assert (tmp_path / "results.csv").read_text() == "old"
    assert (tmp_path / "results.csv").read_text() == "old"                 # no commit: untouched
    assert sorted(p.name for p in tmp_path.iterdir()) == ["results.csv"]   # no lock, no staging


def test_commit_replaces_files_and_folders_and_removes_the_stale_ones_only(tmp_path):
    with OutputFolder(tmp_path) as folder:
        write(folder, "a.png", "1")
        write(folder, "b.png", "1")
        write(folder, "runs/x/results.csv", "1")
        folder.commit()
    (tmp_path / "mine.txt").write_text("the user's")
    with OutputFolder(tmp_path) as folder:
        write(folder, "a.png", "2")
        write(folder, "runs/y/results.csv", "2")
        folder.commit()
    assert sorted(p.name for p in tmp_path.iterdir()) == [MANIFEST, "a.png", "mine.txt", "runs"]
    assert (tmp_path / "a.png").read_text() == "2"
    assert sorted(p.name for p in (tmp_path / "runs").iterdir()) == ["y"]     # the folder replaced whole
    assert json.loads((tmp_path / MANIFEST).read_text()) == {"files": ["a.png", "runs"]}


def test_without_a_manifest_only_the_owned_names_count_as_earlier_output(tmp_path):
    for name in ("path.png", "holiday.png", "summary.json"):
        (tmp_path / name).write_text("old")
    with OutputFolder(tmp_path, owned=("path.png", "summary.json")) as folder:
        write(folder, "summary.json", "new")
        folder.commit()
    assert sorted(p.name for p in tmp_path.iterdir()) == [MANIFEST, "holiday.png", "summary.json"]


def test_a_folder_cosim_did_not_write_is_not_replaced(tmp_path):
    (tmp_path / "runs").mkdir()
    (tmp_path / "runs" / "precious.txt").write_text("mine")
    with OutputFolder(tmp_path) as folder:
        write(folder, "runs/x.csv", "1")
        with pytest.raises(UserError, match="is a folder cosim did not write"):
            folder.commit()
    assert (tmp_path / "runs" / "precious.txt").read_text() == "mine"


def test_a_second_writer_is_refused_while_the_first_holds_the_folder(tmp_path):
    with OutputFolder(tmp_path, "--out"):
        assert (tmp_path / LOCK).read_text() == str(os.getpid())
        with pytest.raises(UserError, match="another cosim command is writing into this folder"):
            OutputFolder(tmp_path, "--out").__enter__()
    with OutputFolder(tmp_path, "--out"):                                  # released: free again
        pass


def test_a_staging_folder_left_by_a_killed_command_is_removed_by_the_next(tmp_path):
    (tmp_path / ".staging-999999").mkdir()
    (tmp_path / ".staging-999999" / "results.csv").write_text("half")
    with OutputFolder(tmp_path):
        assert [p.name for p in tmp_path.glob(".staging-*")] == [f".staging-{os.getpid()}"]


@pytest.mark.parametrize("make, fragment", [
    (lambda p: p.write_text("x"), "is a file, not a folder"),
    (lambda p: None, None),
])
def test_usable_folder(tmp_path, make, fragment):
    target = tmp_path / "f"
    make(target)
    if fragment:
        with pytest.raises(UserError, match=fragment):
            usable_folder(target / "sub", "--out")
    else:
        assert usable_folder(target / "sub", "--out").is_dir()


def test_json_is_strict_everywhere(tmp_path):
    obj = {"a": float("nan"), "b": [1.0, float("inf")], "c": {"d": -float("inf")}, "e": 2.5}
    assert json.loads(dumps(obj)) == {"a": None, "b": [1.0, None], "c": {"d": None}, "e": 2.5}
    write_json(tmp_path / "s.json", obj)
    assert "NaN" not in (tmp_path / "s.json").read_text() and not list(tmp_path.glob(".*.tmp"))
