"""Thin pythonfmu base shared by the three FMU wrappers (bundled into each FMU by build_fmus.py).

Declares parameters from a parameter table (name, start value, description; units are
added to the model description by the build step), inputs and outputs, and stores
their values as plain attributes, which is how pythonfmu reads and writes them.
"""
from __future__ import annotations

from pythonfmu import Boolean, Fmi2Causality, Fmi2Slave, Fmi2Variability, Real, String
from pythonfmu.enums import Fmi2Status


class ThinSlave(Fmi2Slave):
    author = "nms-cosim"
    license = "MIT"

    def add_parameters(self, table: dict):
        for name, par in table.items():
            setattr(self, name, float(par.value))
            self.register_variable(Real(name, causality=Fmi2Causality.parameter,
                                        variability=Fmi2Variability.fixed,
                                        description=f"{par.description} [{par.unit}] ({par.source})"))

    def add_choice(self, name: str, start: str, description: str):
        setattr(self, name, start)
        self.register_variable(String(name, causality=Fmi2Causality.parameter,
                                      variability=Fmi2Variability.fixed, description=description))

    def add_switch(self, name: str, start: bool, description: str):
        setattr(self, name, start)
        self.register_variable(Boolean(name, causality=Fmi2Causality.parameter,
                                       variability=Fmi2Variability.fixed, description=description))

    def add_inputs(self, ports: dict):
        for name, description in ports.items():
            setattr(self, name, 0.0)
            self.register_variable(Real(name, causality=Fmi2Causality.input,
                                        variability=Fmi2Variability.continuous,
                                        description=description))

    def add_outputs(self, ports: dict):
        for name, description in ports.items():
            setattr(self, name, 0.0)
            self.register_variable(Real(name, causality=Fmi2Causality.output,
                                        variability=Fmi2Variability.continuous,
                                        initial=None, description=description))

    # pythonfmu calls these for every fmi2GetReal / fmi2SetReal: plain attribute access by
    # value reference instead of the per-variable getter and setter closures.
    def get_real(self, vrs):
        names, d = self._real_names(), self.__dict__
        return [d[names[vr]] for vr in vrs]

    def set_real(self, vrs, values):
        names, d = self._real_names(), self.__dict__
        for vr, value in zip(vrs, values):
            d[names[vr]] = value

    def _real_names(self):
        names = self.__dict__.get("_names_by_vr")
        if names is None:
            names = self._names_by_vr = {vr: v.local_name for vr, v in self.vars.items()}
        return names

    def values_of(self, table: dict) -> dict:
        return {name: getattr(self, name) for name in table}

    def fail(self, message: str):
        """Report a configuration error to the importer's logger, then raise (fmi2Error)."""
        self.log(message, status=Fmi2Status.error)
        raise ValueError(message)
