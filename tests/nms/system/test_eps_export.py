"""An EPS scenario as an SSP: the parametric boost curve exports (steering_model with its
Enumeration twin), a boost-curve CSV is refused in one line as a CSV road is."""
import pytest

from cosim.master import UserError
from cosim.nms.scenarios import Scenario
from cosim.nms.system.ssp_export import export

EPS = 'scenario.parameter_set="eps_car"'


def test_a_boost_curve_csv_cannot_travel_in_an_ssp(fmu_dir, tmp_path):
    with pytest.raises(UserError) as err:
        export(Scenario.load("dlc_80", [EPS]), tmp_path / "eps.ssp", fmu_dir)
    assert err.value.field == "steering.boost_curve" and 'steering.boost_curve=""' in err.value.fix


def test_the_parametric_boost_curve_exports(fmu_dir, tmp_path):
    facts = export(Scenario.load("dlc_80", [EPS, 'steering.boost_curve=""']), tmp_path / "eps.ssp", fmu_dir)
    assert facts["enum_twins"] == 2 and (tmp_path / "eps.ssp").is_file()      # road and steering_model
