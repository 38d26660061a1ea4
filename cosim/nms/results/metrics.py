"""Run metrics and the costs of thesis eq. (22)-(25) as interpreted in D9 (docs/interpretations.md)."""
from __future__ import annotations

import math

import numpy as np

from nms_models import parameters
from nms_models.vehicle import STANDARD_GRAVITY as G     # ay in g: max_abs_ay_g, the plots

from ...runner.summary import Status

from .cones import cone_positions, cone_sites, cone_strikes

COSTS = ("P", "MW", "PW", "TOT")        # the costs normalised() gives, in the thesis' order


def cocontraction_time_factor(T_hand: np.ndarray) -> float:
    """Section 6.5: fraction of time in which |T_hand| has a positive derivative."""
    d = np.diff(np.abs(T_hand))
    return float(np.mean(d > 0)) if len(d) else 0.0


def lateral_error(data: dict, road) -> np.ndarray:
    return data["vehicle.Y"] - road.y_at(data["vehicle.X"])


def body_of(driver_values: dict | None) -> tuple[float, float]:
    """(length, width) of the vehicle body: the driver's vehicle_length and vehicle_width the
    run used (its parameter values), Table defaults for what they lack."""
    v = driver_values or {}
    return (float(v.get("vehicle_length", parameters.PREVIEW["vehicle_length"].value)),
            float(v.get("vehicle_width", parameters.PREVIEW["vehicle_width"].value)))


def strikes(data: dict, cones, driver_values: dict | None = None):
    """The cones of the lanes `cones` (road.iso3888_1) struck along the recorded path
    (cosim/nms/results/cones.py), with the body of the driver's parameter values."""
    length, width = body_of(driver_values)
    return cone_strikes(data["vehicle.X"], data["vehicle.Y"], data["vehicle.psi"], cone_positions(cones),
                        length, width)


def iso3888_1_reason(hit, cones, body: tuple[float, float], max_lateral_error: float) -> str:
    """The ISO 3888-1 verdict in words: which cones the body struck, and why that fails."""
    size = f"{body[0]:g} m x {body[1]:g} m body"
    total = len(cone_positions(cones))
    if not hit.count:
        return f"pass: the {size} struck none of the {total} cones"
    where = ", ".join(f"{n} on lane {lane}'s {side} edge" for lane, side, n in cone_sites(cones, hit.indices))
    return (f"fail: the {size} struck {hit.count} of the {total} cones ({where}); the path leaves the road's "
            f"centre line by up to {max_lateral_error:.2f} m and a pass strikes none (docs/results.md)")


def compute(data: dict, road, status: str, e_setting, amplitude_window=None, cones=(), driver_values=None,
            follows_road: bool = True) -> dict:
    """Summary metrics; costs only for a run that completed (interpretation D9). With the lanes
    of an ISO 3888-1 road (`cones`), the cones struck and the verdict, with the body of the
    driver's parameter values (`driver_values`: vehicle_length, vehicle_width). A driver that
    follows an imposed angle (follows_road False: the steering-robot tests, the thesis' step
    and rack tests) gets no max_abs_lateral_error_m, J_P or cones: the car was never meant to keep to a road."""
    y_err = lateral_error(data, road) if follows_road else None
    m = {"max_abs_lateral_error_m": float(np.max(np.abs(y_err)))} if follows_road else {}
    m.update({
        "max_abs_ay_g": float(np.max(np.abs(data["vehicle.ay"])) / G),
        "max_abs_T_hand_Nm": float(np.max(np.abs(data["driver.T_hand"]))),
        "final_sw_angle_rad": float(data["steering.sw_angle"][-1]),
        "limiter_clipped_samples": int(data["driver.limiter_clip_count"][-1]),
    })
    if amplitude_window:
        window = data["time"] >= data["time"][-1] - amplitude_window
        for key, col in (("T_hand_amplitude_Nm", "driver.T_hand"), ("sw_angle_amplitude_rad", "steering.sw_angle")):
            x = data[col][window]
            m[key] = float((x.max() - x.min()) / 2)
    if cones and follows_road:
        # Also for a run that is not ok: a partial run is judged over what was recorded (its
        # summary says "partial": true); a cone struck before it ended is struck all the same.
        hit = strikes(data, cones, driver_values)
        m["cones_struck"] = hit.count
        m["iso3888_1"] = "pass" if hit.count == 0 else "fail"
        m["iso3888_1_reason"] = iso3888_1_reason(hit, cones, body_of(driver_values), m["max_abs_lateral_error_m"])
    if status != Status.OK:
        return m
    e = cocontraction_time_factor(data["driver.T_hand"]) if e_setting == "measured" else float(e_setting)
    m["cocontraction_time_factor_e"] = e
    if follows_road:
        m["J_P"] = float(np.mean(y_err ** 2))                                                # eq. 22a
    m["J_MW"] = float(np.mean((data["driver.T_brain"] + data["driver.T_reflex"]) ** 2))       # eq. 23a
    Tm, Tcc = data["driver.T_muscle"], data["driver.T_cocontraction"]
    m["J_PW"] = float(np.mean((Tm + e * Tcc) ** 2))                                         # eq. 24a, 25
    # J_PW for any e: mean(Tm^2) + 2 e mean(Tm Tcc) + e^2 mean(Tcc^2), see normalised()
    m["J_PW_terms"] = [float(np.mean(Tm * Tm)), float(np.mean(Tm * Tcc)), float(np.mean(Tcc * Tcc))]
    return m


def normalised(m: dict, ref: dict) -> dict:
    """P, MW, PW and TOT (eq. 22b-26): a run's mean costs over its reference run's. Both PW use
    the reference run's co-contraction time factor e, as the thesis fixes e per condition
    (Table 5); re-measuring e in every run would let its sampling noise decide PW optima. A
    reference run without any cost (no disturbance, nothing to steer) gives no ratio: NaN."""
    e = ref["cocontraction_time_factor_e"]
    a, b, c = m["J_PW_terms"]
    ra, rb, rc = ref["J_PW_terms"]
    out = {"P": _ratio(m.get("J_P", math.nan), ref.get("J_P", math.nan)), "MW": _ratio(m["J_MW"], ref["J_MW"]),
           "PW": _ratio(a + 2 * e * b + e * e * c, ra + 2 * e * rb + e * e * rc)}
    out["TOT"] = out["P"] + out["MW"] + out["PW"]
    return out


def _ratio(x: float, reference: float) -> float:
    return x / reference if reference != 0 else math.nan
