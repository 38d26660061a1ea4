"""Neuromuscular arm blocks of Abbink / de Vlugt (thesis chapter 4, Table 1).

One linear block holds activation dynamics (eq. 15), arm inertia, intrinsic
visco-elasticity about the (moving) reference and the hand-wheel contact:

    T_m'' = w0^2 (u_act - T_m) - 2 beta w0 T_m'                       (15)
    J_arm th_a'' = T_m + T_int - T_hand
    T_int  = -K_int (th_a - th_ref) - B_int (w_a - w_ref)             (intrinsic, Fig. 12)
    T_hand =  K_cont (th_a - th_sw) + B_cont (w_a - w_sw)             (contact)

States [T_m, T_m', th_a, w_a]; inputs [u_act, th_sw, w_sw, th_ref, w_ref];
outputs [T_hand, T_int, T_m, th_a, w_a]. The spindle and GTO reflexes are delayed
neural signals added to u_act; co-contraction and spindle scalings (section 4.1.1)
interpolate between the relaxed and tensed values of Table 1.
"""
from __future__ import annotations

import math

import numpy as np

from .lti import LinearSystem

ARM_OUTPUTS = ("T_hand", "T_int", "T_m", "th_a", "w_a")


def scaled(relax: float, tensed: float, level: float) -> float:
    """Section 4.1.1: u = 0 gives the relaxed value, u = 1 the tensed one."""
    return relax + level * (tensed - relax)


def arm_system(J_arm, K_cont, B_cont, f_act, beta_act, K_int=0.0, B_int=0.0) -> LinearSystem:
    w0 = 2.0 * math.pi * f_act
    A = np.array([
        [0.0, 1.0, 0.0, 0.0],
        [-w0 * w0, -2.0 * beta_act * w0, 0.0, 0.0],
        [0.0, 0.0, 0.0, 1.0],
        [1.0 / J_arm, 0.0, -(K_int + K_cont) / J_arm, -(B_int + B_cont) / J_arm],
    ])
    B = np.array([
        [0.0, 0.0, 0.0, 0.0, 0.0],
        [w0 * w0, 0.0, 0.0, 0.0, 0.0],
        [0.0, 0.0, 0.0, 0.0, 0.0],
        [0.0, K_cont / J_arm, B_cont / J_arm, K_int / J_arm, B_int / J_arm],
    ])
    C = np.array([
        [0.0, 0.0, K_cont, B_cont],
        [0.0, 0.0, -K_int, -B_int],
        [1.0, 0.0, 0.0, 0.0],
        [0.0, 0.0, 1.0, 0.0],
        [0.0, 0.0, 0.0, 1.0],
    ])
    D = np.array([
        [0.0, -K_cont, -B_cont, 0.0, 0.0],
        [0.0, 0.0, 0.0, K_int, B_int],
        [0.0] * 5,
        [0.0] * 5,
        [0.0] * 5,
    ])
    return LinearSystem(A, B, C, D)


def torque_limiter(T: float, T_limit: float) -> float:
    """Section 5.1.2, interpretation D11: saturates the brain command only."""
    return T_limit if T > T_limit else (-T_limit if T < -T_limit else T)
