"""Tyre lateral force laws: linear (eq. 1) and Pacejka magic formula (eq. 21, Table 3)."""
from __future__ import annotations

import math


def linear_lateral_force(alpha: float, cornering_stiffness: float) -> float:
    """Eq. (1): F_y = C alpha."""
    return cornering_stiffness * alpha


def pacejka_lateral_force(alpha: float, B: float, C: float, D: float, E: float) -> float:
    """Eq. (21): F_y = D sin(C atan(B alpha - E (B alpha - atan(B alpha))))."""
    Ba = B * alpha
    return D * math.sin(C * math.atan(Ba - E * (Ba - math.atan(Ba))))
