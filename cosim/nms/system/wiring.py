"""The NMS system's wiring, in one place: which FMU each instance is, what connects to what
(thesis Fig. 14), the vehicle ports a swapped-in vehicle must offer, how experiment inputs reach
the FMUs (the front-axle force's rack path, interpretation D4), the driver's copy of the plant
parameters (D8) and the road the driver follows. The FMU system (run.py) and the monolithic
reference (reference.py) both read it.
"""
from __future__ import annotations

from pathlib import Path

from nms_models.parameters import INTERNAL_MODEL_COPY, STEERING, VEHICLE
from nms_models.driver import driver_road
from nms_models.internal_model import eps_about_centre

from ...master import Connection
from nms_models.signals import make_shape

INSTANCES = ("driver", "steering", "vehicle")
MODEL_OF = {"driver": "DriverNMS", "steering": "SteeringSystem", "vehicle": "VehicleBicycle"}
SIGNAL_SOURCE = "SignalSource"      # the FMU of an [[input]] in an SSP (ssp_export.py)

CONNECTIONS = (
    Connection(("steering", "sw_angle"), ("driver", "sw_angle")),
    Connection(("steering", "sw_rate"), ("driver", "sw_rate")),
    Connection(("vehicle", "X"), ("driver", "veh_X")),
    Connection(("vehicle", "Y"), ("driver", "veh_Y")),
    Connection(("vehicle", "psi"), ("driver", "veh_psi")),
    Connection(("vehicle", "vy"), ("driver", "veh_vy")),
    Connection(("vehicle", "yaw_rate"), ("driver", "veh_yaw_rate")),
    Connection(("driver", "T_hand"), ("steering", "T_hand")),
    Connection(("vehicle", "Fy_front"), ("steering", "Fy_front")),
    Connection(("steering", "delta_front"), ("vehicle", "delta_front")),
)

# Every port of the canonical vehicle: the recorder, metrics and plots use them all, so a
# swapped-in vehicle FMU must map each (interpretations, FMU ports).
VEHICLE_INPUTS = ("delta_front", "F_dist_front")
VEHICLE_OUTPUTS = ("Fy_front", "alpha_front", "X", "Y", "psi", "yaw_rate", "vy", "ay")
# Their SI units (ISO 8855 axes), and the ports whose sign SAE J670 axes (y right, z down) flip.
VEHICLE_UNITS = {"delta_front": "rad", "F_dist_front": "N", "Fy_front": "N", "alpha_front": "rad", "X": "m",
                 "Y": "m", "psi": "rad", "yaw_rate": "rad/s", "vy": "m/s", "ay": "m/s2"}
SAE_FLIPPED = tuple(p for p in VEHICLE_UNITS if p != "X")


def fmu_path(fmu_dir: Path, instance: str) -> Path:
    return Path(fmu_dir) / f"{MODEL_OF[instance]}.fmu"


def start_values(parameters: dict, internal_model_copy: str, road: str) -> dict:
    """instance -> FMU start values: the scenario's parameter values, the road given to the
    driver, and with an 'adapted' driver (D8) its im_* copy of every plant value set."""
    values = {name: dict(parameters.get(name, {})) for name in INSTANCES}
    values["driver"].setdefault("road", road)
    if values["steering"].get("steering_model") == "eps":
        # the EPS reads its boost curve at the vehicle's (constant) speed; an adapted driver
        # knows it linearised about the centre (nms_models/internal_model.eps_about_centre)
        values["steering"].setdefault("v_boost", values["vehicle"].get("vx", VEHICLE["vx"].value))
        if internal_model_copy == "adapted":
            for key, value in eps_about_centre(values["steering"]).items():
                values["driver"].setdefault(f"im_{key}", value)
    if internal_model_copy == "adapted":
        for inst in ("vehicle", "steering"):
            for key, value in values[inst].items():
                if key in INTERNAL_MODEL_COPY:
                    values["driver"].setdefault(f"im_{key}", value)
    return values


def route_inputs(inputs: list, steering_values: dict) -> list:
    """(instance, port, signal, gain) for each experiment input (input_routes)."""
    signals = [make_shape(spec["shape"], spec["fields"]) for spec in inputs]
    return [(inst, port, signals[i], gain) for i, inst, port, gain in input_routes(inputs, steering_values)]


def input_routes(inputs: list, steering_values: dict) -> list:
    """(index of the input, instance, port, gain) for each route of an experiment input: the
    front-axle force (D4) reaches the rack as F / e ('rack'), the body at the front axle
    ('body'), or both."""
    e = float(steering_values.get("e", STEERING["e"].value))
    routes = []
    for i, spec in enumerate(inputs):
        if spec["target"] == "front_axle_force":
            if spec["path"] in ("rack", "both"):
                routes.append((i, "steering", "F_rack_dist", 1.0 / e))
            if spec["path"] in ("body", "both"):
                routes.append((i, "vehicle", "F_dist_front", 1.0))
        else:
            inst, _, port = spec["target"].partition(".")
            routes.append((i, inst, port, 1.0))
    return routes


def road_of(driver_values: dict):
    """(road, cones, follows_road): the driver's road (metrics measure against it) and whether
    the driver steers along it (False when it follows an imposed angle)."""
    road, cones = driver_road(driver_values)
    return road, cones, follows_road(driver_values)


def follows_road(driver_values: dict) -> bool:
    """Whether the driver steers along its road (preview), not an imposed angle (input)."""
    return driver_values.get("desired_source", "preview") == "preview"
