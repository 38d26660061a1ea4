"""The new NMS driver (thesis Fig. 13) and its variants, assembled from the blocks.

Signal flow (one place, used by the FMU stepper below and by cosim.nms.reference):

  preview output p (or an imposed angle) --visual lag (interpretation D5)--> theta_d
  theta_d --inverse internal model--> T_ff, moving reference th_ref / w_ref
  T_brain = limiter(T_ff + T_corr)                       (interpretation D11)
  u_act   = T_brain + T_spin + T_gto                     (neural signals)
  arm block (nms.arm_system): activation, inertia, intrinsic, contact -> T_hand
  T_spin(t) = -(K_p e_th + K_v e_w)(t - tau_spin),  e = arm - reference
  T_gto(t)  = -K_gto T_m(t - tau_gto)
  T_corr(t) = PID(th_sw_exp - th_sw)(t - tau_corr)     (correction torque, 5.1.2)

Variants: "nms" (chapter 5), "original" (Abbink, interpretation D6: fixed reference 0, brain
command K_brain_original * theta_d, no inverse model, no correction), "preview_only"
(interpretation D7: intrinsic, spindles, GTO and correction off) and "angle_servo" (interpretation D7
baseline: T_hand = expected hand torque + PD on the expected wheel angle).
"""
from __future__ import annotations

import math

import numpy as np

from . import parameters
from . import road as road_module
from .internal_model import INTERNAL_MODELS, arm_steering_vehicle, make_internal_model
from .lti import DelayLine, LinearSystem, RampHoldDiscretisation
from .nms import arm_system, scaled, torque_limiter
from .preview import PreviewController
from .vehicle import BicycleVehicle

VARIANTS = ("nms", "original", "preview_only", "angle_servo")
VISUAL_DELAYS = ("erlang", "smith", "transport", "none")
DESIRED_SOURCES = ("preview", "input")
DESIRED_OUTPUTS = ("theta_d", "T_ff", "th_ref", "w_ref", "th_sw_exp", "w_sw_exp", "T_hand_exp")

# The driver's configuration beyond Tables 1-3: name -> (default, allowed values or None, description)
CHOICES = {
    "variant": ("nms", VARIANTS, "driver variant: " + " | ".join(VARIANTS)),
    "visual_delay": ("erlang", VISUAL_DELAYS, "visual delay model: " + " | ".join(VISUAL_DELAYS)),
    "desired_source": ("preview", DESIRED_SOURCES, "desired angle from: " + " | ".join(DESIRED_SOURCES)),
    "road": ("iso3888_1", None, "road: " + " | ".join(road_module.NAMED_ROADS) + " | path of an x,y CSV"),
    "internal_model": ("full", INTERNAL_MODELS, "inverse internal model (interpretation D8): "
                       + " | ".join(INTERNAL_MODELS)),
}
SWITCHES = {
    "enable_intrinsic": (True, "intrinsic stiffness and damping active (5.2.3)"),
    "enable_reflexes": (True, "spindle and GTO reflexes active (5.2.3)"),
    "enable_correction": (True, "correction torque PID active (5.1.2)"),
}
# The driver's own copy of the plant parameters (interpretation D8), as im_<name>
INTERNAL_COPY = {f"im_{k}": v for k, v in {**parameters.VEHICLE, **parameters.STEERING}.items()
                 if k in parameters.INTERNAL_MODEL_COPY}
OUTPUTS = {
    "T_hand": "hand torque on the steering wheel [N.m]",
    "sw_angle_desired": "desired steering-wheel angle after the visual lag [rad]",
    "T_brain": "brain command after the torque limiter [N.m]",
    "T_muscle": "muscle torque out of the activation dynamics [N.m]",
    "T_intrinsic": "intrinsic visco-elastic torque about the moving reference [N.m]",
    "T_reflex": "delayed spindle + GTO reflex torque [N.m]",
    "T_correction": "correction torque (PID behind tau_corr) [N.m]",
    "T_cocontraction": "co-contraction torque K_int / 1.8, eq. (25) with e = 1 [N.m]",
    "arm_angle": "arm (hand) angle [rad]",
    "preview_angle": "preview controller output before the visual lag [rad]",
    "T_feedforward": "inverse internal model output [N.m]",
    "limiter_clip_count": "macro steps in which the torque limiter clipped [1]",
}


def default_parameters() -> dict:
    """Every parameter of the driver (the DriverNMS FMU's parameters) at its default."""
    return {**parameters.values(parameters.DRIVER), **parameters.values(parameters.PREVIEW),
            **{k: p.value for k, p in INTERNAL_COPY.items()},
            **{k: c[0] for k, c in CHOICES.items()}, **{k: s[0] for k, s in SWITCHES.items()}}


def driver_road(values: dict):
    """(road, cones) that a driver with these parameter values follows (defaults for the rest)."""
    v = {**default_parameters(), **values}
    return road_module.make_road(v["road"], v["vehicle_width"], v["road_x_start"])


def driver_from_parameters(values: dict) -> "NMSDriver":
    """The configured driver from a flat set of DriverNMS parameter values, missing ones at their
    defaults: the one assembly that the FMU and the monolithic reference share."""
    v = {**default_parameters(), **values}
    params = {k: v[k] for k in (*parameters.DRIVER, *parameters.PREVIEW)}
    internal = {k[3:]: v[k] for k in INTERNAL_COPY}
    road = driver_road(v)[0] if v["desired_source"] == "preview" else None
    return NMSDriver(params, internal, v["variant"], v["visual_delay"], v["desired_source"], road,
                     bool(v["enable_intrinsic"]), bool(v["enable_reflexes"]), bool(v["enable_correction"]),
                     v["internal_model"])


def erlang_lag(n_signals: int, n_stages: int, tau: float) -> LinearSystem:
    """n equal first-order stages with mean delay tau on each of n_signals (interpretation D5)."""
    k = n_stages / tau
    one = np.diag(np.full(n_stages, -k)) + np.diag(np.full(n_stages - 1, k), -1)
    b = np.zeros((n_stages, 1)); b[0, 0] = k
    c = np.zeros((1, n_stages)); c[0, -1] = 1.0
    I = np.eye(n_signals)
    return LinearSystem(np.kron(I, one), np.kron(I, b), np.kron(I, c), np.zeros((n_signals, n_signals)))


def smith_perception(vehicle: BicycleVehicle, i_sw: float, n_stages: int, tau_visual: float,
                     tau_proprio: float) -> LinearSystem:
    """The Smith predictor's perception (interpretation D5): inputs [X, Y, psi, vy, r, sw_angle].

    The pose is perceived through the Erlang visual lag E; the driver's own vehicle model
    (local_motion_matrices), driven by the steering angle felt through a proprioceptive
    Erlang lag, predicts what happened meanwhile: each perceived signal is corrected by
    (1 - E) applied to the model's. Outputs [X_p, Y_p, psi_p, vy_p, r_p, d_vy, d_r, d_psi, d_y]:
    the perceived pose and the model's motion over the lag (d_y lateral, in the perceived frame).
    """
    Em, Ep, Eq = erlang_lag(5, n_stages, tau_visual), erlang_lag(1, n_stages, tau_proprio), \
        erlang_lag(4, n_stages, tau_visual)
    Am, Bm = vehicle.local_motion_matrices()
    n1, n2, n3, n4 = Em.n_states, Ep.n_states, 4, Eq.n_states
    o2, o3, o4 = n1, n1 + n2, n1 + n2 + n3
    n = o4 + n4
    A = np.zeros((n, n)); B = np.zeros((n, 6))
    A[:n1, :n1], B[:n1, :5] = Em.A, Em.B                  # perceived pose
    A[o2:o3, o2:o3], B[o2:o3, 5:] = Ep.A, Ep.B            # felt steering angle
    A[o3:o4, o3:o4] = Am                                  # the driver's vehicle model
    A[o3:o4, o2:o3] = np.outer(Bm / i_sw, Ep.C[0])
    A[o4:, o4:] = Eq.A                                    # its output through the same lag
    A[o4:, o3:o4] = Eq.B
    C = np.zeros((9, n))
    C[:5, :n1] = Em.C
    C[5:, o3:o4] = np.eye(4)
    C[5:, o4:] -= Eq.C
    C[8, o4:] += -vehicle.vx * tau_visual * Eq.C[2]       # lateral motion relative to the lagged heading
    return LinearSystem(A, B, C, np.zeros((9, 6)))


def erlang_then(system: LinearSystem | None, n_stages: int, tau: float, K_brain: float):
    """Visual lag of n equal first-order stages (mean delay tau) in series with the inverse
    internal model; input p, outputs DESIRED_OUTPUTS. Without a model (original variant)
    T_ff = K_brain theta_d and the reference stays at 0."""
    ne = n_stages
    ni = system.n_states if system is not None else 0
    n = ne + ni
    A = np.zeros((n, n)); B = np.zeros((n, 1))
    C = np.zeros((7, n)); D = np.zeros((7, 1))
    theta_x = np.zeros(n); theta_u = 0.0
    if ne:
        k = ne / tau
        for i in range(ne):
            A[i, i] = -k
            if i:
                A[i, i - 1] = k
        B[0, 0] = k
        theta_x[ne - 1] = 1.0
    else:
        theta_u = 1.0
    C[0], D[0, 0] = theta_x, theta_u
    if system is None:
        C[1], D[1, 0] = K_brain * theta_x, K_brain * theta_u
        C[4], D[4, 0] = theta_x, theta_u
    else:
        A[ne:, ne:] = system.A
        A[ne:, :] += np.outer(system.B[:, 0], theta_x)
        B[ne:, 0] += system.B[:, 0] * theta_u
        C[1:, ne:] = system.C
        C[1:, :] += np.outer(system.D[:, 0], theta_x)
        D[1:, 0] += system.D[:, 0] * theta_u
    return LinearSystem(A, B, C, D)


class NMSDriver:
    """Configured driver: its linear blocks, gains and preview controller."""

    def __init__(self, p: dict, internal: dict, variant="nms", visual_delay="erlang",
                 desired_source="preview", road=None, intrinsic=True, reflexes=True, correction=True,
                 internal_model="full"):
        for name, value, allowed in (("variant", variant, VARIANTS),
                                     ("visual_delay", visual_delay, VISUAL_DELAYS),
                                     ("desired_source", desired_source, DESIRED_SOURCES),
                                     ("internal_model", internal_model, INTERNAL_MODELS)):
            if value not in allowed:
                raise ValueError(f"{name} must be one of {', '.join(allowed)}; got {value!r}")
        self.p, self.variant, self.visual_delay = p, variant, visual_delay
        self.desired_source = desired_source
        # switches of the 5.2.3 tests; preview_only and angle_servo have no arm feedback at all
        feedback = variant in ("nms", "original")
        intrinsic, reflexes = intrinsic and feedback, reflexes and feedback
        self.K_int = scaled(p["K_int_relax"], p["K_int_tensed"], p["u_cc"]) if intrinsic else 0.0
        self.B_int = scaled(p["B_int_relax"], p["B_int_tensed"], p["u_cc"]) if intrinsic else 0.0
        self.K_p = scaled(p["K_p_relax"], p["K_p_tensed"], p["u_spin"]) if reflexes else 0.0
        self.K_v = scaled(p["K_v_relax"], p["K_v_tensed"], p["u_spin"]) if reflexes else 0.0
        self.K_gto = p["K_gto"] if reflexes else 0.0
        self.correction = correction and variant == "nms"
        # T_cocontraction of eq. (25) for e = 1 (the cost applies the time factor e)
        self.T_cocontraction = scaled(p["K_int_relax"], p["K_int_tensed"], p["u_cc"]) / 1.8
        arm_params = {k: p[k] for k in ("J_arm", "K_cont", "B_cont", "f_act", "beta_act")}
        self.plant_model = arm_steering_vehicle(**arm_params, **internal)
        im = None if variant == "original" else \
            make_internal_model(internal_model, self.plant_model, p["f_butterworth"], internal)
        n_stages = int(round(p["n_visual_stages"]))
        self.perception = None
        if visual_delay == "smith" and desired_source == "preview":
            # the delay sits on the perception; the command passes only the short felt lag
            self.perception = smith_perception(BicycleVehicle(tyre_model="linear", **internal), internal["i_sw"],
                                               n_stages, p["tau_visual"], p["tau_proprio"])
            self.desired_path = erlang_then(im, n_stages, p["tau_proprio"], p["K_brain_original"])
        else:
            self.desired_path = erlang_then(im, n_stages if visual_delay == "erlang" else 0, p["tau_visual"],
                                            p["K_brain_original"])
        self.arm = arm_system(**arm_params, K_int=self.K_int, B_int=self.B_int)
        self.preview = None
        if desired_source == "preview":
            if road is None:
                raise ValueError("a preview driver needs a road")
            veh = BicycleVehicle(tyre_model="linear", **internal)
            self.preview = PreviewController(veh, internal["i_sw"], p["T_prev"], p["P_y"],
                                             p["P_psi"], road)

    # -- algebraic pieces shared by the stepper and the monolithic reference ------------
    def desired_sw_angle(self, X, Y, psi, vy, r, sw, perceived=None):
        """Preview output p from the measured pose, or with the Smith predictor from the
        perceived pose advanced by the model's motion over the visual lag."""
        if self.perception is not None:
            Xp, Yp, psi_p, vy_p, r_p, d_vy, d_r, d_psi, d_y = perceived
            c, s = math.cos(psi_p), math.sin(psi_p)
            d_x = self.preview.vx * self.p["tau_visual"]
            X, Y = Xp + d_x * c - d_y * s, Yp + d_x * s + d_y * c
            psi, vy, r = psi_p + d_psi, vy_p + d_vy, r_p + d_r
        return self.preview.desired_sw_angle(X, Y, psi, vy, r, sw)

    def spindle_torque(self, e_th_delayed, e_w_delayed):
        return -(self.K_p * e_th_delayed + self.K_v * e_w_delayed)

    def gto_torque(self, T_m_delayed):
        return -self.K_gto * T_m_delayed

    def correction_torque(self, e_delayed, e_rate_delayed, e_integral):
        if not self.correction:
            return 0.0
        p = self.p
        return p["P_corr"] * e_delayed + p["I_corr"] * e_integral + p["D_corr"] * e_rate_delayed

    def brain_command(self, T_ff, T_corr):
        return torque_limiter(T_ff + T_corr, self.p["T_limit"])

    def servo_torque(self, T_hand_exp, th_sw_exp, w_sw_exp, th_sw, w_sw):
        p = self.p
        return T_hand_exp + p["K_servo"] * (th_sw_exp - th_sw) + p["B_servo"] * (w_sw_exp - w_sw)


class DriverStepper:
    """Advances an NMSDriver over fixed macro steps h (the FMU's do_step).

    Inputs arrive sampled at t_k. Held inputs are extrapolated linearly from the last
    two samples inside the step, delayed signals are interpolated from their history,
    and every linear block is advanced exactly (lti.RampHoldDiscretisation): interpretation H1.
    The spindle torque is linear in the delayed errors, so the torque itself is delayed.
    """

    OUTPUTS = tuple(OUTPUTS)
    # The samples a step extrapolates from (with h_last, their spacing): the preview output, the
    # wheel angle and rate, the Smith predictor's pose. The FMU's internal substeps of a long
    # communication step set them back to the communication point's.
    SAMPLES = ("prev_p", "prev_sw", "prev_pose")

    def __init__(self, driver: NMSDriver, h: float):
        self.d, self.h = driver, h
        self.h_last = h                   # spacing of the last two input samples (slopes)
        p = driver.p
        self._discretise(h)
        n = driver.desired_path.n_states
        self.zd_u = np.zeros(n + 2)       # desired-path states, then its input p and slope for the step
        self.xa = [0.0] * 4
        self.yd = (driver.desired_path.C @ np.zeros(n)).tolist()   # desired-path outputs at t_k
        self.visual = DelayLine(p["tau_visual"], h) if driver.visual_delay == "transport" else None
        if driver.perception is not None:
            self.zp = [0.0] * driver.perception.n_states
            self.perceived = [0.0] * driver.perception.C.shape[0]      # no feedthrough: C zp at t_k
            self.prev_pose = None
        self.spindle = DelayLine(p["tau_spin"], h)
        self.gto = DelayLine(p["tau_gto"], h) if driver.K_gto else None
        self.corr_e = DelayLine(p["tau_corr"], h)
        self.corr_rate = DelayLine(p["tau_corr"], h) if p["D_corr"] else None
        self.e_integral = 0.0
        self.T_brain = 0.0
        self.prev_p = None
        self.prev_sw = None
        self.clip_count = 0.0
        self.out = dict.fromkeys(self.OUTPUTS, 0.0)
        self.out["T_cocontraction"] = driver.T_cocontraction

    def _discretise(self, h):
        d = self.d
        self.desired = RampHoldDiscretisation(d.desired_path, h)
        self.arm = RampHoldDiscretisation(d.arm, h)
        if d.perception is not None:
            self.perceive = RampHoldDiscretisation(d.perception, h)

    def retime(self, h: float):
        """Continue with communication step h: the linear blocks are discretised anew, the
        delayed signals' histories resampled; states and input samples carry over."""
        self._discretise(h)
        for name in ("visual", "spindle", "gto", "corr_e", "corr_rate"):
            line = getattr(self, name)
            if line is not None:
                setattr(self, name, line.resampled(h))
        self.h = h

    def step(self, t, sw, sw_rate, X, Y, psi, vy, r, command):
        d, h, h_last = self.d, self.h, self.h_last
        self.h_last = h
        out = self.out
        # 1. the desired angle source, sampled at t_k
        if d.perception is not None:
            perceived = self.perceived
            pose = [X, Y, psi, vy, r, sw]
            slope = [0.0] * 6 if self.prev_pose is None else [(a - b) / h_last for a, b in zip(pose, self.prev_pose)]
            self.prev_pose = pose
            zp = self.perceive.advance(self.zp + pose + slope)
            n = len(self.zp)
            self.zp, self.perceived = zp[:n], zp[n:]
            p_k = d.desired_sw_angle(X, Y, psi, vy, r, sw, perceived)
        elif d.preview:
            p_k = d.desired_sw_angle(X, Y, psi, vy, r, sw)
        else:
            p_k = command
        if self.visual is not None:
            p0, p1 = self.visual.push(p_k)
            dp = (p1 - p0) / h
        else:
            p0 = p_k
            dp = 0.0 if self.prev_p is None else (p_k - self.prev_p) / h_last
        self.prev_p = p_k
        # 2. visual lag + inverse internal model, exact over the step: states and outputs at t_k+1
        yd0 = self.yd
        zd_u = self.zd_u
        zd_u[-2] = p0
        zd_u[-1] = dp
        yd1 = self.yd = self.desired.advance_in_place(zd_u)
        out["sw_angle_desired"], out["T_feedforward"], out["preview_angle"] = yd1[0], yd1[1], p_k
        # 3. held plant measurements, extrapolated
        if self.prev_sw is None:
            dsw = dsw_rate = 0.0
        else:
            dsw, dsw_rate = (sw - self.prev_sw[0]) / h_last, (sw_rate - self.prev_sw[1]) / h_last
        self.prev_sw = (sw, sw_rate)
        sw1, sw_rate1 = sw + dsw * h, sw_rate + dsw_rate * h
        if d.variant == "angle_servo":
            out["T_hand"] = out["T_muscle"] = d.servo_torque(yd1[6], yd1[4], yd1[5], sw1, sw_rate1)
            return out
        # 4. neural signals: push the values at t_k, read them tau back from t_k and t_{k+1}
        xa = self.xa
        reflex0, reflex1 = self.spindle.push(d.spindle_torque(xa[2] - yd0[2], xa[3] - yd0[3]))
        if self.gto is not None:
            gto0, gto1 = self.gto.push(d.gto_torque(xa[0]))
            reflex0 += gto0
            reflex1 += gto1
        # 5. correction torque and limited brain command at t_{k+1}
        e0, e1 = self.corr_e.push(yd0[4] - sw)
        self.e_integral += 0.5 * h * (e0 + e1)
        e_rate1 = self.corr_rate.push(yd0[5] - sw_rate)[1] if self.corr_rate is not None else 0.0
        T_corr1 = d.correction_torque(e1, e_rate1, self.e_integral)
        T_ff1 = yd1[1]
        T_brain1 = d.brain_command(T_ff1, T_corr1)
        if T_brain1 != T_ff1 + T_corr1:
            self.clip_count += 1.0
        # 6. arm block, exact over the step with all inputs linear in time: states and outputs at t_k+1
        u0 = self.T_brain + reflex0
        ref0, ref_rate0 = yd0[2], yd0[3]
        xa = self.arm.advance(xa + [u0, sw, sw_rate, ref0, ref_rate0, (T_brain1 + reflex1 - u0) / h, dsw, dsw_rate,
                                    (yd1[2] - ref0) / h, (yd1[3] - ref_rate0) / h])
        self.xa = xa[:4]
        self.T_brain = T_brain1
        out["T_hand"], out["T_intrinsic"], out["T_muscle"], out["arm_angle"] = xa[4:8]
        out["T_brain"], out["T_reflex"], out["T_correction"] = T_brain1, reflex1, T_corr1
        out["limiter_clip_count"] = self.clip_count
        return out
