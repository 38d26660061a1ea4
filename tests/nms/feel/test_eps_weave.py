"""The EPS car's weave (docs/steering_feel.md) lands inside the published ranges without a
viscous rack. (Its friction's rate independence: the closed-form Dahl loops at two frequencies
in tests/nms_models/test_steering_eps.py; the 0.1 Hz weave_100_slow, 45 s, is in docs/steering_feel.md.)"""
import pytest

from cosim.nms.feel.analyses import PUBLISHED_RANGES

pytestmark = pytest.mark.slow


def test_eps_car_weave_is_inside_the_published_ranges(run_scenario):
    summary, _, _ = run_scenario("weave_100", sets=('scenario.parameter_set="eps_car"',), output_interval=0.01)
    m = summary["metrics"]
    for metric in ("torque_gradient_at_0g_Nm_per_g", "torque_at_0g_Nm", "steering_sensitivity_g_per_100deg"):
        lo, hi, _, _ = PUBLISHED_RANGES[metric]
        assert lo <= m[metric] <= hi, metric                  # measured 14.2, 1.41, 1.32
