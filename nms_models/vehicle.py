"""2-DOF bicycle vehicle (thesis eq. 1-14, Table 2, interpretation D1) with global pose.

States x = [vy, yaw_rate, X, Y, psi]; inputs delta (road-wheel angle, rad) and
F_dist_front (lateral force on the body at the front axle, N; the "body" path of interpretation D4).
ISO 8855 axes: x forward, y left, z up; positive delta turns left.
"""
from __future__ import annotations

import math

import numpy as np

from . import parameters
from .lti import LinearSystem, RampHoldDiscretisation
from .tyres import linear_lateral_force, pacejka_lateral_force


TYRE_MODELS = ("linear", "pacejka")
STANDARD_GRAVITY = 9.80665       # m/s2 per g


class BicycleVehicle:
    @classmethod
    def from_parameters(cls, values: dict) -> "BicycleVehicle":
        """From VehicleBicycle FMU parameter values (and tyre_model), missing ones at Table 2-3's."""
        return cls(**{**parameters.values(parameters.VEHICLE), "tyre_model": "linear", **values})

    def __init__(self, vx, m, Iz, a, b, C_f, C_r, tyre_model="linear",
                 pac_B=9.0, pac_C=2.4, pac_D=8500.0, pac_E=1.0, **_ignored):
        if tyre_model not in TYRE_MODELS:
            raise ValueError(f"tyre_model must be 'linear' or 'pacejka', not {tyre_model!r}")
        self.vx, self.m, self.Iz, self.a, self.b = vx, m, Iz, a, b
        self.C_f, self.C_r = C_f, C_r
        self.pacejka = tyre_model == "pacejka"
        self.pac = (pac_B, pac_C, pac_D, pac_E)

    # -- tyres -------------------------------------------------------------------------
    def slip_angles(self, vy, r, delta):
        """Eq. (5), (6): linearised axle slip angles."""
        return delta - (vy + self.a * r) / self.vx, -(vy - self.b * r) / self.vx

    def axle_forces(self, alpha_f, alpha_r):
        if self.pacejka:
            return pacejka_lateral_force(alpha_f, *self.pac), pacejka_lateral_force(alpha_r, *self.pac)
        return linear_lateral_force(alpha_f, self.C_f), linear_lateral_force(alpha_r, self.C_r)

    # -- dynamics ----------------------------------------------------------------------
    def derivatives(self, x, delta, F_dist_front):
        """Eq. (7), (8) with the body disturbance at the front axle, plus global kinematics (14)."""
        vy, r, _, _, psi = x
        alpha_f, alpha_r = self.slip_angles(vy, r, delta)
        Fyf, Fyr = self.axle_forces(alpha_f, alpha_r)
        Fy_body_front = Fyf + F_dist_front
        ay = (Fy_body_front + Fyr) / self.m                 # eq. (7b), ay = vy' + vx r (8)
        c, s = math.cos(psi), math.sin(psi)
        return (ay - self.vx * r,
                (self.a * Fy_body_front - self.b * Fyr) / self.Iz,   # eq. (7a)
                self.vx * c - vy * s,
                self.vx * s + vy * c,
                r)

    def outputs(self, x, delta, F_dist_front):
        """(Fy_front tyre force, alpha_front, ay)."""
        vy, r = x[0], x[1]
        alpha_f, alpha_r = self.slip_angles(vy, r, delta)
        Fyf, Fyr = self.axle_forces(alpha_f, alpha_r)
        return Fyf, alpha_f, (Fyf + F_dist_front + Fyr) / self.m

    def step_rk4(self, x, delta0, ddelta_dt, F0, dF_dt, h, n_sub):
        """Advance over h with inputs linear in time inside the step (interpretation H1), RK4 sub-steps."""
        dt = h / n_sub
        f = self.derivatives
        vy, r, X, Y, psi = x
        for i in range(n_sub):
            t = i * dt
            d1, F1 = delta0 + ddelta_dt * t, F0 + dF_dt * t
            d2, F2 = d1 + ddelta_dt * 0.5 * dt, F1 + dF_dt * 0.5 * dt
            d3, F3 = d1 + ddelta_dt * dt, F1 + dF_dt * dt
            a1, b1, c1, e1, g1 = f((vy, r, X, Y, psi), d1, F1)
            q = 0.5 * dt
            a2, b2, c2, e2, g2 = f((vy + q * a1, r + q * b1, 0.0, 0.0, psi + q * g1), d2, F2)
            a3, b3, c3, e3, g3 = f((vy + q * a2, r + q * b2, 0.0, 0.0, psi + q * g2), d2, F2)
            a4, b4, c4, e4, g4 = f((vy + dt * a3, r + dt * b3, 0.0, 0.0, psi + dt * g3), d3, F3)
            w = dt / 6.0
            vy += w * (a1 + 2.0 * (a2 + a3) + a4)
            r += w * (b1 + 2.0 * (b2 + b3) + b4)
            X += w * (c1 + 2.0 * (c2 + c3) + c4)
            Y += w * (e1 + 2.0 * (e2 + e3) + e4)
            psi += w * (g1 + 2.0 * (g2 + g3) + g4)
        return [vy, r, X, Y, psi]

    # -- linear model (eq. 12) -----------------------------------------------------------
    def lateral_matrices(self):
        """Eq. (12) with interpretation D1's 1/I: x = [vy, r], u = delta; plus the front slip row."""
        vx, m, Iz, a, b, Cf, Cr = self.vx, self.m, self.Iz, self.a, self.b, self.C_f, self.C_r
        A = np.array([[-(Cf + Cr) / (m * vx), (-a * Cf + b * Cr) / (m * vx) - vx],
                      [(-a * Cf + b * Cr) / (Iz * vx), -(a * a * Cf + b * b * Cr) / (Iz * vx)]])
        B = np.array([Cf / m, a * Cf / Iz])
        alpha_f_row = np.array([-1.0 / vx, -a / vx])      # alpha_f = delta + row @ [vy, r]
        return A, B, alpha_f_row

    def lateral_state_space(self):
        """(A, B, C, D) of the linear lateral motion, x = [vy, r], u = [delta, F_dist_front],
        y = [yaw_rate, ay]: eq. (12) with the body force at the front axle (D4) as a second
        input; ay = (Fyf + F_dist + Fyr) / m (7b). The equivalent bicycle that `cosim identify`
        fits to a vehicle FMU."""
        A, B_delta, _ = self.lateral_matrices()
        B = np.column_stack([B_delta, [1.0 / self.m, self.a / self.Iz]])
        C = np.array([[0.0, 1.0], A[0] + np.array([0.0, self.vx])])   # ay = vy' + vx r
        D = np.array([[0.0, 0.0], B[0]])
        return A, B, C, D

    def heading_system(self) -> LinearSystem:
        """The linear-tyre bicycle as a LinearSystem: x = [vy, r, psi], u = [delta, F_dist_front],
        y = [Fy_front, alpha_front, ay] (``outputs``): eq. (12) with the body force at the front
        axle (D4), psi' = r, alpha_f = delta - (vy + a r) / vx (5) and Fy_front = C_f alpha_f."""
        A2, B2, C2, D2 = self.lateral_state_space()
        _, _, alpha_row = self.lateral_matrices()
        A = np.zeros((3, 3)); A[:2, :2] = A2; A[2, 1] = 1.0
        B = np.zeros((3, 2)); B[:2] = B2
        C = np.zeros((3, 3)); D = np.zeros((3, 2))
        C[1, :2], D[1, 0] = alpha_row, 1.0                   # alpha_front
        C[0], D[0] = self.C_f * C[1], self.C_f * D[1]        # Fy_front
        C[2, :2], D[2] = C2[1], D2[1]                        # ay
        return LinearSystem(A, B, C, D)

    def local_motion_matrices(self):
        """Linear motion in a frame fixed to the vehicle at t = 0, z = [vy, r, dpsi, y_local],
        driven by delta: eq. (12) plus dpsi' = r, y_local' = vx dpsi + vy (eq. 14 for a small
        heading change). Used by the preview prediction and the Smith predictor."""
        A2, B2, _ = self.lateral_matrices()
        A = np.zeros((4, 4))
        A[:2, :2] = A2
        A[2, 1] = 1.0
        A[3, 0], A[3, 2] = 1.0, self.vx
        B = np.zeros(4)
        B[:2] = B2
        return A, B

    def steady_state_yaw_rate_gain(self):
        """r / delta in a steady turn: vx / (L + K vx^2), K = m (b C_r - a C_f) / (L C_f C_r)."""
        L = self.a + self.b
        K = self.m * (self.b * self.C_r - self.a * self.C_f) / (L * self.C_f * self.C_r)
        return self.vx / (L + K * self.vx ** 2)


class VehicleStepper:
    """Macro step of the bicycle: inputs extrapolated linearly from their last two samples
    (interpretation H1).

    Linear tyres: the lateral motion and the heading [vy, r, psi] are linear, so they step exactly
    (lti.RampHoldDiscretisation of ``heading_system``); X and Y, the only nonlinear part
    (eq. 14), are integrated by Simpson's rule on sub-intervals of at most max_substep, from the
    exact vy and psi at the quadrature nodes (further rows of the same product). Pacejka tyres:
    RK4 sub-steps of at most max_substep on ``derivatives``.
    """

    # The input samples a step extrapolates from (with h_last, their spacing). The FMU's internal
    # substeps of a long communication step set them back to the communication point's.
    SAMPLES = ("prev",)

    def __init__(self, model: BicycleVehicle, h: float, max_substep: float = 1e-3):
        self.model, self.max_substep = model, max_substep
        self.retime(h)
        self.h_last = h                   # spacing of the last two input samples (slopes)
        self.x = [0.0] * 5
        self.prev = None
        self.y = model.outputs(self.x, 0.0, 0.0)

    def retime(self, h: float):
        """Continue with communication step h (the state and the input samples carry over)."""
        self.h, self.n_sub = h, max(1, int(np.ceil(h / self.max_substep - 1e-9)))
        if not self.model.pacejka:
            self._linear_step(h)

    def _linear_step(self, h: float):
        system = self.model.heading_system()
        nodes = [j * h / (2 * self.n_sub) for j in range(1, 2 * self.n_sub)]   # inside the step
        rows = []
        for s in nodes:                    # vy and psi at each node: rows 0 and 2 of its exact step
            Phi, G0, G1 = RampHoldDiscretisation.matrices(system, s)
            rows.append(np.hstack([Phi, G0, G1])[[0, 2]])
        self.disc = RampHoldDiscretisation(system, h, np.vstack(rows) if rows else None)
        self.simpson = h / (6 * self.n_sub)

    def step(self, delta, F_dist):
        h, h_last = self.h, self.h_last
        self.h_last = h
        if self.prev is None:
            dd = dF = 0.0
        else:
            dd, dF = (delta - self.prev[0]) / h_last, (F_dist - self.prev[1]) / h_last
        self.prev = (delta, F_dist)
        if self.model.pacejka:
            self.x = self.model.step_rk4(self.x, delta, dd, F_dist, dF, h, self.n_sub)
            self.y = self.model.outputs(self.x, delta + dd * h, F_dist + dF * h)
            return self.y
        vy, r, X, Y, psi = self.x
        vy1, r1, psi1, Fyf, alpha_f, ay, *inside = self.disc.advance((vy, r, psi, delta, F_dist, dd, dF))
        # Simpson on each sub-interval: weights 1 4 2 4 ... 2 4 1 over the nodes 0 .. 2 n_sub
        vx, cos, sin = self.model.vx, math.cos, math.sin
        c, s = cos(psi), sin(psi)
        c1, s1 = cos(psi1), sin(psi1)
        dX = vx * (c + c1) - vy * s - vy1 * s1
        dY = vx * (s + s1) + vy * c + vy1 * c1
        for j in range(0, len(inside), 2):
            w = 4.0 if j % 4 == 0 else 2.0
            v, p = inside[j], inside[j + 1]
            c, s = cos(p), sin(p)
            dX += w * (vx * c - v * s)
            dY += w * (vx * s + v * c)
        self.x = [vy1, r1, X + self.simpson * dX, Y + self.simpson * dY, psi1]
        self.y = (Fyf, alpha_f, ay)
        return self.y
