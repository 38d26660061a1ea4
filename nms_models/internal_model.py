"""The driver's inverse internal models (thesis 5.1.2, Fig. 13, 6.4; interpretation D8).

The brain's model of its own arm, the steering system and the vehicle, linearised:
input = brain command (activation input), output = steering-wheel angle. It is
assembled from the same blocks as the plant (nms.arm_system, steering.steering_system,
vehicle.BicycleVehicle.lateral_matrices) using the driver's own parameter copy.

Exact inverse made proper by a 5th-order Butterworth Bw(s) (`inverse_model`): the
Butterworth gives y_f = Bw theta_d and its derivatives, and a copy of the plant is driven
by the input that makes its output follow y_f exactly. Then u(s)/theta_d(s) = Bw(s)/G(s),
the copy's arm angle and rate are the expected hand position (the moving reference,
5.1.1), and its poles are the zeros of G plus Butterworth poles.

interpretation D8 variants: "full" (arm + steering + vehicle, relative degree 5), "vehicle_only"
(steering + vehicle, relative degree 2: the driver ignores his arm), "second_order"
(K + B s + J s^2 fitted to the full inverse) and "zeroth_order" (its static gain).

With the EPS (steering.py) the plant is nonlinear; the driver's model takes it linearised about the
centre (`eps_about_centre`): the same linear steering system with the boost curve's slope at
zero torque as K_assist and the motor's inertia in the rack mass.
"""
from __future__ import annotations

import numpy as np
from .linalg import balance_scaling

from . import parameters
from .lti import LinearSystem
from .nms import arm_system
from .steering import boost_curve_from_parameters, steering_system
from .vehicle import BicycleVehicle

INTERNAL_MODELS = ("full", "second_order", "zeroth_order", "vehicle_only")
IM_OUTPUTS = ("T_ff", "th_ref", "w_ref", "th_sw_exp", "w_sw_exp", "T_hand_exp")


def eps_about_centre(values: dict) -> dict:
    """The linear steering system the EPS of SteeringSystem parameter values is about the centre,
    as the values of steering.steering_system it changes: K_assist = d boost / d T_tb at T_tb = 0
    (at the boost curve's speed), m_r + J_motor r_swr^2 as the rack mass. Left out: the motor's
    torque lag (milliseconds, beyond the driver's band) and the friction, which has no slope
    about the centre (a presliding spring for the first tenth of a millimetre, a constant force
    beyond): the driver's correction and reflexes meet it as a disturbance."""
    p = {**parameters.values(parameters.STEERING), **values}
    return {"K_assist": boost_curve_from_parameters(values).centre_gain(),
            "m_r": p["m_r"] + p["J_motor"] * p["r_swr"] ** 2}


def steering_vehicle(**plant) -> LinearSystem:
    """Linearised steering + bicycle: hand torque -> [th_sw, w_sw]; states
    [th_sw, w_sw, x, x', vy, r] (relative degree 2)."""
    steer = steering_system(**plant)
    Av, Bv, alpha_row = BicycleVehicle(tyre_model="linear", **plant).lateral_matrices()
    A = np.zeros((6, 6))
    delta_row = steer.C[2]
    A[:4, :4] = steer.A + np.outer(steer.B[:, 1], plant["C_f"] * delta_row)     # tyre force on the rack
    A[:4, 4:] = np.outer(steer.B[:, 1], plant["C_f"] * alpha_row)
    A[4:, :4] = np.outer(Bv, delta_row)
    A[4:, 4:] = Av
    B = np.zeros((6, 1)); B[:4, 0] = steer.B[:, 0]
    C = np.zeros((2, 6)); C[0, 0] = C[1, 1] = 1.0
    return LinearSystem(A, B, C, np.zeros((2, 1)))


def arm_steering_vehicle(J_arm, K_cont, B_cont, f_act, beta_act, **plant) -> LinearSystem:
    """Linearised G: brain command -> [th_sw, w_sw, th_a, w_a, T_hand]; 10 states
    [T_m, T_m', th_a, w_a | th_sw, w_sw, x, x', vy, r] (interpretation D8)."""
    arm = arm_system(J_arm, K_cont, B_cont, f_act, beta_act)        # on the reference: no T_int
    sv = steering_vehicle(**plant)
    n = 10
    Xa = np.zeros((4, n)); Xa[:, :4] = np.eye(4)
    Xs = np.zeros((6, n)); Xs[:, 4:] = np.eye(6)
    Ua_x = np.zeros((5, n)); Ua_x[1:3] = sv.C @ Xs                 # arm inputs [u, th_sw, w_sw, 0, 0]
    Ua_u = np.zeros((5, 1)); Ua_u[0, 0] = 1.0
    T_hand_x = arm.C[0] @ Xa + arm.D[0] @ Ua_x
    A = np.vstack([arm.A @ Xa + arm.B @ Ua_x, sv.A @ Xs + np.outer(sv.B[:, 0], T_hand_x)])
    B = np.vstack([arm.B @ Ua_u, np.zeros((6, 1))])
    C = np.vstack([sv.C @ Xs, Xa[2], Xa[3], T_hand_x])
    return LinearSystem(A, B, C, np.zeros((5, 1)))


def butterworth_denominator(f_cut: float, order: int = 5) -> np.ndarray:
    """Monic coefficients [1, p_{n-1}, ..., p_0] of the analog Butterworth, p_0 = w_c^n.

    Poles w_c exp(j pi (2k + n - 1) / (2n)), k = 1..n (left half plane)."""
    wc = 2.0 * np.pi * f_cut
    k = np.arange(1, order + 1)
    poles = wc * np.exp(1j * np.pi * (2 * k + order - 1) / (2 * order))
    return np.real(np.poly(poles))


def _balanced(A, B, C, D) -> LinearSystem:
    """Rescale the states by powers of two (an exact similarity transform): the inverse models'
    rows reach ~1e11; balancing brings the condition number to ~1e3 before discretisation."""
    scale = balance_scaling(A)
    return LinearSystem(A * (1.0 / scale)[:, None] * scale[None, :], B / scale[:, None],
                        C * scale[None, :], D)


def _butterworth_states(f_cut: float):
    """Controllable canonical 5th-order Butterworth with input theta_d and states
    [y_f, y_f', y_f'', y_f''', y_f'''']: y_f^(5) = w_c^5 theta_d - sum_i p_i y_f^(i)."""
    p = butterworth_denominator(f_cut)                 # [1, p4, p3, p2, p1, p0]
    A = np.zeros((5, 5)); A[:4, 1:] = np.eye(4)
    A[4] = -p[:0:-1]
    B = np.zeros((5, 1)); B[4, 0] = p[5]
    return A, B, p


def inverse_model(G: LinearSystem, f_cut: float, rows: dict) -> LinearSystem:
    """Exact inverse of G (input u, output row 0 of G.C), made proper by Bw(s):
    theta_d -> IM_OUTPUTS. With r the relative degree (<= 5) and x the plant copy,

        u = (y_f^(r) - C A^r x - sum_{i<r} q_i (C A^i x - y_f^(i))) / (C A^(r-1) B)

    (q: an r-th order Butterworth at the same cutoff, for output errors of a copy that starts
    off the filtered path). rows maps th_ref, w_ref, th_sw, w_sw, T_hand to rows of G.C; a
    missing T_hand means the command itself is the hand torque.
    """
    A, Bu, c = G.A, G.B[:, 0], G.C[0]
    CA = [c]
    for _ in range(5):
        CA.append(CA[-1] @ A)
    markov = [float(row @ Bu) for row in CA[:5]]
    scale = max(abs(m) for m in markov)
    r = next((i + 1 for i, m in enumerate(markov) if abs(m) > 1e-9 * scale), None)
    if r is None:
        raise ValueError("internal model: the plant's relative degree must be at most 5")
    q = butterworth_denominator(f_cut, r)
    Ab, Bb, p = _butterworth_states(f_cut)
    nb, n = 5, A.shape[0]
    gain = 1.0 / markov[r - 1]
    K_x = -(CA[r] + sum(q[r - i] * CA[i] for i in range(r))) * gain     # u = K_x x + K_z z + g theta_d
    K_z = np.zeros(nb)
    K_z[:r] = q[r:0:-1] * gain
    g = 0.0
    if r < 5:
        K_z[r] += gain
    else:
        K_z += Ab[4] * gain
        g = p[5] * gain
    AA = np.zeros((nb + n, nb + n)); BB = np.zeros((nb + n, 1))
    AA[:nb, :nb], BB[:nb] = Ab, Bb
    AA[nb:, nb:] = A + np.outer(Bu, K_x)
    AA[nb:, :nb] = np.outer(Bu, K_z)
    BB[nb:, 0] = Bu * g
    u_row = np.concatenate([K_z, K_x])

    def row(key):
        return np.concatenate([np.zeros(nb), G.C[rows[key]]]) if key in rows else u_row
    C_out = np.vstack([u_row, row("th_ref"), row("w_ref"), row("th_sw"), row("w_sw"), row("T_hand")])
    D_out = np.zeros((6, 1)); D_out[0, 0] = g
    return _balanced(AA, BB, C_out, D_out)


def full_inverse_model(G: LinearSystem, f_cut: float) -> LinearSystem:
    """"full": the exact inverse of arm + steering + vehicle (relative degree 5)."""
    return inverse_model(G, f_cut, {"th_sw": 0, "w_sw": 1, "th_ref": 2, "w_ref": 3, "T_hand": 4})


def vehicle_only_inverse_model(f_cut: float, **plant) -> LinearSystem:
    """"vehicle_only": inverse of steering + vehicle, the driver's own arm ignored: the hand
    torque the wheel needs is commanded to the muscles; the reference is the expected wheel."""
    return inverse_model(steering_vehicle(**plant), f_cut, {"th_sw": 0, "w_sw": 1, "th_ref": 0, "w_ref": 1})


def fit_second_order(full: LinearSystem, f_lo: float = 0.01, f_hi: float = 2.0, B_min: float = 1e-3):
    """"second_order": K + B s + J s^2 fitted to the full inverse H (thesis Fig. 27: a Bode
    plot). K is the static gain H(0); B and J minimise the squared log-magnitude error on 60
    log-spaced points from f_lo to f_hi Hz (the manoeuvre band), with B >= B_min. A fit of
    real and imaginary parts cannot work: at low frequency H behaves as a negative damping of
    about -0.22 Nm s/rad (its zeros are the unstable pair of interpretation H2), which a mass-spring-
    damper cannot have. Returns (K, B, J); Table 2 values give (0.93, 0.21, 0.40)."""
    from scipy.optimize import least_squares
    w = 2 * np.pi * np.logspace(np.log10(f_lo), np.log10(f_hi), 60)
    H = np.abs(full.frequency_response(w)[0, 0])
    K = float(full.frequency_response([0.0])[0, 0, 0].real)

    def residual(x):
        return np.log(np.abs(K + 1j * x[0] * w - x[1] * w ** 2)) - np.log(H)
    B, J = least_squares(residual, [0.5, 0.3], bounds=([B_min, 0.0], [np.inf, np.inf])).x
    return K, float(B), float(J)


def polynomial_inverse_model(K: float, B: float, J: float, f_cut: float) -> LinearSystem:
    """T_ff = (K + B s + J s^2) Bw(s) theta_d; the reference is the filtered desired angle."""
    Ab, Bb, _ = _butterworth_states(f_cut)
    u = np.array([K, B, J, 0.0, 0.0])
    y, yd = np.eye(5)[0], np.eye(5)[1]
    return _balanced(Ab, Bb, np.vstack([u, y, yd, y, yd, u]), np.zeros((6, 1)))


def make_internal_model(kind: str, G: LinearSystem, f_cut: float, plant: dict) -> LinearSystem:
    """One of interpretation D8's internal models, from the linearised plant G and its parameters."""
    if kind not in INTERNAL_MODELS:
        raise ValueError(f"internal_model must be one of {', '.join(INTERNAL_MODELS)}; got {kind!r}")
    if kind == "vehicle_only":
        return vehicle_only_inverse_model(f_cut, **plant)
    full = full_inverse_model(G, f_cut)
    if kind == "full":
        return full
    K, B, J = fit_second_order(full)
    if kind == "zeroth_order":
        B = J = 0.0
    return polynomial_inverse_model(K, B, J, f_cut)
