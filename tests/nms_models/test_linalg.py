"""nms_models.linalg (numpy-only expm and balancing) against scipy's, and the FMU runtime without scipy."""
import subprocess
import sys

import numpy as np
import pytest
import scipy.linalg as sl

from nms_models import linalg
from nms_models.driver import driver_from_parameters


def ramp_hold_matrix(system, h):
    n, m = system.B.shape
    M = np.zeros((n + 2 * m, n + 2 * m))
    M[:n, :n], M[:n, n:n + m], M[n:n + m, n + m:] = system.A, system.B, np.eye(m)
    return M * h


@pytest.mark.parametrize("options", [{}, {"visual_delay": "smith"}, {"internal_model": "second_order"}])
@pytest.mark.parametrize("h", [1e-3, 4e-3, 0.2])
def test_expm_of_the_driver_step_matrices_equals_scipy(options, h):
    """The inverse internal model's step matrix has a 1-norm of about 1e9 (h = 1 ms): without
    balancing, scaling and squaring loses every digit here."""
    d = driver_from_parameters(options)
    for system in filter(None, (d.desired_path, d.arm, d.perception)):
        M = ramp_hold_matrix(system, h)
        E = sl.expm(M)
        assert np.max(np.abs(linalg.expm(M) - E)) <= 1e-13 * np.max(np.abs(E))


def test_expm_closed_forms():
    w, t = 3.0, 0.7
    rotation = linalg.expm(np.array([[0.0, w], [-w, 0.0]]) * t)
    assert np.allclose(rotation, [[np.cos(w * t), np.sin(w * t)], [-np.sin(w * t), np.cos(w * t)]], rtol=0, atol=1e-15)
    jordan = linalg.expm(np.array([[-2.0, 1.0], [0.0, -2.0]]))
    assert np.allclose(jordan, np.exp(-2.0) * np.array([[1.0, 1.0], [0.0, 1.0]]), rtol=1e-15, atol=0)
    assert linalg.expm(np.zeros((3, 3))).tolist() == np.eye(3).tolist()


def test_expm_random_matrices_equal_scipy():
    rng = np.random.default_rng(0)
    for n in (1, 3, 8, 15):
        for scale in (1e-4, 0.3, 3.0, 40.0):
            A = rng.standard_normal((n, n)) * scale
            E = sl.expm(A)
            assert np.max(np.abs(linalg.expm(A) - E)) <= 1e-12 * np.max(np.abs(E))


def test_balance_scaling_is_lapack_gebal_as_in_scipy():
    rng = np.random.default_rng(1)
    for _ in range(20):
        A = rng.standard_normal((10, 10)) * np.logspace(-6, 7, 10)[:, None]
        expected = sl.matrix_balance(A, permute=False, separate=True)[1][0]
        assert linalg.balance_scaling(A).tolist() == expected.tolist()


def test_fmu_runtime_imports_no_scipy():
    """The FMUs' models need numpy only: scipy.linalg would be most of an FMU's first instantiate."""
    code = ("import sys; from nms_models.driver import driver_from_parameters, DriverStepper; "
            "from nms_models.steering import steering_from_parameters, SteeringStepper; "
            "from nms_models.vehicle import BicycleVehicle, VehicleStepper; from nms_models import parameters; "
            "DriverStepper(driver_from_parameters({}), 1e-3); SteeringStepper(steering_from_parameters(parameters.values(parameters.STEERING)), 1e-3); "
            "VehicleStepper(BicycleVehicle.from_parameters({'tyre_model': 'pacejka'}), 1e-3); "
            "print(sorted(m for m in sys.modules if m.split('.')[0] == 'scipy'))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"
