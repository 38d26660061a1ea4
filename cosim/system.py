"""System structure: instances (FMU + parameters + port map) and the connections between them.

Every instance is addressed by canonical port names (SPEC section 3). A port map turns
a canonical port into the FMU's own variable with an SSP-style linear transformation:
for inputs fmu = factor * canonical + offset, for outputs canonical = factor * fmu + offset.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path


@dataclass(frozen=True)
class Port:
    variable: str
    factor: float = 1.0
    offset: float = 0.0


@dataclass
class Instance:
    name: str
    fmu: Path
    parameters: dict = field(default_factory=dict)
    ports: dict = field(default_factory=dict)      # canonical name -> Port (identity if absent)
    where: str = "scenario"                        # file that defined it, for error messages

    def port(self, canonical: str) -> Port:
        return self.ports.get(canonical) or Port(canonical)


@dataclass(frozen=True)
class Connection:
    source: tuple[str, str]        # (instance, canonical output)
    target: tuple[str, str]        # (instance, canonical input)


# Canonical wiring of driver, steering system and vehicle (thesis Fig. 14).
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

VEHICLE_INPUTS = ("delta_front", "F_dist_front")
VEHICLE_OUTPUTS = ("Fy_front", "alpha_front", "X", "Y", "psi", "yaw_rate", "vy", "ay")


@dataclass
class SystemStructure:
    instances: dict                 # name -> Instance
    connections: tuple = CONNECTIONS
