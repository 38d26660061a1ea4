"""The EPS (nms_models/steering.py) against closed forms: torsion-bar deflection, the boost curve's
interpolation, the Dahl friction's breakaway, hysteresis width and energy per cycle, and the
EPS reduced to the linear assist."""
import math

import numpy as np
import pytest

from cosim.resources import SCENARIOS
from nms_models import parameters
from nms_models.steering import BoostCurve, BoostCurveError, EpsSteering, EpsStepper, read_boost_table
from nms_models.internal_model import eps_about_centre
from nms_models.parameter_sets import PARAMETER_SETS
from nms_models.steering import SteeringStepper, steering_from_parameters

SHIPPED = SCENARIOS / "eps_car_boost.csv"
FRICTIONLESS = {"T_fric_column": 0.0, "F_fric_rack": 0.0}


def run(model, h, n, inputs):
    """Outputs of n EPS macro steps of h; inputs(t) -> (T_hand, Fy_front, F_rack_dist)."""
    stepper = EpsStepper(model, h)
    out = [stepper.step(*inputs(k * h)) for k in range(n)]
    return stepper, np.array(out)


def test_torsion_bar_deflects_by_the_static_torque_over_its_stiffness():
    """Wheel held by T on a rack held by the force of T plus its assist: at rest th - r x = T / k_s
    and the motor gives boost(T)."""
    values = {"boost_curve": str(SHIPPED), "v_boost": 100 / 3.6, "k_s": 115.0, "b_r": 5000.0, **FRICTIONLESS}
    model = EpsSteering(values)
    T = 2.5
    F = model.r * (T + model.boost(T))
    stepper, _ = run(model, 1e-3, 20000, lambda t: (T, 0.0, F))
    th, w, x, v, T_a = stepper.x[:5]
    assert th - model.r * x == pytest.approx(T / 115.0, rel=1e-6)
    assert T_a == pytest.approx(2.85, rel=1e-6)               # the CSV's cell at 2.5 Nm, 100 km/h
    assert abs(w) < 1e-9 and abs(v) < 1e-9


def test_boost_curve_interpolates_linearly_in_torque_and_speed_and_is_odd():
    table = read_boost_table(SHIPPED)
    curve = table.at_speed(90 / 3.6)                           # halfway between 80 and 100 km/h
    # cells at 1.5 / 2 Nm: 1.5 / 2.4 (80 km/h) and 1.2 / 1.6 (100 km/h)
    at_80, at_100 = 1.5 + 0.5 * (2.4 - 1.5), 1.2 + 0.5 * (1.6 - 1.2)
    assert curve(1.75) == pytest.approx(0.5 * (at_80 + at_100), rel=1e-12)
    assert curve(-1.75) == -curve(1.75)
    assert curve(50.0) == curve(10.0)                           # the motor's limit holds beyond the table
    assert table.at_speed(100 / 3.6).centre_gain() == pytest.approx(0.8)
    with pytest.raises(ValueError, match="covers 0-180 km/h"):
        table.at_speed(200 / 3.6)
    knee = BoostCurve.parametric(0.8, 2.0, 3.0)
    assert knee(1.0) == pytest.approx(0.8) and knee(3.0) == pytest.approx(1.6 + 3.0)


@pytest.mark.parametrize("text, where", [
    ("torque,0,100\n0,0,0\n1,1,1\n", "line 1, column 1"),
    ("torsion_bar_torque_Nm,0,100 m/s\n0,0,0\n1,1,1\n", "line 1, column 3"),
    ("torsion_bar_torque_Nm,100,50\n0,0,0\n1,1,1\n", "line 1, column 3"),
    ("torsion_bar_torque_Nm,0,100\n0,0,0\n2,1,1\n1,2,2\n", "line 4, column 1"),
    ("torsion_bar_torque_Nm,0,100\n0,0,0\n1,nan,1\n", "line 3, column 2"),
    ("torsion_bar_torque_Nm,0,100\n0,0,0\n1,2,1\n2,1,1\n", "line 4, column 2"),
    ("torsion_bar_torque_Nm,0,100\n0,1,0\n1,2,1\n", "line 2"),
])
def test_bad_boost_curves_are_refused_naming_the_cell(tmp_path, text, where):
    path = tmp_path / "curve.csv"
    path.write_text(text)
    with pytest.raises(BoostCurveError) as err:
        read_boost_table(path)
    assert err.value.where == where and err.value.fix


def column_friction_only(T_fric=0.2, a_presl=0.0035):
    """The wheel on its column friction alone (torsion bar, dampings and rack out)."""
    return EpsSteering({"k_s": 0.0, "b_s": 0.0, "b_sw": 0.0, "K_assist": 0.0, "T_fric_column": T_fric,
                        "a_presl_column": a_presl, "F_fric_rack": 0.0})


def test_breakaway_torque_is_the_coulomb_level_with_the_dahl_presliding_before_it():
    """A slow torque ramp: below T_fric the wheel creeps quasi-statically to -a ln(1 - T / T_fric)
    (Dahl's presliding); beyond it the wheel slides against the Coulomb level T_fric alone,
    J_s w' = T - T_fric."""
    T_fric, a, J_s = 0.2, 0.0035, parameters.STEERING["J_s"].value
    ramp, h = 0.02, 1e-3                                        # Nm/s: 10 s to the breakaway
    stepper = EpsStepper(column_friction_only(T_fric, a), h)
    states = {}
    for k in range(12001):
        stepper.step(ramp * k * h, 0.0, 0.0)
        states[k + 1] = list(stepper.x)
    for fraction in (0.5, 0.9):                 # (nearer T_fric the softening spring lags the ramp)
        k = round(fraction * T_fric / ramp / h)
        assert states[k][0] == pytest.approx(-a * math.log(1 - fraction), rel=0.02)
    # from T = 1.1 to 1.2 T_fric (1 s) the wheel speeds up by the mean excess 0.03 Nm over J_s
    assert states[12000][1] - states[11000][1] == pytest.approx(0.03 * 1.0 / J_s, rel=0.01)
    assert states[12000][5] == pytest.approx(T_fric, rel=1e-6)   # the friction saturated at the Coulomb level


def friction_loop(model, X, frequency, cycles=3, n_per_cycle=4000):
    """The column friction torque along a prescribed wheel angle X sin(2 pi f t), from the
    model's own derivative of its Dahl state (RK4): (angle, torque) of the last cycle."""
    w0 = 2 * math.pi * frequency
    dt = 1.0 / frequency / n_per_cycle

    def rate(state_T, t):
        w = X * w0 * math.cos(w0 * t)
        return model.derivatives([0.0, w, 0.0, 0.0, 0.0, state_T, 0.0], 0.0, 0.0, 0.0)[5]
    T, rows = 0.0, []
    for k in range(cycles * n_per_cycle):
        t = k * dt
        k1 = rate(T, t); k2 = rate(T + 0.5 * dt * k1, t + 0.5 * dt)
        k3 = rate(T + 0.5 * dt * k2, t + 0.5 * dt); k4 = rate(T + dt * k3, t + dt)
        T += dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        if k >= (cycles - 1) * n_per_cycle:
            rows.append((X * math.sin(w0 * (t + dt)), T))
    return np.array(rows)


@pytest.mark.parametrize("frequency", [0.2, 0.1])
def test_friction_hysteresis_width_and_energy_per_cycle_are_the_dahl_closed_forms_at_any_rate(frequency):
    """Dahl loop of amplitude X: at the turning points +-T0 = +-T_fric tanh(X / a); at zero angle
    T_fric - (T_fric + T0) exp(-X / a) on the rising branch; the loop's area, the energy per
    cycle, 4 T_fric (X - a tanh(X / a)). None depends on the frequency."""
    T_fric, a, X = 0.2, 0.0035, 0.01
    loop = friction_loop(column_friction_only(T_fric, a), X, frequency)
    angle, torque = loop[:, 0], loop[:, 1]
    T0 = T_fric * math.tanh(X / a)
    assert torque.max() == pytest.approx(T0, rel=1e-4)
    rising = np.gradient(angle) > 0
    at_zero = np.interp(0.0, angle[rising][np.argsort(angle[rising])], torque[rising][np.argsort(angle[rising])])
    assert at_zero == pytest.approx(T_fric - (T_fric + T0) * math.exp(-X / a), rel=1e-3)
    energy = abs(np.sum(0.5 * (torque[1:] + torque[:-1]) * np.diff(angle)))
    assert energy == pytest.approx(4 * T_fric * (X - a * math.tanh(X / a)), rel=1e-3)


def test_eps_without_friction_lag_or_motor_is_the_linear_assist():
    """A straight boost curve K T_tb, no motor inertia, a lag of 0.1 ms and no friction: the
    EPS steps as the thesis' linear steering system with K_assist = K, and its linearisation
    about the centre is that system."""
    K = 0.7
    values = {"K_assist": K, "T_boost_knee": 0.0, "K_boost_high": K, "tau_assist": 1e-4, **FRICTIONLESS}
    eps = EpsSteering(values)
    assert eps_about_centre(values) == {"K_assist": pytest.approx(K), "m_r": parameters.STEERING["m_r"].value}

    def inputs(t):
        return 2.0 * math.sin(2 * math.pi * 0.5 * t), 300.0 * math.sin(2 * math.pi * 0.3 * t), 0.0
    _, y_eps = run(eps, 1e-3, 3000, inputs)
    linear = SteeringStepper(steering_from_parameters({"K_assist": K}), 1e-3)
    y_lin = np.array([linear.step(*inputs(k * 1e-3)) for k in range(3000)])
    scale = np.max(np.abs(y_lin), axis=0)
    assert np.max(np.abs(y_eps[:, :5] - y_lin[:, :5]) / scale[:5]) < 2e-3


def test_motor_inertia_is_rack_mass_in_the_linearisation():
    values = {"boost_curve": str(SHIPPED), "v_boost": 80 / 3.6, "J_motor": 0.05}
    lin = eps_about_centre(values)
    assert lin["K_assist"] == pytest.approx(1.0)              # the curve's on-centre gain at 80 km/h
    assert lin["m_r"] == pytest.approx(50.0 + 0.05 * (6000 * math.pi / 180) ** 2)


def test_fast_steering_stays_stable_and_converged():
    """A 2 Hz, 20 Nm hand torque on the EPS car's free steering (wheel rates near 20 rad/s, the
    column's Dahl state relaxing at 6000 1/s, beyond RK4's limit at a fixed 0.5 ms substep):
    the substeps follow the rates, and 1 ms steps agree with 0.1 ms steps."""
    values = {**{k: v for k, v in PARAMETER_SETS["eps_car"].values["steering"].items()},
              "boost_curve": str(SHIPPED), "v_boost": 80 / 3.6}
    model = EpsSteering(values)

    def inputs(t):
        return 20.0 * math.sin(2 * math.pi * 2.0 * t), 0.0, 0.0
    _, coarse = run(model, 1e-3, 1000, inputs)
    _, fine = run(model, 1e-4, 10000, inputs)
    assert np.max(np.abs(coarse[:, 1])) > 15.0                  # rad/s at the wheel
    assert np.max(np.abs(coarse[:, 0] - fine[9::10, 0])) < 1e-3 * np.max(np.abs(fine[:, 0]))


def linearised(model, x0, u=(0.0, 0.0, 0.0), eps=1e-7):
    """The Jacobian of the model's own derivatives at x0 (central differences)."""
    n = model.n_states
    J = np.zeros((n, n))
    for i in range(n):
        up, down = list(x0), list(x0)
        up[i] += eps
        down[i] -= eps
        J[:, i] = (np.array(model.derivatives(up, *u)) - np.array(model.derivatives(down, *u))) / (2 * eps)
    return J


@pytest.mark.parametrize("tau, gain, stable", [(1e-3, 8.0, True), (5e-3, 3.0, False)])
def test_the_assist_lag_decides_the_torsion_bar_mode_stability(tau, gain, stable):
    """The EPS car's free steering about a boost gain (friction out): with eps_car's 1 ms lag
    even a gain of 8 leaves every mode damped; a 5 ms lag with a gain of 3 makes the torsion-bar
    mode (wheel against pinion and motor, 10-20 Hz) grow, the instability of a slow assist."""
    values = {**{k: v for k, v in PARAMETER_SETS["eps_car"].values["steering"].items() if k != "boost_curve"},
              **FRICTIONLESS, "K_assist": gain, "T_boost_knee": 0.0, "K_boost_high": gain, "tau_assist": tau}
    eigen = np.linalg.eigvals(linearised(EpsSteering(values), [0.0] * 7)[:5, :5])
    fastest = eigen[np.argmax(eigen.real)]
    if stable:
        assert fastest.real < 1e-6
    else:
        assert fastest.real > 1.0 and 10.0 < abs(fastest.imag) / (2 * math.pi) < 25.0
