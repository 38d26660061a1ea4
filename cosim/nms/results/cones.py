"""ISO 3888-1 cone strikes (interpretation D10): where the cones stand, and which of them the
vehicle body strikes along a recorded path.

ISO 3888-1 marks the lanes of the double lane change with cones along their boundaries; how
many cones stand on each boundary is our interpretation: a cone at the start and at the end of
every lane section, on both edges (y_centre +- width / 2, the lane edge through the cone
centres), and evenly spaced in between with no gap above SPACING. A cone's base is a disc of
CONE_RADIUS. The body is a rectangle length x width centred at the CG (the Table 2 car has
a ~ b) and turned by the yaw angle psi; a cone is struck if the rectangle overlaps its base at
any instant. Between two recorded samples the pose (X, Y, psi) is interpolated linearly, finely
enough that no point of the body moves more than MAX_TRAVEL from one checked pose to the next.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

SPACING = 3.0          # m, largest gap between two cones on one lane edge (our choice)
CONE_RADIUS = 0.15     # m, radius of a cone's base (a 0.3 m base, our choice)
MAX_TRAVEL = 0.05      # m, largest move of any body point between two checked poses
_CHUNK = 2_000_000     # poses x cones checked at once (bounds the memory of a long recording)


def cone_positions(lanes, spacing: float = SPACING) -> np.ndarray:
    """(n, 2) array of cone centres (x, y) for lanes [(x_from, x_to, y_centre, width), ...]
    (nms_models.road.iso3888_1). Per lane: the right edge (y_centre - width / 2) from x_from to
    x_to, then the left edge; ceil(length / spacing) equal gaps on each edge."""
    if not spacing > 0:
        raise ValueError(f"cone spacing must be > 0, got {spacing}")
    out = []
    for x0, x1, yc, w in lanes:
        n = max(1, math.ceil((x1 - x0) / spacing - 1e-9))
        xs = np.linspace(x0, x1, n + 1)
        for side in (-1.0, 1.0):
            out.append(np.column_stack([xs, np.full_like(xs, yc + side * w / 2)]))
    return np.concatenate(out) if out else np.zeros((0, 2))


def cone_sites(lanes, indices, spacing: float = SPACING) -> list[tuple[int, str, int]]:
    """(lane number from 1, "right" or "left" edge, cones struck there) of the cone indices
    `indices` (into cone_positions(lanes)), in the order of the lanes: where a run struck."""
    sites, first = [], 0
    for number, (x0, x1, _, _) in enumerate(lanes, start=1):
        per_edge = max(1, math.ceil((x1 - x0) / spacing - 1e-9)) + 1
        for side in ("right", "left"):
            count = int(np.count_nonzero((indices >= first) & (indices < first + per_edge)))
            if count:
                sites.append((number, side, count))
            first += per_edge
    return sites


@dataclass
class Strikes:
    indices: np.ndarray      # indices into the cone array, ascending
    positions: np.ndarray    # (count, 2) centres of the struck cones
    count: int


def _poses(X, Y, psi, length, width, max_travel):
    """The recorded poses with linearly interpolated ones in between: every interval is cut
    into n_i equal parts, n_i = ceil(largest body-point move / max_travel); that move is at most
    the CG's travel plus |dpsi| times the half diagonal."""
    X, Y, psi = (np.asarray(a, float).ravel() for a in (X, Y, psi))
    if not (X.shape == Y.shape == psi.shape):
        raise ValueError("X, Y and psi must have the same length")
    if len(X) < 2:
        return X, Y, psi
    dX, dY, dpsi = np.diff(X), np.diff(Y), np.diff(psi)
    move = np.hypot(dX, dY) + np.abs(dpsi) * 0.5 * math.hypot(length, width)
    n = np.maximum(1, np.ceil(move / max_travel)).astype(int)
    start = np.repeat(np.arange(len(dX)), n)
    frac = (np.arange(n.sum()) - np.repeat(np.cumsum(n) - n, n)) / np.repeat(n, n)
    Xi = np.append(X[start] + frac * dX[start], X[-1])
    Yi = np.append(Y[start] + frac * dY[start], Y[-1])
    psii = np.append(psi[start] + frac * dpsi[start], psi[-1])
    return Xi, Yi, psii


def cone_strikes(X, Y, psi, cones, length: float, width: float, cone_radius: float = CONE_RADIUS,
                 max_travel: float = MAX_TRAVEL) -> Strikes:
    """The cones (an (n, 2) array of centres, cone_positions) that the body rectangle
    length x width, centred at (X, Y) and turned by psi, overlaps (touching counts) at any
    recorded or interpolated pose."""
    cones = np.asarray(cones, float).reshape(-1, 2)
    Xi, Yi, psii = _poses(X, Y, psi, length, width, max_travel)
    hit = np.zeros(len(cones), bool)
    if len(cones) and len(Xi):
        # only poses whose CG is within reach of some cone (bounding circle of the body)
        reach = 0.5 * math.hypot(length, width) + cone_radius
        lo, hi = cones.min(axis=0) - reach, cones.max(axis=0) + reach
        near = (Xi >= lo[0]) & (Xi <= hi[0]) & (Yi >= lo[1]) & (Yi <= hi[1])
        Xi, Yi, psii = Xi[near], Yi[near], psii[near]
        c, s = np.cos(psii)[:, None], np.sin(psii)[:, None]
        step = max(1, _CHUNK // len(cones))
        for k in range(0, len(Xi), step):
            sl = slice(k, k + step)
            dx = cones[:, 0][None, :] - Xi[sl, None]
            dy = cones[:, 1][None, :] - Yi[sl, None]
            u = np.abs(dx * c[sl] + dy * s[sl])             # cone centre in body axes
            v = np.abs(dy * c[sl] - dx * s[sl])
            qu = np.maximum(u - length / 2, 0.0)            # to the rectangle's nearest point
            qv = np.maximum(v - width / 2, 0.0)
            hit |= np.any(qu * qu + qv * qv <= cone_radius * cone_radius, axis=0)
    idx = np.flatnonzero(hit)
    return Strikes(idx, cones[idx], int(len(idx)))
