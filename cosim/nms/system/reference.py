"""Monolithic reference: the same physics cores as the FMUs, assembled into one delay
ODE and integrated by scipy's DOP853 at tight tolerance, with no FMI in between.

The delays (spinal, GTO, correction, visual transport) are handled by the method of
steps: the run is integrated in chunks no longer than the shortest delay, and delayed
quantities are read from the dense output of the chunks already done. It bounds the
co-simulation error (coupling, extrapolation, sampling of the preview) of a scenario.
"""
from __future__ import annotations

import bisect

import numpy as np
from scipy.integrate import solve_ivp

from nms_models.driver import driver_from_parameters
from nms_models.steering import EpsSteering, steering_from_parameters
from nms_models.vehicle import BicycleVehicle

from ..scenarios import Scenario
from . import wiring


class _History:
    """Dense output of the chunks integrated so far; the initial state before t = 0."""

    def __init__(self, x0):
        self.x0, self.starts, self.sols = np.asarray(x0, float), [], []

    def add(self, t0, sol):
        self.starts.append(t0)
        self.sols.append(sol)

    def __call__(self, t):
        if t <= 0.0 or not self.sols:
            return self.x0
        i = bisect.bisect_right(self.starts, t) - 1
        return self.sols[max(i, 0)](t)


class MonolithicReference:
    """The scenario's system as one ODE: start values, input routing and the driver's
    assembly come from the same wiring and core functions as the FMU system."""

    def __init__(self, sc: Scenario):
        values = wiring.start_values(sc.parameters.values, sc.parameters.internal_model_copy, sc.experiment.road)
        self.driver = d = driver_from_parameters(values["driver"])
        self.vehicle = BicycleVehicle.from_parameters(values["vehicle"])
        if values["steering"].get("steering_model") == "eps":       # the EPS: nonlinear, the FMU's equations
            self.steering = EpsSteering(values["steering"])
            self._steering_derivatives = lambda xs, u: self.steering.derivatives(xs, *u)
            self._delta = self.steering.delta
        else:
            self.steering = steering_from_parameters(values["steering"])
            self._steering_derivatives = lambda xs, u: self.steering.A @ xs + self.steering.B @ u
            self._delta = lambda xs: self.steering.C[2] @ xs
        n_s = self.steering.n_states
        self.inputs = self._inputs(wiring.route_inputs(sc.experiment.inputs, values["steering"]))
        self.n_d = d.desired_path.n_states
        n_p = d.perception.n_states if d.perception is not None else 0
        # state layout: vehicle 5 | steering n_s (4 linear, 7 EPS) | desired path n_d | arm 4
        #               | correction integral 1 | Smith perception n_p
        self.vehicle_states, self.steering_states = slice(0, 5), slice(5, 5 + n_s)
        self.desired_states = slice(5 + n_s, 5 + n_s + self.n_d)
        self.arm_states = slice(5 + n_s + self.n_d, 9 + n_s + self.n_d)
        self.correction_integral = 9 + n_s + self.n_d
        self.perception_states = slice(self.correction_integral + 1, self.correction_integral + 1 + n_p)
        self.n = self.correction_integral + 1 + n_p
        p = d.p
        delays = [p["tau_spin"], p["tau_corr"]] + ([p["tau_gto"]] if d.K_gto else []) + \
                 ([p["tau_visual"]] if d.visual_delay == "transport" else [])
        self.chunk = min(delays)
        self.history = _History(np.zeros(self.n))
        self._feedthrough = bool(np.any(d.desired_path.D[2:6] != 0.0))
        if self._feedthrough and d.visual_delay == "transport":
            raise ValueError("reference: a transport visual delay without Erlang lag is not supported")

    @staticmethod
    def _inputs(routes):
        """instance.port -> sum of the signals routed there, gains applied."""
        fns = {"driver.sw_angle_command": [], "steering.F_rack_dist": [], "vehicle.F_dist_front": []}
        for inst, port, signal, gain in routes:
            fns.setdefault(f"{inst}.{port}", []).append((signal, gain))
        return {k: (lambda t, fs=tuple(v): sum(g * f(t) for f, g in fs)) for k, v in fns.items()}

    # -- algebra at one instant ---------------------------------------------------------------
    def _desired_input(self, t, x):
        d = self.driver
        if d.preview is None:
            return self.inputs["driver.sw_angle_command"](t)
        if d.visual_delay == "transport":
            t, x = t - d.p["tau_visual"], self.history(t - d.p["tau_visual"])
            if t < 0.0:
                x = self.history.x0
        xv, xs = x[self.vehicle_states], x[self.steering_states]
        perceived = d.perception.C @ x[self.perception_states] if d.perception is not None else None
        return d.desired_sw_angle(xv[2], xv[3], xv[4], xv[0], xv[1], xs[0], perceived)

    def _desired_outputs(self, t, x):
        dp = self.driver.desired_path
        p = self._desired_input(t, x)
        return dp.C @ x[self.desired_states] + dp.D[:, 0] * p, p

    def _expected(self, x):
        """Moving reference and expected wheel angle/rate [th_ref, w_ref, th_sw_exp, w_sw_exp]
        of a (delayed) state, without re-evaluating the preview when they do not feed through."""
        dp = self.driver.desired_path
        y = dp.C[2:6] @ x[self.desired_states]
        if self._feedthrough:
            y = y + dp.D[2:6, 0] * self._desired_input(0.0, x)
        return y

    def signals(self, t, x):
        """Everything the derivatives need, and the recorded outputs, at time t."""
        d = self.driver
        yd, p = self._desired_outputs(t, x)
        xs, xa = x[self.steering_states], x[self.arm_states]
        th_sw, w_sw = xs[0], xs[1]
        x_tau = self.history(t - d.p["tau_spin"])
        ref_tau = self._expected(x_tau)
        xa_tau = x_tau[self.arm_states]
        reflex = d.spindle_torque(xa_tau[2] - ref_tau[0], xa_tau[3] - ref_tau[1])
        if d.K_gto:
            reflex += d.gto_torque(self.history(t - d.p["tau_gto"])[self.arm_states][0])
        tc = t - d.p["tau_corr"]
        if tc > 0:
            x_c = self.history(tc)
            exp_c = self._expected(x_c)
            e_c, e_rate = exp_c[2] - x_c[self.steering_states][0], exp_c[3] - x_c[self.steering_states][1]
        else:
            e_c = e_rate = 0.0
        T_corr = d.correction_torque(e_c, e_rate, x[self.correction_integral])
        T_brain = d.brain_command(yd[1], T_corr)
        u_arm = np.array([T_brain + reflex, th_sw, w_sw, yd[2], yd[3]])
        if d.variant == "angle_servo":
            T_hand = d.servo_torque(yd[6], yd[4], yd[5], th_sw, w_sw)
            ya = np.array([T_hand, 0.0, T_hand, 0.0, 0.0])
        else:
            ya = d.arm.C @ xa + d.arm.D @ u_arm
            T_hand = ya[0]
        delta = self._delta(xs)
        F_body = self.inputs["vehicle.F_dist_front"](t)
        Fyf, _, ay = self.vehicle.outputs(x[self.vehicle_states], delta, F_body)
        return dict(p=p, yd=yd, u_arm=u_arm, ya=ya, T_hand=T_hand, T_brain=T_brain, reflex=reflex,
                    T_corr=T_corr, e_c=e_c, delta=delta, F_body=F_body, Fyf=Fyf, ay=ay)

    def derivatives(self, t, x):
        s = self.signals(t, x)
        dx = np.empty(self.n)
        dx[self.vehicle_states] = self.vehicle.derivatives(x[self.vehicle_states], s["delta"], s["F_body"])
        u_s = np.array([s["T_hand"], s["Fyf"], self.inputs["steering.F_rack_dist"](t)])
        dx[self.steering_states] = self._steering_derivatives(x[self.steering_states], u_s)
        dp = self.driver.desired_path
        dx[self.desired_states] = dp.A @ x[self.desired_states] + dp.B[:, 0] * s["p"]
        arm = self.driver.arm
        dx[self.arm_states] = (arm.A @ x[self.arm_states] + arm.B @ s["u_arm"]) if self.driver.variant != "angle_servo" \
            else 0.0
        dx[self.correction_integral] = s["e_c"]
        if self.driver.perception is not None:
            xv = x[self.vehicle_states]
            pose = np.array([xv[2], xv[3], xv[4], xv[0], xv[1], x[self.steering_states][0]])
            perception = self.driver.perception
            dx[self.perception_states] = perception.A @ x[self.perception_states] + perception.B @ pose
        return dx

    # -- the run --------------------------------------------------------------------------------
    def run(self, duration: float, output_times, rtol=1e-8, atol=1e-9) -> dict:
        x = np.zeros(self.n)
        t = 0.0
        while t < duration - 1e-12:
            t1 = min(t + self.chunk, duration)
            sol = solve_ivp(self.derivatives, (t, t1), x, method="DOP853", rtol=rtol, atol=atol,
                            dense_output=True)
            if not sol.success:
                raise RuntimeError(f"reference integration failed at t = {t:.4f} s: {sol.message}")
            self.history.add(t, sol.sol)
            x, t = sol.y[:, -1], t1
        return self.sample(output_times)

    def sample(self, times) -> dict:
        rows = {k: [] for k in ("vehicle.X", "vehicle.Y", "vehicle.psi", "vehicle.ay", "driver.T_hand",
                                "driver.T_brain", "driver.sw_angle_desired", "steering.sw_angle")}
        for t in times:
            x = self.history(t)
            s = self.signals(t, x)
            xv = x[self.vehicle_states]
            for key, value in (("vehicle.X", xv[2]), ("vehicle.Y", xv[3]), ("vehicle.psi", xv[4]),
                               ("vehicle.ay", s["ay"]), ("driver.T_hand", s["T_hand"]),
                               ("driver.T_brain", s["T_brain"]), ("driver.sw_angle_desired", s["yd"][0]),
                               ("steering.sw_angle", x[self.steering_states][0])):
                rows[key].append(float(value))
        return {"time": np.asarray(times, float), **{k: np.asarray(v) for k, v in rows.items()}}
