"""The steering systems: the thesis' linear one (wheel, column, rack, power assist and ratio,
eq. 16-20 made consistent, interpretation D2) and, beside it, an electric power steering (EPS).

Linear (steering_model = "linear", the default):

    J_s th''  = T_hand - T_s - b_sw th'                                   (16)
    T_s       = k_s (th - r_swr x) + b_s (th' - r_swr x')                 (17)
    m_r x''   = r_swr (T_s + T_assist) - b_r x' - F_r,  T_assist = K_assist T_s   (18)
    F_r       = Fy_front / e + F_rack_dist                                (19)
    delta     = r_swr x / i_sw                                            (20)

States [th, th', x, x']; inputs [T_hand, Fy_front, F_rack_dist]; outputs
[sw_angle, sw_rate, delta_front, x_rack, T_column, T_assist, F_rack].

EPS (steering_model = "eps"): a torsion bar between wheel and pinion, an assist motor with its
inertia and a torque lag, a boost curve, and Dahl friction in the upper column and in the rack
(docs/equations.md, "EPS"):

    J_s th''   = T_hand - T_tb - b_sw th' - T_fc                            wheel and upper column
    T_tb       = k_s (th - r x) + b_s (th' - r x')                           torsion bar (k_s, b_s)
    m_eff x''  = r (T_tb + T_a) - b_r x' - F_r - F_fr,  m_eff = m_r + J_motor r^2    rack + motor
    T_a'       = (boost(T_tb) - T_a) / tau_assist                            motor torque lag
    T_fc'      = (T_fric_column th' - |th'| T_fc) / a_presl_column           Dahl, upper column
    F_fr'      = (F_fric_rack x' - |x'| F_fr) / x_presl_rack                 Dahl, rack and gear

r = r_swr. States [th, th', x, x', T_a, T_fc, F_fr]; inputs and outputs those of the linear
system (T_column is the torsion-bar torque, T_assist the motor's torque at the pinion).

Dahl's friction is rate-independent: it depends on the path, not on the speed along it, so the
weave's hysteresis keeps its width when the steering rate halves, where a viscous damping's
halves. It rises from 0 along a presliding stiffness T_fric / a_presl and saturates at the
Coulomb level T_fric, which is the breakaway torque: a constant torque below it moves the wheel
by -a_presl ln(1 - T / T_fric) and stops; at it the wheel slides.
"""
from __future__ import annotations

import bisect
import csv
import io
import math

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


# ------------------------------------------------------------------------------------ EPS
STEERING_MODELS = ("linear", "eps")
# RK4 substep [s]: the modes of wheel, rack and motor lie below 200 rad/s; a motor lag below
# SUBSTEP sets the substep instead. The fastest eigenvalue is the Dahl states' relaxation
# |rate| / presliding travel, which grows with the rate (eps_car's column: 1000 1/s at 200
# deg/s): a step takes as many substeps as keep it below DAHL_STEP / substep at the rates of
# the step's start, inside RK4's stability limit of 2.8 / substep with room for the rates to
# grow within the step (at a fixed substep a fast manoeuvre's rates pass the limit and diverge).
SUBSTEP = 5e-4
DAHL_STEP = 1.0
MAX_SUBSTEPS = 10000      # per macro step: beyond it the rates are a diverged run's
TORQUE_HEADER = "torsion_bar_torque_Nm"


class BoostCurveError(ValueError):
    """A boost-curve CSV that cannot be used: where in the file, what, and the fix."""

    def __init__(self, where: str, problem: str, fix: str):
        super().__init__(f"{where}: {problem}")
        self.where, self.problem, self.fix = where, problem, fix


class BoostCurve:
    """Assist torque at the pinion as a function of torsion-bar torque, at one vehicle speed:
    piecewise linear through (torques, assists), odd (boost(-T) = -boost(T)), with slope
    end_slope beyond the last point (0: the motor's limit holds)."""

    def __init__(self, torques, assists, end_slope: float = 0.0):
        self.torques, self.assists, self.end_slope = tuple(torques), tuple(assists), float(end_slope)

    @classmethod
    def parametric(cls, K_centre: float, T_knee: float, K_high: float) -> BoostCurve:
        """Gain K_centre up to |T_tb| = T_knee, K_high beyond: the shape of a boost curve's
        on-centre region and its knee."""
        return cls((0.0, T_knee), (0.0, K_centre * T_knee), K_high) if T_knee > 0 else cls((0.0,), (0.0,), K_high)

    def __call__(self, T: float) -> float:
        a = -T if T < 0.0 else T
        ts = self.torques
        if not a < ts[-1]:                 # beyond the table (or NaN, which the FMU then refuses as an output)
            y = self.assists[-1] + self.end_slope * (a - ts[-1])
        else:
            i = bisect.bisect_right(ts, a) - 1
            y = self.assists[i] + (self.assists[i + 1] - self.assists[i]) * (a - ts[i]) / (ts[i + 1] - ts[i])
        return -y if T < 0.0 else y

    def centre_gain(self) -> float:
        """d boost / d T_tb at T_tb = 0 (the EPS linearised about the centre)."""
        if len(self.torques) < 2:
            return self.end_slope
        return (self.assists[1] - self.assists[0]) / (self.torques[1] - self.torques[0])


class BoostTable:
    """A boost-curve CSV: header torsion_bar_torque_Nm then vehicle speeds in km/h, one row per
    torsion-bar torque (0 first, increasing), cells the assist torque at the pinion in Nm."""

    def __init__(self, torques, speeds_kmh, cells):
        self.torques, self.speeds_kmh, self.cells = torques, speeds_kmh, cells    # cells[row][column]

    def at_speed(self, speed: float) -> BoostCurve:
        """The curve at a vehicle speed [m/s], interpolated linearly between the speed columns;
        one column applies at every speed. ValueError outside the columns' speeds."""
        kmh, speeds = speed * 3.6, self.speeds_kmh
        if len(speeds) == 1:
            return BoostCurve(self.torques, [row[0] for row in self.cells])
        if not speeds[0] - 1e-9 <= kmh <= speeds[-1] + 1e-9:
            raise ValueError(f"the boost curve covers {speeds[0]:g}-{speeds[-1]:g} km/h, not the vehicle's "
                             f"{kmh:g} km/h")
        j = min(max(bisect.bisect_right(speeds, kmh) - 1, 0), len(speeds) - 2)
        w = min(max((kmh - speeds[j]) / (speeds[j + 1] - speeds[j]), 0.0), 1.0)
        return BoostCurve(self.torques, [row[j] + w * (row[j + 1] - row[j]) for row in self.cells])


def read_boost_table(path) -> BoostTable:
    """A boost-curve CSV, checked: BoostCurveError naming the line or cell, the problem and the fix."""
    fix_layout = (f"write a header {TORQUE_HEADER},<speed km/h>,... and one row per torsion-bar torque "
                  "from 0 Nm upwards (docs/scenarios.md)")
    try:
        text = open(path, "rb").read().decode("utf-8-sig")
    except UnicodeDecodeError:
        raise BoostCurveError("the file", "is not UTF-8 text", fix_layout) from None
    rows = [r for r in csv.reader(io.StringIO(text)) if any(cell.strip() for cell in r)]
    if len(rows) < 3:
        raise BoostCurveError("the file", f"has {len(rows)} non-empty lines; it needs a header and at least two rows",
                              fix_layout)
    header = [h.strip() for h in rows[0]]
    if header[0] != TORQUE_HEADER:
        raise BoostCurveError("line 1, column 1", f"{header[0]!r} is not {TORQUE_HEADER!r} (torque in Nm)",
                              f"name the first column {TORQUE_HEADER} and give the torques in Nm")
    if len(header) < 2:
        raise BoostCurveError("line 1", "has no speed column", fix_layout)
    speeds = [_speed_kmh(cell, col) for col, cell in enumerate(header[1:], start=2)]
    for col in range(1, len(speeds)):
        if speeds[col] <= speeds[col - 1]:
            raise BoostCurveError(f"line 1, column {col + 2}", f"{speeds[col]:g} km/h after {speeds[col - 1]:g} km/h",
                                  "give the speed columns in increasing order")
    torques, cells = [], []
    for line, row in enumerate(rows[1:], start=2):
        if len(row) != len(header):
            raise BoostCurveError(f"line {line}", f"{len(row)} cells where the header has {len(header)}", fix_layout)
        values = [_number(cell, line, col) for col, cell in enumerate(row, start=1)]
        if torques and values[0] <= torques[-1]:
            raise BoostCurveError(f"line {line}, column 1", f"{values[0]:g} Nm after {torques[-1]:g} Nm",
                                  "give the torsion-bar torques in increasing order")
        torques.append(values[0])
        cells.append(values[1:])
    if torques[0] != 0.0 or any(c != 0.0 for c in cells[0]):
        raise BoostCurveError("line 2", "the first row is not 0 Nm of torsion-bar torque with 0 Nm of assist",
                              "start with a row 0,0,...: the curve is odd about the centre (negative torques mirror it)")
    for col in range(len(speeds)):
        for line in range(1, len(cells)):
            if cells[line][col] < cells[line - 1][col]:
                raise BoostCurveError(f"line {line + 2}, column {col + 2}",
                                      f"the assist falls from {cells[line - 1][col]:g} to {cells[line][col]:g} Nm",
                                      "give an assist that does not decrease with the torsion-bar torque (a falling "
                                      "boost curve is a negative gain)")
    return BoostTable(tuple(torques), tuple(speeds), cells)


def _speed_kmh(cell: str, col: int) -> float:
    """A header cell as a speed in km/h: '100' or '100 km/h' / '100_kmh'; other units refused."""
    text = cell.lower().replace(" ", "").replace("_", "")
    for suffix in ("km/h", "kmh", "kph"):
        if text.endswith(suffix):
            text = text[:-len(suffix)]
            break
    try:
        value = float(text)
    except ValueError:
        raise BoostCurveError(f"line 1, column {col}", f"{cell!r} is not a speed in km/h",
                              "write each speed column's header as a number of km/h, e.g. 100 or 100 km/h") from None
    if not (math.isfinite(value) and 0.0 <= value <= 400.0):
        raise BoostCurveError(f"line 1, column {col}", f"{value:g} km/h is not a speed from 0 to 400 km/h",
                              "give the vehicle speeds in km/h")
    return value


def _number(cell: str, line: int, col: int) -> float:
    try:
        value = float(cell)
    except ValueError:
        raise BoostCurveError(f"line {line}, column {col}", f"{cell.strip()!r} is not a number",
                              "give torques in Nm as plain numbers") from None
    if not math.isfinite(value) or not 0.0 <= value <= 1000.0:
        raise BoostCurveError(f"line {line}, column {col}", f"{value!r} Nm is not from 0 to 1000 Nm",
                              "give finite, non-negative torques in Nm (the curve is mirrored for negative ones)")
    return value


def boost_curve_from_parameters(values: dict) -> BoostCurve:
    """The boost curve of SteeringSystem parameter values: the CSV boost_curve at v_boost, or
    without one the parametric curve (K_assist on centre, T_boost_knee, K_boost_high)."""
    p = {**parameters.values(parameters.STEERING), **values}
    if values.get("boost_curve"):
        return read_boost_table(values["boost_curve"]).at_speed(p["v_boost"])
    return BoostCurve.parametric(p["K_assist"], p["T_boost_knee"], p["K_boost_high"])


class EpsSteering:
    """The EPS equations (module docstring) for one parameter set: derivatives and outputs."""

    n_states = 7

    def __init__(self, values: dict):
        p = {**parameters.values(parameters.STEERING), **values}
        self.boost = boost_curve_from_parameters(values)
        self.J_s, self.b_sw, self.k_s, self.b_s = p["J_s"], p["b_sw"], p["k_s"], p["b_s"]
        self.r, self.b_r, self.i_sw, self.e = p["r_swr"], p["b_r"], p["i_sw"], p["e"]
        self.m_eff = p["m_r"] + p["J_motor"] * p["r_swr"] ** 2
        self.tau = p["tau_assist"]
        self.T_fc, self.a_presl = p["T_fric_column"], p["a_presl_column"]
        self.F_fr, self.x_presl = p["F_fric_rack"], p["x_presl_rack"]

    def torsion_bar(self, x) -> float:
        return self.k_s * (x[0] - self.r * x[2]) + self.b_s * (x[1] - self.r * x[3])

    def dahl_rate(self, x) -> float:
        """The Dahl states' relaxation rate at state x [1/s] (0 without friction)."""
        column = abs(x[1]) / self.a_presl if self.T_fc else 0.0
        rack = abs(x[3]) / self.x_presl if self.F_fr else 0.0
        return column if column > rack else rack

    def derivatives(self, x, T_hand: float, Fy_front: float, F_rack_dist: float) -> list:
        th, w, _, v, T_a, T_f, F_f = x
        T_tb = self.torsion_bar(x)
        return [w,
                (T_hand - T_tb - self.b_sw * w - T_f) / self.J_s,
                v,
                (self.r * (T_tb + T_a) - self.b_r * v - Fy_front / self.e - F_rack_dist - F_f) / self.m_eff,
                (self.boost(T_tb) - T_a) / self.tau,
                (self.T_fc * w - abs(w) * T_f) / self.a_presl,
                (self.F_fr * v - abs(v) * F_f) / self.x_presl]

    def outputs(self, x, Fy_front: float, F_rack_dist: float) -> list:
        """OUTPUTS at state x."""
        return [x[0], x[1], self.r * x[2] / self.i_sw, x[2], self.torsion_bar(x), x[4],
                Fy_front / self.e + F_rack_dist]

    def delta(self, x) -> float:
        return self.r * x[2] / self.i_sw


class EpsStepper:
    """A macro step of the EPS: RK4 substeps of at most SUBSTEP, the inputs extrapolated
    linearly from their last two samples as SteeringStepper does (interpretation H1)."""

    SAMPLES = ("prev_u",)

    def __init__(self, model: EpsSteering, h: float):
        self.model = model
        self.retime(h)
        self.h_last = h
        self.x = [0.0] * model.n_states
        self.prev_u = None
        self.y = model.outputs(self.x, 0.0, 0.0)

    def retime(self, h: float):
        self.h, self.n_sub = h, max(1, math.ceil(h / min(SUBSTEP, self.model.tau) - 1e-9))   # a fast motor lag too

    def step(self, T_hand: float, Fy_front: float, F_rack_dist: float) -> list:
        prev, h_last = self.prev_u, self.h_last
        self.h_last = self.h
        u0 = (T_hand, Fy_front, F_rack_dist)
        slopes = (0.0, 0.0, 0.0) if prev is None else tuple((a - b) / h_last for a, b in zip(u0, prev))
        self.prev_u = u0
        f, x = self.model.derivatives, self.x
        n_sub, need = self.n_sub, self.h * self.model.dahl_rate(x) / DAHL_STEP
        if need > n_sub:                       # (NaN: a diverged state, refused by the FMU's output check)
            n_sub = math.ceil(min(need, MAX_SUBSTEPS))
        dt = self.h / n_sub
        T0, F0, D0 = u0
        sT, sF, sD = slopes
        half, sixth = 0.5 * dt, dt / 6.0
        for j in range(n_sub):
            s = j * dt
            m = s + half
            k1 = f(x, T0 + sT * s, F0 + sF * s, D0 + sD * s)
            k2 = f([a + half * b for a, b in zip(x, k1)], T0 + sT * m, F0 + sF * m, D0 + sD * m)
            k3 = f([a + half * b for a, b in zip(x, k2)], T0 + sT * m, F0 + sF * m, D0 + sD * m)
            s += dt
            k4 = f([a + dt * b for a, b in zip(x, k3)], T0 + sT * s, F0 + sF * s, D0 + sD * s)
            x = [a + sixth * (b1 + 2.0 * (b2 + b3) + b4) for a, b1, b2, b3, b4 in zip(x, k1, k2, k3, k4)]
        self.x = x
        self.y = self.model.outputs(x, F0 + sF * self.h, D0 + sD * self.h)
        return self.y
