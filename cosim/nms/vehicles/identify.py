"""`cosim identify`: the equivalent linear bicycle of a vehicle FMU, and the plausibility probe
of its mapping (docs/interpretations.md, C7).

The vehicle FMU runs alone, open loop, at its own speed, the road-wheel angle imposed (an
ideal steering robot at the road wheels), twice:

    probe       1 s straight, then a smooth 1 mrad steer held for 4 s. The speed is dX/dt of
                the straight second. The steady turn must satisfy what any vehicle does, in
                whatever units the mapping turns into ours: psi' = r, ay = vx r, Y' = vx sin psi
                + vy cos psi, a left steer turns left (ISO 8855) with a yaw-rate gain a road
                vehicle can have, and front force and slip have the turn's sign. A mapping
                wrong in sign or scale fails one of these, named with its port.
    manoeuvres  a step steer to about 0.1 g (1 m/s2, scaled by the probe's gain: the linear
                range), a logarithmic sine sweep 0.2-3 Hz of the same amplitude, and a 500 N
                side-force step at the front axle (it fixes the mass: steer alone determines
                the bicycle only up to a common scale of forces and masses).

The fit: least squares of yaw rate and lateral acceleration, each scaled by its spread, of the
linear bicycle (nms_models.vehicle.lateral_state_space, discretised exactly for inputs linear
between samples) over C_f, C_r, m, Iz, a, b (logarithms: all positive), those stated in
[vehicle.known] held fixed. Fit quality: the variance accounted for, VAF = 1 - var(y - y_fit) /
var(y), per output over the sine sweep, the band in which the driver steers. The driver's
internal model then believes im_vx (measured), im_m, ... (fitted).

Results are cached by the swap's key (FMU bytes, mapping, start values, axes, known values)
and this code, in the folder the caller gives, by default identified/ in the run cache's folder.
"""
from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from nms_models import vehicle as vehicle_model
from nms_models.lti import smooth_transition
from nms_models.parameters import VEHICLE
from nms_models.vehicle import STANDARD_GRAVITY, BicycleVehicle

from ... import interrupt, resources
from ...master import FixedStepAlgorithm, Manipulator, StopRun, SystemStructure, TimeSeries, UserError
from ...master.model_description import ModelDescription, file_digest
from ...master.observers import Observer
from ...runner.outputs import json_digest, write_json, write_text
from ...runner.stopping import interruptible
from ...runner.summary import Status
from .mapping import BELIEFS, BICYCLE, VehicleSwap, load_vehicle_swap
from .units import check_mapping

STEP = 1e-3
PROBE_STEER = 1e-3                      # rad, the probe's steer: linear for any road vehicle
TARGET_AY = 1.0                         # m/s2, the manoeuvres' steady lateral acceleration (0.1 g)
SIDE_FORCE = 500.0                      # N, the side-force step
SWEEP = (8.0, 23.0, 0.2, 3.0)           # start, end (s), from, to (Hz)
MIN_VAF = 0.9                           # below: the bicycle does not describe the car
WHEELBASE = (1.5, 5.0)                  # m, a road vehicle's, for the gain's plausible range
GAIN_RANGE = (0.2, 2.0)                 # steady yaw-rate gain / neutral-steer gain vx / L
IDENTITY_TOLERANCE = 0.05               # relative, on psi' = r, ay = vx r, Y'
FORCE_RATIO = (0.5, 2.0)
# the port that the failing identities have in common (the others hold, so their ports are right)
BLAME = {frozenset({"psi_rate_over_yaw_rate", "ay_over_vx_yaw_rate"}): "yaw_rate",
         frozenset({"psi_rate_over_yaw_rate", "Y_rate_over_kinematics"}): "psi",
         frozenset({"psi_rate_over_yaw_rate"}): "psi", frozenset({"ay_over_vx_yaw_rate"}): "ay",
         frozenset({"Y_rate_over_kinematics"}): "Y"}
UNIT_HINTS = {"yaw_rate": "rad/s: 0.0174533 if the FMU gives deg/s", "psi": "rad: 0.0174533 if the FMU gives deg",
              "ay": f"m/s2: {STANDARD_GRAVITY:g} if the FMU gives g",
              "Y": "m: 0.001 if the FMU gives mm; Y and vy in the same axes"}
HOLDS = {"linear": "foh", "zero": "zoh"}     # the FMU's input between communication points
CODE_ID = hashlib.sha256(Path(__file__).read_bytes() + Path(vehicle_model.__file__).read_bytes()).hexdigest()[:12]


def cache_dir() -> Path:
    """The identification cache's default folder: identified/ in the run cache's."""
    return resources.default_cache_dir() / "identified"


def _cache_entry(key: str, cache: Path | None) -> Path:
    """The cache file of a swap's key, in the folder `cache` (default: cache_dir())."""
    return Path(cache if cache is not None else cache_dir()) / f"{key}-{CODE_ID}.json"


def _store(path: Path, result: dict):
    """The entry with the sha256 of what it holds: one that is not exactly what was written
    (truncated, edited, another file's bytes) is a miss and identified anew."""
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        write_json(path, {**result, "sha256": json_digest(result)})
    except OSError:
        pass                                     # an unwritable cache costs time, not results


def equivalent_bicycle(swap: VehicleSwap, fmu_sha256: str, use_cache: bool = True, cache: Path | None = None,
                       progress: bool = False) -> dict:
    """The identification of a swapped vehicle, from the cache or computed (and cached), in
    the folder `cache` (default: cache_dir()); progress: a progress line while it computes."""
    path = _cache_entry(swap.key(fmu_sha256), cache)
    if use_cache and path.is_file():
        try:
            hit = json.loads(path.read_text())
            if isinstance(hit, dict) and hit.pop("sha256", None) == json_digest(hit) \
                    and hit.get("key") == swap.key(fmu_sha256) and set(hit.get("driver", {})) == set(BELIEFS):
                return {**hit, "source": f"identified (cache {path.name})"}
        except (OSError, ValueError):
            pass                                 # a broken entry is computed anew
    with progress_line(swap, progress) as bar:
        result = identify(swap, bar)
    result["key"] = swap.key(fmu_sha256)
    _store(path, result)
    return {**result, "source": "identified"}


PROBE_SECONDS = 5.0                     # the probe's simulated time (manoeuvres(): the rest)


def progress_line(swap: VehicleSwap, show: bool = True):
    """A tqdm line over the identification's simulated seconds and its fit, on a terminal only
    (disable=None: off when stderr is not a TTY); a context manager that closes it."""
    from tqdm import tqdm
    return tqdm(total=PROBE_SECONDS + manoeuvres(1.0)[0] + 1, desc=f"identifying {swap.instance.fmu.name}",
                unit="s", bar_format="{desc}: {percentage:3.0f}%|{bar}| {elapsed}<{remaining}",
                mininterval=0.5, disable=None if show else True, leave=False)


class _Ticks(Observer):
    """Moves a progress line on by the simulated seconds of a run that starts at `offset` on it."""

    def __init__(self, bar, offset: float):
        self.bar, self.offset = bar, offset

    def observe(self, t, values):
        ahead = math.floor(self.offset + t) - self.bar.n
        if ahead >= 1:
            self.bar.update(ahead)


# -- the open-loop runs --------------------------------------------------------------------

def _drive(swap: VehicleSwap, duration: float, delta, force, bar=None, offset: float = 0.0) -> dict:
    """The vehicle FMU alone for duration, delta_front(t) and F_dist_front(t) imposed; every
    canonical output at every step (bar: a progress line, at `offset` s when this run starts)."""
    series = TimeSeries(rows=int(duration / STEP) + 2)
    system = SystemStructure({"vehicle": swap.instance}, ())
    manipulators = [Manipulator("vehicle", "delta_front", delta), Manipulator("vehicle", "F_dist_front", force)]
    observers = [series] + ([_Ticks(bar, offset)] if bar is not None else [])
    execution = interruptible(system, FixedStepAlgorithm(STEP), STEP, manipulators, observers)
    result = execution.run(until=duration)
    if result.status == Status.INTERRUPTED:
        raise interrupt.Interrupted(interrupt.STATE.pending or 2)
    if result.status != Status.OK:            # the FMU broke: a failed run (exit 4), not bad input
        raise StopRun(Status.FAILED, f"{swap.where}: the vehicle FMU failed in its identification run at "
                      f"t = {result.t_end:.3f} s: {result.message}")
    data = series.table()
    return {"t": data["time"], **{c.split(".", 1)[1]: v for c, v in data.items() if c != "time"}}


def _ramp(t0: float, amplitude: float, t1: float = math.inf, edge: float = 0.3):
    """amplitude from t0 to t1, C3 edges of `edge` seconds."""
    return lambda t: amplitude * (smooth_transition((t - t0) / edge) - smooth_transition((t - t1) / edge))


def _sweep(amplitude: float):
    """Logarithmic sine sweep over SWEEP, 1 s C3 tapers at both ends."""
    t0, t1, f0, f1 = SWEEP
    T, k = t1 - t0, f1 / f0
    c = 2 * math.pi * f0 * T / math.log(k)

    def delta(t):
        if not t0 < t < t1:
            return 0.0
        taper = smooth_transition(t - t0) * smooth_transition(t1 - t)
        return amplitude * taper * math.sin(c * (k ** ((t - t0) / T) - 1.0))
    return delta


def manoeuvres(amplitude: float):
    """(duration, delta(t), force(t)) of the identification run."""
    step_steer, sweep, side = _ramp(1.0, amplitude, 5.0), _sweep(amplitude), _ramp(24.0, SIDE_FORCE, 28.0)
    return 31.0, (lambda t: step_steer(t) + sweep(t)), side


# -- the probe -----------------------------------------------------------------------------

def probe(swap: VehicleSwap, bar=None) -> dict:
    """The probe run and its checks; UserError naming the port that fails one."""
    d = _drive(swap, PROBE_SECONDS, _ramp(1.0, PROBE_STEER), lambda t: 0.0, bar)
    t, where = d["t"], swap.where
    straight = t <= 1.0 + 1e-9
    vx = float((d["X"][straight][-1] - d["X"][0]) / t[straight][-1])
    if not 0.5 < vx < 100.0:
        raise UserError(where, "vehicle.ports.X", f"X changed at {vx:.4g} m/s driving straight, not a forward speed "
                        "of 0.5 to 100 m/s", "set the FMU's speed in [vehicle.parameters], or check X's factor (m)")
    w = t >= 4.0 - 1e-9                                  # the steady turn
    r, ay = float(np.mean(d["yaw_rate"][w])), float(np.mean(d["ay"][w]))
    span = t[w][-1] - t[w][0]
    checks = {"speed_m_s": vx}
    if not abs(r) > 0.0:
        raise UserError(where, "vehicle.ports.delta_front", "a 1 mrad steer gave no yaw rate",
                        "map delta_front to the FMU's road-wheel angle input")
    psi, vy = d["psi"][w], d["vy"][w]
    identities = {   # name: (ratio, what it is); which of them fail names the port (BLAME)
        "psi_rate_over_yaw_rate": ((d["psi"][w][-1] - d["psi"][w][0]) / span / r, "psi' / yaw_rate"),
        "ay_over_vx_yaw_rate": (ay / (vx * r), "ay / (vx yaw_rate)"),
        "Y_rate_over_kinematics": ((d["Y"][w][-1] - d["Y"][w][0]) / np.trapezoid(vx * np.sin(psi) + vy * np.cos(psi), t[w]),
                                   "Y' / (vx sin psi + vy cos psi)")}
    checks.update({k: float(v) for k, (v, _) in identities.items()})
    failed = frozenset(k for k, (v, _) in identities.items() if not abs(v - 1.0) <= IDENTITY_TOLERANCE)
    if failed:
        port = BLAME.get(failed, "psi")
        laws = ", ".join(f"{identities[k][1]} = {identities[k][0]:.4g}" for k in sorted(failed))
        raise UserError(where, f"vehicle.ports.{port}", f"in the probe's steady turn {laws}, where any vehicle has 1",
                        f"check the factor of {port} ({UNIT_HINTS[port]})")
    gain = r / PROBE_STEER
    neutral = (vx / WHEELBASE[1], vx / WHEELBASE[0])
    lo, hi = GAIN_RANGE[0] * neutral[0], GAIN_RANGE[1] * neutral[1]
    checks.update(yaw_rate_gain=gain, yaw_rate_gain_range=[lo, hi])
    if gain < 0:
        raise UserError(where, "vehicle.ports.delta_front", "a left steer (positive, ISO 8855) turned the car right",
                        'if the FMU uses SAE axes, set [vehicle] axes = "SAE" and factor -1 on its lateral and yaw ports; '
                        "else factor -1 on delta_front")
    if not lo <= gain <= hi:
        raise UserError(where, "vehicle.ports.delta_front", f"the steady yaw-rate gain is {gain:.4g} 1/s, outside the "
                        f"{lo:.3g} to {hi:.3g} 1/s of a road vehicle at {vx:.3g} m/s",
                        "check delta_front's factor (yours = factor x rad: 57.2958 if the FMU takes degrees)")
    for port in ("Fy_front", "alpha_front"):
        checks[f"{port}_steady"] = value = float(np.mean(d[port][w]))
        if not value > 0:
            raise UserError(where, f"vehicle.ports.{port}", f"is {value:.4g} in a steady left turn, where the front "
                            "axle's lateral force and slip angle are positive (ISO 8855)", f"check {port}'s factor and sign")
    return checks


# -- the fit -------------------------------------------------------------------------------

def simulate(params: dict, vx: float, u: np.ndarray, dt: float, hold: str = "linear") -> np.ndarray:
    """Yaw rate and ay of the linear bicycle from rest for inputs u (n x 2: delta, F_dist_front)
    sampled every dt, discretised exactly for inputs linear between samples (hold "linear": an
    FMU that interpolates or extrapolates its inputs) or held constant over each step ("zero":
    an FMU that holds them)."""
    from scipy.signal import cont2discrete, lfilter, ss2tf
    A, B, C, D = BicycleVehicle(vx=vx, **params).lateral_state_space()
    Ad, Bd, Cd, Dd, _ = cont2discrete((A, B, C, D), dt, method=HOLDS[hold])
    y = np.zeros((len(u), 2))
    for j in range(2):
        num, den = ss2tf(Ad, Bd, Cd, Dd, input=j)
        for i in range(2):
            y[:, i] += lfilter(num[i], den, u[:, j])
    return y


def vaf(y: np.ndarray, fit: np.ndarray) -> float:
    return float(1.0 - np.var(y - fit) / np.var(y))


def fit(t, u, y, vx: float, known: dict) -> tuple[dict, str]:
    """Least squares of the bicycle's free parameters on y (n x 2: yaw rate, ay), for either
    input hold of the FMU; (parameters, hold) of the better fit. The hold matters at the 1 %
    level: half a step of input delay is what separates a held input from an extrapolated one."""
    from scipy.optimize import least_squares
    free = [k for k in BICYCLE[1:] if k not in known]
    start = {k: VEHICLE[k].value for k in BICYCLE[1:]}
    scale = np.std(y, axis=0)
    dt = float(t[1] - t[0])
    best = None
    for hold in HOLDS:
        def residuals(x):
            params = {**start, **known, **dict(zip(free, np.exp(x)))}
            return ((simulate(params, vx, u, dt, hold) - y) / scale).ravel()

        solution = least_squares(residuals, np.log([start[k] for k in free]), method="lm", xtol=1e-12, ftol=1e-12)
        if best is None or solution.cost < best[0]:
            best = (solution.cost, {**start, **known, **dict(zip(free, map(float, np.exp(solution.x))))}, hold)
    return best[1], best[2]


def identify(swap: VehicleSwap, bar=None) -> dict:
    """Probe, manoeuvres and fit: the equivalent bicycle, its fit quality and the checks
    (bar: a progress line, progress_line())."""
    checks = probe(swap, bar)
    vx, gain = checks["speed_m_s"], checks["yaw_rate_gain"]
    amplitude = TARGET_AY / (vx * gain)                    # steady ay = vx r = vx gain delta
    duration, delta, force = manoeuvres(amplitude)
    d = _drive(swap, duration, delta, force, bar, PROBE_SECONDS)
    t = d["t"]
    u = np.column_stack([[delta(x) for x in t], [force(x) for x in t]])
    y = np.column_stack([d["yaw_rate"], d["ay"]])
    side = (t >= 24.0) & (t <= 24.3)
    if not np.mean(d["ay"][side] - d["ay"][t <= 23.9][-1]) > 0:
        raise UserError(swap.where, "vehicle.ports.F_dist_front", "a side force to the left (positive, ISO 8855) did "
                        "not push the car to the left", "check that F_dist_front maps to the lateral force input at "
                        "the front axle, with its sign (factor -1 for SAE axes)")
    if bar is not None:
        bar.set_description_str(f"fitting the bicycle to {swap.instance.fmu.name}")
    params, hold = fit(t, u, y, vx, swap.known)
    fitted = simulate(params, vx, u, float(t[1] - t[0]), hold)
    sweep = (t >= SWEEP[0]) & (t <= SWEEP[1])
    quality = {"yaw_rate": vaf(y[sweep, 0], fitted[sweep, 0]), "ay": vaf(y[sweep, 1], fitted[sweep, 1])}
    # the front axle's force and slip against the fitted bicycle's, in the step's steady turn
    w = (t >= 4.0) & (t <= 5.0)
    L = params["a"] + params["b"]
    ratios = {"Fy_front": float(np.mean(d["Fy_front"][w]) / (params["m"] * np.mean(d["ay"][w]) * params["b"] / L)),
              "alpha_front": float(np.mean(d["Fy_front"][w]) / np.mean(d["alpha_front"][w]) / params["C_f"])}
    for port, ratio in ratios.items():
        checks[f"{port}_over_bicycle"] = ratio
        if not FORCE_RATIO[0] <= ratio <= FORCE_RATIO[1]:
            law = "m ay b / L" if port == "Fy_front" else "Fy_front / C_f"
            raise UserError(swap.where, f"vehicle.ports.{port}", f"is {ratio:.4g} times the {law} of the fitted bicycle",
                            f"check {port}'s factor ({'N: 1000 if the FMU gives kN' if port == 'Fy_front' else 'rad: 0.0174533 if in deg'})")
    return {"speed": vx, "parameters": params, "fixed": sorted(swap.known), "input_hold": hold, "vaf": quality,
            "vaf_band": f"sine sweep {SWEEP[2]}-{SWEEP[3]} Hz", "vaf_all": {"yaw_rate": vaf(y[:, 0], fitted[:, 0]),
                                                                           "ay": vaf(y[:, 1], fitted[:, 1])},
            "amplitude": {"delta_rad": amplitude, "side_force_N": SIDE_FORCE}, "checks": checks,
            "driver": {f"im_{k}": (vx if k == "vx" else params[k]) for k in BICYCLE}}


# -- cosim identify --------------------------------------------------------------------------

@dataclass
class Identification:
    """What `cosim identify` found of a --vehicle file: the swap, its FMU's model description,
    the FMU's sha256 and the identification (equivalent_bicycle's result)."""
    swap: VehicleSwap
    slave: ModelDescription
    fmu_sha256: str
    result: dict

    def poor_fit(self) -> list[str]:
        """The outputs the bicycle accounts for less than MIN_VAF of."""
        return [k for k, v in self.result["vaf"].items() if v < MIN_VAF]


def identify_file(vehicle_file: str, speed: float | None = None, cache: Path | None = None,
                  progress: bool = False) -> Identification:
    """Check and identify the vehicle of a --vehicle file, at `speed` (its speed parameter set)
    or the file's own; the result is cached (in `cache`, default cache_dir()) for the runs."""
    swap = load_vehicle_swap(vehicle_file)
    slave = ModelDescription.read(swap.instance.fmu, swap.where, "vehicle.fmu")
    if speed is not None:
        if swap.speed_parameter is None:
            raise UserError("--speed", str(speed), f"{swap.where} names no FMU parameter for the speed",
                            f'add [vehicle] speed_parameter = "NAME" to {swap.where}, or set the speed there')
        if not (math.isfinite(speed) and speed > 0):
            raise UserError("--speed", str(speed), "must be a positive speed in m/s", "give e.g. --speed 22.22")
        slave.variable(swap.speed_parameter, ("parameter",), swap.where, "vehicle.speed_parameter")
        swap.instance.start_values[swap.speed_parameter] = float(speed) * swap.speed_factor
    check_mapping(swap, slave)
    for key, value in swap.instance.start_values.items():
        slave.check_value(key, value, swap.where, f"vehicle.parameters.{key}")
    sha = file_digest(swap.instance.fmu)
    with progress_line(swap, progress) as bar:
        result = identify(swap, bar)
    result["key"] = swap.key(sha)
    if speed is not None and abs(result["speed"] - speed) > 0.01 * speed:
        raise UserError(swap.where, "vehicle.speed_parameter", f"the FMU drove at {result['speed']:.4g} m/s with "
                        f"{swap.speed_parameter} = {speed * swap.speed_factor:g}", "name the parameter that sets the "
                        "forward speed, with its factor (yours = factor x m/s: 3.6 for km/h)")
    _store(_cache_entry(result["key"], cache), result)
    return Identification(swap, slave, sha, result)


def report(swap: VehicleSwap, slave, result: dict) -> str:
    p, unit = result["parameters"], {k: VEHICLE[k].unit for k in BICYCLE}
    hold = "linear between steps" if result["input_hold"] == "linear" else "held over each step"
    lines = [f"{slave.md.modelName} ({swap.instance.fmu.name}) at {result['speed']:.4g} m/s, its inputs {hold}",
             "", f"{'parameter':10s} {'equivalent bicycle':>20s}  {'Table 2':>10s}"]
    for k in BICYCLE[1:]:
        fixed = " (known)" if k in result["fixed"] else ""
        lines.append(f"{k:10s} {p[k]:>14.6g} {unit[k]:5s}  {VEHICLE[k].value:>10.6g}{fixed}")
    lines += ["", f"fit ({result['vaf_band']}): VAF yaw rate {result['vaf']['yaw_rate']:.5%}, "
              f"ay {result['vaf']['ay']:.5%}",
              "checks: " + ", ".join(f"{k} {v:.4g}" for k, v in result["checks"].items() if isinstance(v, float))]
    return "\n".join(lines)


def write_identified(swap: VehicleSwap, result: dict, sha: str, date: str):
    """result as the file's [identified] table, the rest of the file (comments too) kept."""
    import tomlkit
    doc = tomlkit.parse(swap.path.read_text(encoding="utf-8-sig"))
    table = tomlkit.table()
    table.add(tomlkit.comment(f"written by cosim identify on {date}: the equivalent linear bicycle of this FMU; "
                              "stale (and identified anew) once the FMU, the mapping or the parameters change"))
    for key, value in (("key", result["key"]), ("fmu_sha256", sha), ("speed", result["speed"]),
                       ("input_hold", result["input_hold"]), ("vaf_band", result["vaf_band"])):
        table[key] = value
    for name in ("vaf", "parameters", "driver"):
        sub = tomlkit.table()
        for key, value in result[name].items():
            sub[key] = value
        table[name] = sub
    doc["identified"] = table
    try:
        write_text(swap.path, tomlkit.dumps(doc))
    except OSError as err:
        raise UserError(swap.where, "identified", f"cannot write the identified values: {err.strerror}",
                        "make the file writable, or run with --no-write and copy them into [driver]") from None
