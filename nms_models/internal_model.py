"""The driver's inverse internal model (thesis 5.1.2, Fig. 13; SPEC D8 "full").

The brain's model of its own arm, the steering system and the vehicle, linearised:
input = brain command (activation input), output = steering-wheel angle. It is
assembled from the same blocks as the plant (nms.arm_system, steering.steering_system,
vehicle.BicycleVehicle.lateral_matrices) using the driver's own parameter copy.

Exact inverse made proper by a 5th-order Butterworth Bw(s): the model copy
x' = A x + B u is driven by the input that makes its output y = C x obey
p(D) y = w_c^5 theta_d, p(s) the Butterworth denominator:

    u = (w_c^5 theta_d - (C A^5 + sum_i p_i C A^i) x) / (C A^4 B)

Since the plant has relative degree 5, u(s)/theta_d(s) = Bw(s) / G(s) exactly, the
copy's arm angle and rate are the expected hand position (the moving reference,
5.1.1), and its poles are the zeros of G plus the Butterworth poles.
"""
from __future__ import annotations

import numpy as np
from scipy.linalg import matrix_balance

from .lti import LinearSystem
from .nms import arm_system
from .steering import steering_system
from .vehicle import BicycleVehicle

# plant state layout
TM, TMD, THA, WA, THS, WS, XR, VR, VY, YR = range(10)
IM_OUTPUTS = ("T_ff", "th_ref", "w_ref", "th_sw_exp", "w_sw_exp", "T_hand_exp")


def arm_steering_vehicle(J_arm, K_cont, B_cont, f_act, beta_act, **plant) -> LinearSystem:
    """Linearised G: brain command -> [th_sw, w_sw, th_a, w_a, T_hand]; 10 states (SPEC D8)."""
    arm = arm_system(J_arm, K_cont, B_cont, f_act, beta_act)        # on the reference: no T_int
    steer = steering_system(**plant)
    Av, Bv, alpha_row = BicycleVehicle(tyre_model="linear", **plant).lateral_matrices()
    n = 10
    A = np.zeros((n, n))
    B = np.zeros((n, 1))
    # arm inputs [u, th_sw, w_sw, 0, 0] as a map from x and u
    Ua_x = np.zeros((5, n)); Ua_x[1, THS] = 1.0; Ua_x[2, WS] = 1.0
    Ua_u = np.zeros((5, 1)); Ua_u[0, 0] = 1.0
    Xa = np.zeros((4, n)); Xa[:, TM:TM + 4] = np.eye(4)
    Xs = np.zeros((4, n)); Xs[:, THS:THS + 4] = np.eye(4)
    Xv = np.zeros((2, n)); Xv[:, VY:VY + 2] = np.eye(2)
    T_hand_x = arm.C[0] @ Xa + arm.D[0] @ Ua_x
    delta_x = steer.C[2] @ Xs
    Fyf_x = plant["C_f"] * (delta_x + alpha_row @ Xv)
    Us_x = np.vstack([T_hand_x, Fyf_x, np.zeros(n)])
    A[TM:TM + 4] = arm.A @ Xa + arm.B @ Ua_x
    B[TM:TM + 4] = arm.B @ Ua_u
    A[THS:THS + 4] = steer.A @ Xs + steer.B @ Us_x
    A[VY:VY + 2] = Av @ Xv + np.outer(Bv, delta_x)
    C = np.zeros((5, n))
    C[0, THS] = C[1, WS] = C[2, THA] = C[3, WA] = 1.0
    C[4] = T_hand_x
    return LinearSystem(A, B, C, np.zeros((5, 1)))


def butterworth_denominator(f_cut: float, order: int = 5) -> np.ndarray:
    """Monic coefficients [1, p_{n-1}, ..., p_0] of the analog Butterworth, p_0 = w_c^n.

    Poles w_c exp(j pi (2k + n - 1) / (2n)), k = 1..n (left half plane)."""
    wc = 2.0 * np.pi * f_cut
    k = np.arange(1, order + 1)
    poles = wc * np.exp(1j * np.pi * (2 * k + order - 1) / (2 * order))
    return np.real(np.poly(poles))


def full_inverse_model(G: LinearSystem, f_cut: float) -> LinearSystem:
    """theta_d -> [T_ff, th_ref, w_ref, th_sw_exp, w_sw_exp, T_hand_exp] (see module doc)."""
    A, B = G.A, G.B
    c = G.C[0]
    rows = [c]
    for _ in range(5):
        rows.append(rows[-1] @ A)               # C A^i, i = 0..5
    markov = [float(r @ B[:, 0]) for r in rows[:5]]
    scale = abs(markov[4])
    if scale == 0.0 or any(abs(mk) > 1e-9 * scale for mk in markov[:4]):
        raise ValueError("internal model: arm + steering + vehicle must have relative degree 5")
    p = butterworth_denominator(f_cut)           # [1, p4, p3, p2, p1, p0]
    K = rows[5] + sum(p[5 - i] * rows[i] for i in range(5))
    K = K / markov[4]
    g = p[5] / markov[4]
    A_cl = A - np.outer(B[:, 0], K)
    B_cl = B * g
    C_out = np.vstack([-K, G.C[2], G.C[3], G.C[0], G.C[1], G.C[4]])
    D_out = np.zeros((6, 1)); D_out[0, 0] = g
    # The feedback row reaches ~1e11 (condition ~1e11): rescale the states by powers of two
    # (an exact similarity transform) to a condition of ~1e3 before anyone discretises it.
    scale, _ = matrix_balance(A_cl, permute=False, separate=True)[1]
    return LinearSystem(A_cl * (1.0 / scale)[:, None] * scale[None, :], B_cl / scale[:, None],
                        C_out * scale[None, :], D_out)
