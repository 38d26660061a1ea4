"""Steering system: wheel, column, rack, power assist and ratio (eq. 16-20 made consistent, interpretation D2).

    J_s th''  = T_hand - T_s - b_sw th'                                   (16)
    T_s       = k_s (th - r_swr x) + b_s (th' - r_swr x')                 (17)
    m_r x''   = r_swr (T_s + T_assist) - b_r x' - F_r,  T_assist = K_assist T_s   (18)
    F_r       = Fy_front / e + F_rack_dist                                (19)
    delta     = r_swr x / i_sw                                            (20)

States [th, th', x, x']; inputs [T_hand, Fy_front, F_rack_dist]; outputs
[sw_angle, sw_rate, delta_front, x_rack, T_column, T_assist, F_rack].
"""
from __future__ import annotations

import numpy as np

from . import parameters
from .lti import LinearSystem, RampHoldDiscretisation

OUTPUTS = ("sw_angle", "sw_rate", "delta_front", "x_rack", "T_column", "T_assist", "F_rack")


def steering_from_parameters(values: dict) -> LinearSystem:
    """From SteeringSystem FMU parameter values, missing ones at Table 2's."""
    return steering_system(**{**parameters.values(parameters.STEERING), **values})


def steering_system(J_s, b_sw, k_s, b_s, m_r, b_r, r_swr, i_sw, e, K_assist, **_ignored) -> LinearSystem:
    r = r_swr
    g = r * (1.0 + K_assist) / m_r          # rack acceleration per unit column torque
    A = np.array([
        [0.0, 1.0, 0.0, 0.0],
        [-k_s / J_s, -(b_s + b_sw) / J_s, k_s * r / J_s, b_s * r / J_s],
        [0.0, 0.0, 0.0, 1.0],
        [g * k_s, g * b_s, -g * k_s * r, -(g * b_s * r + b_r / m_r)],
    ])
    B = np.array([
        [0.0, 0.0, 0.0],
        [1.0 / J_s, 0.0, 0.0],
        [0.0, 0.0, 0.0],
        [0.0, -1.0 / (e * m_r), -1.0 / m_r],
    ])
    Ts_row = np.array([k_s, b_s, -k_s * r, -b_s * r])
    C = np.array([
        [1.0, 0.0, 0.0, 0.0],
        [0.0, 1.0, 0.0, 0.0],
        [0.0, 0.0, r / i_sw, 0.0],
        [0.0, 0.0, 1.0, 0.0],
        Ts_row,
        K_assist * Ts_row,
        [0.0, 0.0, 0.0, 0.0],
    ])
    D = np.zeros((7, 3))
    D[6, 1] = 1.0 / e
    D[6, 2] = 1.0
    return LinearSystem(A, B, C, D)


class SteeringStepper:
    """Exact macro step of the steering system for inputs extrapolated linearly from
    their last two samples (interpretation H1); outputs at the step's end."""

    # The input samples a step extrapolates from (with h_last, their spacing). The FMU's internal
    # substeps of a long communication step set them back to the communication point's.
    SAMPLES = ("prev_u",)

    def __init__(self, system: LinearSystem, h: float):
        self.sys = system
        self.retime(h)
        self.h_last = h                   # spacing of the last two input samples (slopes)
        self.x = [0.0] * system.n_states
        self.prev_u = None
        self.y = (system.C @ np.zeros(system.n_states)).tolist()

    def retime(self, h: float):
        """Continue with communication step h (the state and the input samples carry over)."""
        self.h, self.disc = h, RampHoldDiscretisation(self.sys, h)

    def step(self, T_hand: float, Fy_front: float, F_rack_dist: float) -> list:
        """Outputs (OUTPUTS) at t_k + h from the inputs sampled at t_k."""
        prev, h_last = self.prev_u, self.h_last
        self.h_last = self.h
        if prev is None:
            slopes = (0.0, 0.0, 0.0)
        else:
            slopes = ((T_hand - prev[0]) / h_last, (Fy_front - prev[1]) / h_last, (F_rack_dist - prev[2]) / h_last)
        self.prev_u = (T_hand, Fy_front, F_rack_dist)
        r = self.disc.advance([*self.x, T_hand, Fy_front, F_rack_dist, *slopes])
        self.x, self.y = r[:4], r[4:]
        return self.y
