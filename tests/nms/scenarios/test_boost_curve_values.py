"""The EPS's boost curve in a scenario: eps_car's shipped file, bad files and a vehicle speed the
curve does not cover refused in one line naming the file, the field and the fix."""
import pytest

from cosim.master import UserError
from cosim.nms.scenarios import Scenario
from cosim.resources import SCENARIOS

EPS = 'scenario.parameter_set="eps_car"'


def test_eps_car_reads_its_shipped_boost_curve():
    sc = Scenario.load("weave_100", [EPS])
    steering = sc.parameters.values["steering"]
    assert steering["steering_model"] == "eps"
    assert steering["boost_curve"] == str(SCENARIOS / "eps_car_boost.csv")


def test_a_bad_boost_curve_is_refused_naming_file_cell_and_fix(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "curve.csv").write_text("torsion_bar_torque_Nm,0,100\n0,0,0\n1,2,inf\n")
    with pytest.raises(UserError) as err:
        Scenario.load("weave_100", [EPS, 'steering.boost_curve="curve.csv"'])
    text = str(err.value)
    assert text.startswith("--set: steering.boost_curve: boost-curve file ") and "curve.csv, line 3, column 3" in text
    assert "\n" not in text and "fix:" in text


def test_a_missing_boost_curve_is_refused(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(UserError, match="steering.boost_curve: boost-curve file not found"):
        Scenario.load("weave_100", [EPS, 'steering.boost_curve="none.csv"'])


def test_a_speed_beyond_the_curve_is_refused():
    with pytest.raises(UserError, match=r"covers 0-180 km/h, not the vehicle's 216 km/h \(fix: add a speed column"):
        Scenario.load("weave_100", [EPS, "vehicle.vx=60.0"])


def test_the_parametric_curve_needs_no_file():
    sc = Scenario.load("weave_100", [EPS, 'steering.boost_curve=""'])
    assert sc.parameters.values["steering"]["boost_curve"] == ""
