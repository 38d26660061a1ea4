"""A system as data: instances (FMU, start values, port map) and the connections between them.

Instances are addressed by port names of the system's own choosing. A port map turns such
a name into the FMU's variable with an SSP-style linear transformation: for inputs
fmu = factor * port + offset, for outputs port = factor * fmu + offset. A port left out of the
map is the FMU variable of the same name.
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
    start_values: dict = field(default_factory=dict)   # FMU variable -> value, set in initialisation mode
    ports: dict = field(default_factory=dict)          # port name -> Port (identity if absent)
    where: str = "system"                              # file that defined it, for error messages

    def port(self, name: str) -> Port:
        return self.ports.get(name) or Port(name)

    def port_of_variable(self, variable: str) -> tuple[str, str]:
        """(port name, FMU variable) for an FMU variable: its mapped port, else itself."""
        return next(((port, variable) for port, p in self.ports.items() if p.variable == variable),
                    (variable, variable))


@dataclass(frozen=True)
class Connection:
    source: tuple[str, str]        # (instance, output port)
    target: tuple[str, str]        # (instance, input port)


@dataclass
class SystemStructure:
    instances: dict                # name -> Instance
    connections: tuple = ()
