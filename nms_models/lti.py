"""Linear time-invariant blocks, their exact discretisation, delay lines and smooth shapes.

Every linear block of the model is stated once in continuous time (A, B, C, D).
The FMUs advance it exactly over a macro step for an input that is linear in time
inside the step (first-order hold of interpolated or extrapolated samples, interpretation H1);
the monolithic reference integrates the same (A, B) with a standard ODE solver.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from .linalg import expm

# Largest macro step the models are validated for: dlc_80 still runs stable and unclipped at it
# (docs/numerics.md, interpretation H3). cosim refuses a longer macro step for the coupled system;
# an FMU alone takes a longer communication step as internal substeps of at most this.
MAX_STEP = 4e-3

# exact-step matrices per (system, h): RampHoldDiscretisation.matrices
_STEP_MATRICES: dict = {}
_STEP_CACHE_SIZE = 256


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
    system augmented by the input and its slope (exact for any h, no sub-steps). The outputs
    at the step's end, y_{k+1} = C x_{k+1} + D (u_k + h du_dt), are linear in the same vector
    [x_k, u_k, du_dt]: ``advance`` gives x_{k+1} and y_{k+1} from one matrix-vector product (the
    per-step cost of a small block is the call, not the arithmetic). ``extra_rows`` appends
    further linear combinations of [x_k, u_k, du_dt] to that product (e.g. states inside the step).
    """

    def __init__(self, system: LinearSystem, h: float, extra_rows: np.ndarray | None = None):
        self.Phi, self.Gamma0, self.Gamma1 = self.matrices(system, h)
        step = np.hstack([self.Phi, self.Gamma0, self.Gamma1])
        out = system.C @ step + np.hstack([np.zeros_like(system.C), system.D, h * system.D])
        rows = [step, out] if extra_rows is None else [step, out, extra_rows]
        self._fused = np.ascontiguousarray(np.vstack(rows))

    @staticmethod
    def matrices(system: LinearSystem, h: float):
        """(Phi, Gamma0, Gamma1) of the exact step over h, from a cache keyed on the system's
        matrices and h: a master that changes the step returns to a handful of steps, and each
        matrix exponential costs milliseconds (the same values as computed anew, bit for bit)."""
        key = (system.A.tobytes(), system.B.tobytes(), system.A.shape, system.B.shape, system.A.dtype.str, h)
        found = _STEP_MATRICES.get(key)
        if found is None:
            if len(_STEP_MATRICES) >= _STEP_CACHE_SIZE:        # a sweep of many parameter sets
                _STEP_MATRICES.clear()
            found = _STEP_MATRICES[key] = RampHoldDiscretisation._exact_step(system, h)
        return found

    @staticmethod
    def _exact_step(system: LinearSystem, h: float):
        n, m = system.B.shape
        M = np.zeros((n + 2 * m, n + 2 * m))
        M[:n, :n] = system.A
        M[:n, n:n + m] = system.B
        M[n:n + m, n + m:] = np.eye(m)
        E = expm(M * h)
        return E[:n, :n], E[:n, n:n + m], E[:n, n + m:]

    def advance(self, x_u_du) -> list:
        """[x_{k+1}..., y_{k+1}..., extra...] as floats from the sequence [x_k, u_k, du_dt]."""
        return self._fused.dot(x_u_du).tolist()

    def advance_in_place(self, x_u_du: np.ndarray) -> list:
        """The same product for a float array [x_k, u_k, du_dt] whose state part becomes x_{k+1};
        returns [y_{k+1}..., extra...] as floats. For a block whose states nothing else reads:
        turning many states into a list and back costs more than the product itself."""
        r = self._fused.dot(x_u_du)
        n = self.Phi.shape[0]
        x_u_du[:n] = r[:n]
        return r[n:].tolist()


class DelayLine:
    """Transport delay of a signal sampled every macro step h (spinal, GTO, correction,
    visual transport delays).

    ``push(y_k)`` at t_k returns the signal at t_k - delay and t_{k+1} - delay by linear
    interpolation between samples, extrapolating from the last
    two samples when the delay is shorter than h. Before the first sample the signal
    holds its initial value (the model starts at rest). Interpolation weights are fixed
    for a fixed step, so they are computed once. The history is long enough for a change of
    step up to MAX_STEP (``resampled``).
    """

    def __init__(self, delay: float, h: float, initial: float = 0.0):
        self.delay, self.h, self.initial = delay, h, initial
        self.size = int(math.ceil((delay + 2 * max(h, MAX_STEP)) / h)) + 2
        self.buf = [initial] * self.size
        self.head = 0
        self._now = self._tap(delay / h)
        self._next = self._tap(delay / h - 1.0)

    def resampled(self, h: float) -> "DelayLine":
        """The same signal history sampled every h (for a change of the communication step):
        the newest sample is kept, older ones are interpolated from this line's samples."""
        new = DelayLine(self.delay, h, self.initial)
        j = np.arange(new.size)
        back = np.minimum(j * h / self.h, self.size - 2)      # in this line's samples, newest = 0
        i = np.floor(back).astype(int)                       # _tap and _read for every j at once:
        buf = np.asarray(self.buf)                           # an adaptive master changes the step often
        y_new, y_old = buf[(self.head - i) % self.size], buf[(self.head - i - 1) % self.size]
        values = y_new + (y_old - y_new) * (back - i)
        out = np.empty(new.size)
        out[-j % new.size] = values
        new.buf = out.tolist()
        return new

    @staticmethod
    def _tap(back: float):
        i = max(0, int(math.floor(back)))
        return i, back - i          # frac < 0 extrapolates beyond the newest sample

    def push(self, value: float) -> tuple[float, float]:
        """Add the sample at t_k; the signal at t_k - delay and t_{k+1} - delay (one call: the
        driver reads every line once per step)."""
        size = self.size
        head = self.head = (self.head + 1) % size
        buf = self.buf
        buf[head] = value
        (i, frac), (j, frac_next) = self._now, self._next
        y = buf[(head - i) % size]
        y_next = buf[(head - j) % size]
        return (y + (buf[(head - i - 1) % size] - y) * frac,
                y_next + (buf[(head - j - 1) % size] - y_next) * frac_next)


def smooth_transition(s: float) -> float:
    """C3 step from 0 (s <= 0) to 1 (s >= 1): the 7th-order polynomial 35s^4 - 84s^5 + 70s^6 - 20s^7.

    First to third derivatives vanish at both ends (interpretation H1): imposed steps and pulse
    edges reach the inverse internal model without kinks.
    """
    if s <= 0.0:
        return 0.0
    if s >= 1.0:
        return 1.0
    return s ** 4 * (35.0 + s * (-84.0 + s * (70.0 - 20.0 * s)))
