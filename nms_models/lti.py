"""Linear time-invariant blocks, their exact discretisation, delay lines and smooth shapes.

Every linear block of the model is stated once in continuous time (A, B, C, D).
The FMUs advance it exactly over a macro step for an input that is linear in time
inside the step (first-order hold of interpolated or extrapolated samples, SPEC H1);
the monolithic reference integrates the same (A, B) with a standard ODE solver.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.linalg import expm


@dataclass
class LinearSystem:
    """x' = A x + B u, y = C x + D u."""
    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray

    @property
    def n_states(self) -> int:
        return self.A.shape[0]

    def derivatives(self, x, u):
        return self.A @ x + self.B @ u

    def outputs(self, x, u):
        return self.C @ x + self.D @ u

    def frequency_response(self, omega):
        """Complex response (n_out, n_in, len(omega)) at angular frequencies omega."""
        n = self.n_states
        out = np.empty((self.C.shape[0], self.B.shape[1], len(omega)), dtype=complex)
        for i, w in enumerate(omega):
            out[:, :, i] = self.C @ np.linalg.solve(1j * w * np.eye(n) - self.A, self.B) + self.D
        return out


class RampHoldDiscretisation:
    """Exact step of a LinearSystem over h for u(t_k + s) = u_k + du_dt * s, 0 <= s <= h.

    x_{k+1} = Phi x_k + Gamma0 u_k + Gamma1 du_dt, from one matrix exponential of the
    system augmented by the input and its slope (exact for any h, no sub-steps).
    """

    def __init__(self, system: LinearSystem, h: float):
        n, m = system.B.shape
        M = np.zeros((n + 2 * m, n + 2 * m))
        M[:n, :n] = system.A
        M[:n, n:n + m] = system.B
        M[n:n + m, n + m:] = np.eye(m)
        E = expm(M * h)
        self.Phi = np.ascontiguousarray(E[:n, :n])
        self.Gamma0 = np.ascontiguousarray(E[:n, n:n + m])
        self.Gamma1 = np.ascontiguousarray(E[:n, n + m:])
        self.h = h

    def step(self, x, u, du_dt):
        return self.Phi @ x + self.Gamma0 @ u + self.Gamma1 @ du_dt


class DelayLine:
    """Transport delay of a sampled scalar signal, read by linear interpolation.

    Samples are pushed at the macro-step times; ``value(t)`` returns the signal at
    t (normally t_now - delay), extrapolating linearly from the last two samples when
    t lies beyond the newest one (a delay shorter than the macro step) and holding the
    initial value before the first sample.
    """

    def __init__(self, delay: float, h: float, initial: float = 0.0):
        self.delay = delay
        self.h = h
        self.size = int(math.ceil(delay / h)) + 3
        self.buf = [initial] * self.size
        self.t0 = None          # time of the newest sample
        self.head = -1          # index of the newest sample
        self.count = 0

    def push(self, t: float, value: float):
        self.head = (self.head + 1) % self.size
        self.buf[self.head] = value
        self.t0 = t
        self.count += 1

    def delayed(self, t_now: float) -> float:
        return self.value(t_now - self.delay)

    def value(self, t: float) -> float:
        if self.count == 0:
            return self.buf[0]
        back = (self.t0 - t) / self.h          # samples back from the newest
        y0 = self.buf[self.head]
        if back <= 0.0:                        # newer than the newest sample: extrapolate
            if self.count < 2:
                return y0
            return y0 + (y0 - self.buf[(self.head - 1) % self.size]) * (-back)
        available = min(self.count, self.size)
        if back >= available - 1:              # older than the history: its first value
            return self.buf[(self.head - available + 1) % self.size]
        i = int(back)
        frac = back - i
        y_new = self.buf[(self.head - i) % self.size]
        y_old = self.buf[(self.head - i - 1) % self.size]
        return y_new + (y_old - y_new) * frac


def smooth_transition(s: float) -> float:
    """C3 step from 0 (s <= 0) to 1 (s >= 1): the 7th-order polynomial 35s^4 - 84s^5 + 70s^6 - 20s^7.

    First to third derivatives vanish at both ends (SPEC D10, H1). Used for road
    transitions and imposed steps. A C-infinity bump-based step was tried: its larger
    higher derivatives made the inverse internal model demand 88 Nm in the DLC (39 Nm here).
    """
    if s <= 0.0:
        return 0.0
    if s >= 1.0:
        return 1.0
    return s ** 4 * (35.0 + s * (-84.0 + s * (70.0 - 20.0 * s)))
