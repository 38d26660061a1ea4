"""The thesis' qualitative claims of 6.2-6.6 and chapter 7, each checked against our results.

A claim is a row of CLAIMS: an id, the thesis section, the claim in the thesis' words and
its check, which returns (verdict, detail): "holds", "does not hold" or "not comparable".
Where a claim does not hold, EXPLANATIONS (keyed by claim id) gives the reason we found
(our model, our interpretation or the thesis) and the report prints it beside the verdict.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

from ..runner.summary import Status


@dataclass(frozen=True)
class Claim:
    id: str
    section: str
    text: str
    check: Callable[[dict], tuple[str, str]]

    @property
    def explanation(self) -> str:
        return EXPLANATIONS.get(self.id, "")


def _opt(results, name, env, mood, par):
    for o in results["optima"][name]:
        if o["environment"] == env and o["mood"] == mood and o["parameter"] == par:
            return o["optimum"]
    raise KeyError((name, env, mood, par))


def _num(x):
    return x if isinstance(x, float) else None


def fmt(x):
    return f"{x:.3g}" if isinstance(x, float) else str(x)


def _cell(results, plant, par, value, env, cost):
    for r in results["table6"]:
        if (r["plant"], r["parameter"], r["value"], r["environment"]) == (plant, par, value, env):
            return r.get(cost) if r["status"] == Status.OK else None
    raise KeyError((plant, par, value, env))


def verdict(ok: bool | None, detail: str):
    return ("not comparable" if ok is None else "holds" if ok else "does not hold"), detail


def c_pw_ucc_zero(res):
    vals = {e: _opt(res, "driver", e, "PW", "u_cc") for e in ("dlc", "lane_keeping", "hf_8Hz")}
    return verdict(all(_num(v) is not None and v < 0.02 for v in vals.values()),
                   ", ".join(f"{e}: {fmt(v)}" for e, v in vals.items()))


def c_tot_ucc_zero_dlc(res):
    v = _opt(res, "driver", "dlc", "TOT", "u_cc")
    return verdict(_num(v) is not None and v < 0.02, f"optimum {fmt(v)}")


def c_uspin_hf(res):
    p_hf, p_lk = _opt(res, "driver", "hf_8Hz", "P", "u_spin"), _opt(res, "driver", "lane_keeping", "P", "u_spin")
    mw_hf = _opt(res, "driver", "hf_8Hz", "MW", "u_spin")
    ok = _num(p_hf) is not None and _num(p_lk) is not None and p_hf < p_lk and _num(mw_hf) is not None and mw_hf < 0.02
    return verdict(ok, f"P: 8 Hz {fmt(p_hf)} vs pulse {fmt(p_lk)} (thesis 0.52 vs higher); MW at 8 Hz {fmt(mw_hf)} (thesis 0)")


def c_py_lower_under_disturbance(res):
    dlc = _opt(res, "driver", "dlc", "P", "P_y")
    lk, hf = _opt(res, "driver", "lane_keeping", "P", "P_y"), _opt(res, "driver", "hf_8Hz", "P", "P_y")
    ok = all(_num(x) is not None for x in (dlc, lk, hf)) and lk < dlc and hf < dlc
    return verdict(ok, f"P-optimal P_y: lane change {fmt(dlc)}, pulse {fmt(lk)}, 8 Hz {fmt(hf)}")


def c_mw_py_zero(res):
    vals = {e: _opt(res, "driver", e, "MW", "P_y") for e in ("dlc", "lane_keeping", "hf_8Hz")}
    return verdict(all(_num(v) is not None and v < 0.05 for v in vals.values()),
                   ", ".join(f"{e}: {fmt(v)}" for e, v in vals.items()))


def c_tprev(res):
    p, pw = _opt(res, "driver", "dlc", "P", "T_prev"), _opt(res, "driver", "dlc", "PW", "T_prev")
    return verdict(_num(p) is not None and _num(pw) is not None and p > pw,
                   f"lane change: P-optimal {fmt(p)} s, PW-optimal {fmt(pw)} s")


def c_assist_max(res):
    vals = [o for o in res["optima"]["steering"] if o["parameter"] == "K_assist"]
    at_max = sum(1 for o in vals if _num(o["optimum"]) is not None and o["optimum"] > 9.5)
    return verdict(at_max >= len(vals) / 2, f"{at_max} of {len(vals)} optima at the upper bound")


def c_assist_pw_dlc80(res):
    v = _opt(res, "steering", "dlc_80", "PW", "K_assist")
    return verdict(_num(v) is not None and v < 0.5, f"PW-optimal K_assist at 80 km/h: {fmt(v)} (thesis 0)")


def c_damping_pw_zero(res):
    vals = {e: _opt(res, "steering", e, "PW", "b_sw") for e in ("dlc_20", "dlc_80")}
    return verdict(all(_num(v) is not None and v < 0.05 for v in vals.values()),      # 5 % of the range
                   ", ".join(f"{e}: {fmt(v)}" for e, v in vals.items()))


def c_damping_disturbed(res):
    vals = {e: _opt(res, "steering", e, "P", "b_sw") for e in ("lane_keeping_20", "lane_keeping_80")}
    return verdict(all(_num(v) is not None and v > 0.05 for v in vals.values()),
                   "P-optimal b_sw: " + ", ".join(f"{e}: {fmt(v)}" for e, v in vals.items()))


def c_ratio(res):
    d20, d80 = _opt(res, "steering", "dlc_20", "PW", "i_sw"), _opt(res, "steering", "dlc_80", "PW", "i_sw")
    ok = _num(d20) is not None and _num(d80) is not None and d20 < d80
    return verdict(ok, f"PW-optimal i_sw: 20 km/h {fmt(d20)}, 80 km/h {fmt(d80)}")


def c_table_best_p(res):
    p_py = _cell(res, "linear_perfect_im", "P_y", 2.2, "lane_change", "P")
    p_ucc = _cell(res, "linear_perfect_im", "u_cc", 1.0, "disturbance", "P")
    ok = p_py is not None and p_py < 1 and p_ucc is not None and p_ucc < 0.1
    return verdict(ok, f"P at P_y 2.2 (lane change) {fmt(p_py)}; P at u_cc 1 (disturbance) {fmt(p_ucc)}")


def c_table_low_mw(res):
    mw = _cell(res, "linear_perfect_im", "P_y", 1.0, "lane_change", "MW")
    return verdict(mw is not None and mw < 1, f"MW at P_y 1.0 in the lane change: {fmt(mw)}")


def c_runs(key, better_than=None, status=None):
    def check(res):
        runs = res["runs"]
        if status is not None:
            return verdict(runs[key]["status"] == status, f"status {runs[key]['status']}")
        a, b = runs[key], runs[better_than]
        if a["status"] != Status.OK or b["status"] != Status.OK:
            return verdict(False, f"{key}: {a['status']}, {better_than}: {b['status']}")
        ja, jb = a["metrics"]["J_P"], b["metrics"]["J_P"]
        return verdict(ja < jb, f"J_P {ja:.3g} vs {jb:.3g} m^2")
    return check


def c_lane_keeping(res):
    d = {k: res["runs"][f"lane_keeping_{k}"]["metrics"]["max_abs_lateral_error_m"]
         for k in ("preview_only", "relaxed", "cocontracted")}
    ok = d["preview_only"] > d["relaxed"] > d["cocontracted"]
    return verdict(ok, "drift " + ", ".join(f"{k} {100 * v:.1f} cm" for k, v in d.items()) + " (thesis 38 / 8 / ~0)")


CLAIMS = [
    Claim("lane_keeping_drift_order", "6.2", "Lane keeping under 5000 N: preview only drifts most, the relaxed NMS driver less, "
          "full co-contraction almost not at all", c_lane_keeping),
    Claim("pacejka_tracks_better", "6.3", "Non-linear tyres give better path tracking than the linear ones in the lane change",
          c_runs("dlc_80_pacejka", "dlc_80")),
    Claim("front_half_tracks_worse", "6.3", "An understeering car (front stiffness x0.5, unknown to the driver) tracks worse",
          c_runs("dlc_80", "dlc_80_front_half")),
    Claim("rear_sixth_uncontrollable", "6.3", "Rear stiffness at one sixth of the front: the car becomes uncontrollable",
          c_runs("dlc_80_rear_sixth", status=Status.UNCONTROLLABLE)),
    Claim("im_second_order_beats_full", "6.4", "The 2nd-order internal model outperforms the full one in the lane change",
          c_runs("dlc_80_im_second_order", "dlc_80")),
    Claim("im_zeroth_order_fails", "6.4", "The 0th-order internal model cannot complete the lane change",
          c_runs("dlc_80_im_zeroth_order", status=Status.UNCONTROLLABLE)),
    Claim("best_p_high_gain_cocontraction", "6.5", "Best performance with a high lateral-error gain and with maximum co-contraction", c_table_best_p),
    Claim("low_mw_low_gains", "6.5", "Lowest mental workload when the preview gains are low", c_table_low_mw),
    Claim("pw_ucc_zero", "6.6", "Optimal u_cc for PW is 0 in all environments", c_pw_ucc_zero),
    Claim("tot_ucc_zero_dlc", "6.6", "Optimal u_cc for TOT is 0 in the lane change", c_tot_ucc_zero_dlc),
    Claim("uspin_lower_at_8hz", "6.6", "Under the 8 Hz disturbance the spindle gain is lowered: u_spin optimum 0 for MW and "
          "0.52 for P, below its optimum under the 5000 N pulse", c_uspin_hf),
    Claim("py_lower_under_disturbance", "6.6", "Disturbances need a lower lateral-error gain than the lane change (P)", c_py_lower_under_disturbance),
    Claim("mw_py_zero", "6.6", "The mental workload is lowest with no lateral-error gain at all", c_mw_py_zero),
    Claim("tprev_p_vs_pw", "6.6", "In the lane change looking far ahead helps P, PW prefers a short look-ahead", c_tprev),
    Claim("assist_max_beneficial", "7", "The maximum assist gain is beneficial in almost all cases", c_assist_max),
    Claim("assist_pw_dlc80_lowest", "7", "In the lane change at 80 km/h, PW wants the lowest assist gain", c_assist_pw_dlc80),
    Claim("damping_pw_zero", "7", "Without disturbance the PW-optimal steering-wheel damping is 0", c_damping_pw_zero),
    Claim("damping_disturbed", "7", "In the disturbed cases damping is desired", c_damping_disturbed),
    Claim("ratio_lower_at_20", "7", "The lane change at 20 km/h prefers a lower steering ratio than at 80 km/h", c_ratio),
]

# Reasons found for claims that do not hold here, by claim id (shown in the report).
EXPLANATIONS = {
    "im_second_order_beats_full":
        "ours: fitted to the Bode magnitude of the full inverse (K = 0.93, B = 0.21, J = 0.40) the "
        "2nd-order model leaves the 2.17 Hz activation lag and the arm inertia uncompensated; with the "
        "0.16 s lag inside the visual loop the driver loses the car. The thesis does not give its fit.",
    "py_lower_under_disturbance":
        "our model: under the 5000 N pulse P keeps improving up to P_y = 12 rad/m (measured), the small "
        "commands never saturate the limiter; the lane change fails near 12 rad/m through limiter "
        "saturation. Within the bounds [0, 4] both optima sit at the upper bound.",
}


def evaluate(results: dict) -> list[tuple[Claim, str, str]]:
    """(claim, verdict, detail) for every claim; a claim whose results are missing is not comparable."""
    out = []
    for claim in CLAIMS:
        try:
            verdict_, detail = claim.check(results)
        except KeyError as err:
            verdict_, detail = "not comparable", f"missing result {err}"
        out.append((claim, verdict_, detail))
    return out
