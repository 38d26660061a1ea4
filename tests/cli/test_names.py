"""Scenario names in other languages: a name is the folder results/NAME, so letters of any
script are fine (cosim/nms/scenarios/values.py name_problem); refused is only what cannot be a
folder name or would hide or mislead (the bad-input corpus has those cases)."""
from __future__ import annotations

import json
from pathlib import Path

import pytest

from cosim import cli
from cosim.nms.scenarios import Scenario, listing
from cosim.nms.scenarios.values import MAX_NAME_BYTES, name_problem

HEAD = """[scenario]
name = "{name}"
description = "a lane change named in another language"
thesis = "6.1"
duration = 0.2
road = "straight"
"""
GOOD = ["Spurwechsel_ü", "Doppelspurwechsel 80 km-h", "車線変更", "перестроение", "تغيير_المسار", "Ελιγμός",
        "lane change (80)", "a+b.c", "ü" * (MAX_NAME_BYTES // 2)]
BAD = {"": "is empty", ".": "starts with '.'", "..": "starts with '.'", ".hidden": "starts with '.'",
       "-rf": "starts with '-'", "a/b": "path separator", "a\\b": "path separator", "a\x00b": "U+0000",
       "a\tb": "U+0009", "a\nb": "U+000A", "abc\u202etxt": "U+202E", " lead": "white space",
       "trail ": "white space", "x" * (MAX_NAME_BYTES + 1): "bytes", "ü" * (MAX_NAME_BYTES // 2 + 1): "bytes"}


@pytest.mark.parametrize("name", GOOD)
def test_a_name_of_any_script_is_a_plain_name(name, tmp_path):
    assert name_problem(name) is None
    path = tmp_path / "named.toml"
    path.write_text(HEAD.format(name=name), encoding="utf-8")
    assert Scenario.load(str(path)).name == name


@pytest.mark.parametrize("name", list(BAD), ids=[repr(n)[:20] for n in BAD])
def test_what_cannot_be_a_folder_name_is_refused_saying_why(name):
    assert BAD[name] in name_problem(name)


def test_a_scenario_named_in_german_is_listed_and_runs_into_results_name(fmu_dir, tmp_path, monkeypatch, capsys):
    name = "Spurwechsel_ü"
    folder = tmp_path / "scenarios"
    folder.mkdir()
    (folder / f"{name}.toml").write_text(HEAD.format(name=name), encoding="utf-8")
    monkeypatch.setattr(listing, "SCENARIO_DIR", folder)
    assert cli.main(["list"]) == 0
    listed = capsys.readouterr().out
    assert listed.split()[0] == name, listed
    monkeypatch.chdir(tmp_path)
    assert cli.main(["run", name, "--fmus", str(fmu_dir), "--no-plots"]) == 0
    printed = json.loads(capsys.readouterr().out)
    out = tmp_path / "results" / name
    assert printed["scenario"] == name and printed["out"] == str(Path("results") / name)
    assert (out / "results.csv").is_file()
    summary = json.loads((out / "summary.json").read_text(encoding="utf-8"))
    assert summary["scenario"] == name and summary["status"] == "ok"
