"""Manipulators: time functions added to FMU inputs during a run (libcosim's word)."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable


@dataclass(frozen=True)
class Manipulator:
    instance: str
    port: str                          # the instance's port name (canonical, before its port map)
    signal: Callable[[float], float]
    gain: float = 1.0

    def value(self, t: float) -> float:
        return self.gain * self.signal(t)
