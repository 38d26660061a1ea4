"""Road centre lines: ISO 3888-1 double lane change (interpretation D10), straight road, user CSV.

A road is a dense polyline (X, Y) with heading; ``Road.errors`` gives the signed
lateral offset of the road from a point and the road heading there (thesis Fig. 8).
"""
from __future__ import annotations

import copy
import functools
import math

import numpy as np


SPACING = 0.1   # m between centre-line points


class Road:
    def __init__(self, x, y):
        x, y = np.asarray(x, float), np.asarray(y, float)
        if x.ndim != 1 or x.shape != y.shape or len(x) < 2:
            raise ValueError("a road needs at least two (x, y) centre-line points")
        seg = np.hypot(np.diff(x), np.diff(y))
        if np.any(seg <= 0):
            raise ValueError("road centre-line points must be distinct and in driving order")
        self.x_array, self.y_array = x, y
        self.x, self.y = x.tolist(), y.tolist()        # lists: fast scalar access in errors()
        seg_heading = np.unwrap(np.arctan2(np.diff(y), np.diff(x)))
        # heading at the vertices (mean of the adjacent segments): continuous along the road
        self.heading = np.concatenate([[seg_heading[0]], 0.5 * (seg_heading[1:] + seg_heading[:-1]),
                                       [seg_heading[-1]]]).tolist()
        self.s = np.concatenate([[0.0], np.cumsum(seg)])
        # per segment j (vertex j to j+1): its vector, squared length and length, for errors()
        self.seg_x, self.seg_y = [b - a for a, b in zip(self.x, self.x[1:])], [b - a for a, b in zip(self.y, self.y[1:])]
        self.seg_L2 = [dx * dx + dy * dy for dx, dy in zip(self.seg_x, self.seg_y)]
        self.seg_L = [math.sqrt(L2) for L2 in self.seg_L2]
        self._hint = 0

    def __deepcopy__(self, memo):
        """The geometry is never changed after __init__: a copy (an FMU state) shares it and has
        its own search hint, the one thing errors() changes (3.1 ms of a driver state's 3.4 ms
        were the geometry's lists)."""
        twin = copy.copy(self)
        memo[id(self)] = twin
        return twin

    def y_at(self, X):
        """Centre-line Y at global X (roads that are functions of X, for costs and plots)."""
        return np.interp(X, self.x_array, self.y_array)

    def errors(self, px, py, ppsi):
        """(lateral error, yaw error) of the road relative to point (px, py) with heading ppsi.

        Lateral error > 0 when the road lies to the left of the point; yaw error is the
        road heading at the projection (interpolated between vertex headings) minus ppsi.
        Local search around the previous segment: roads are traversed progressively.
        """
        xs, ys = self.x, self.y
        n = len(xs) - 1
        i = self._hint
        ex, ey = px - xs[i], py - ys[i]
        best = ex * ex + ey * ey
        while i < n:
            ex, ey = px - xs[i + 1], py - ys[i + 1]
            d = ex * ex + ey * ey
            if d > best:
                break
            best, i = d, i + 1
        while i > 0:
            ex, ey = px - xs[i - 1], py - ys[i - 1]
            d = ex * ex + ey * ey
            if d > best:
                break
            best, i = d, i - 1
        self._hint = i
        # segment [j, j+1] whose span contains the projection
        j = i if i < n else n - 1
        seg_x, seg_y = self.seg_x, self.seg_y
        ex, ey = px - xs[j], py - ys[j]
        if j > 0 and ex * seg_x[j - 1] + ey * seg_y[j - 1] < 0.0:
            j -= 1
            ex, ey = px - xs[j], py - ys[j]
        dx, dy = seg_x[j], seg_y[j]
        t = (ex * dx + ey * dy) / self.seg_L2[j]
        cross = (dx * ey - dy * ex) / self.seg_L[j]        # > 0: point left of road
        hv = self.heading
        h = hv[j] + (hv[j + 1] - hv[j]) * (0.0 if t < 0.0 else (1.0 if t > 1.0 else t))
        return -cross, h - ppsi


def blended_ramp(u: float, length: float, sigma: float) -> float:
    """0 -> 1 linear ramp over [0, length] whose corners are rounded by a Gaussian of width
    sigma (the ramp convolved with the Gaussian: C-infinity, erf form)."""
    def g(v):
        z = v / sigma
        return v * 0.5 * (1.0 + math.erf(z / math.sqrt(2.0))) + sigma * math.exp(-0.5 * z * z) / math.sqrt(2.0 * math.pi)
    return (g(u) - g(u - length)) / length


def iso3888_1(vehicle_width=1.85, x_start=20.0, lead_out=15.0, corner_sigma=3.0, spacing=SPACING):
    """ISO 3888-1 centre line (interpretation D10): sections 15 / 30 / 25 / 25 / 15 m plus an exit.

    The lane centres are joined by straight lines across the 30 m and 25 m gaps and the
    corners are rounded with a Gaussian of width corner_sigma (C-infinity, interpretation H1). The
    side-lane centre is offset by 3.5 + 0.05 w. Returns (Road, cones) where cones lists
    (x_from, x_to, y_centre, width) per lane.
    """
    w = vehicle_width
    offset = 3.5 + 0.05 * w
    s1, s2, s3, s4, s5 = ISO3888_1_SECTIONS
    x0 = x_start
    cones = [(x0, x0 + s1, 0.0, 1.1 * w + 0.25),
             (x0 + s1 + s2, x0 + s1 + s2 + s3, offset, 1.2 * w + 0.25),
             (x0 + s1 + s2 + s3 + s4, x0 + s1 + s2 + s3 + s4 + s5, 0.0, 1.3 * w + 0.25)]
    return Road(*_iso3888_1_centre_line(offset, x0, lead_out, corner_sigma, spacing)), cones


ISO3888_1_SECTIONS = (15.0, 30.0, 25.0, 25.0, 15.0)


@functools.lru_cache(maxsize=16)
def _iso3888_1_centre_line(offset, x0, lead_out, corner_sigma, spacing):
    """(x, y) of the centre line, read-only: computed once per process and geometry (a study's
    worker sets up hundreds of runs on the same road; one costs 1451 erf evaluations)."""
    s1, s2, s3, s4, s5 = ISO3888_1_SECTIONS
    x_end = x0 + s1 + s2 + s3 + s4 + s5 + lead_out
    x = np.arange(0.0, x_end + spacing / 2, spacing)
    y = np.array([offset * (blended_ramp(xi - (x0 + s1), s2, corner_sigma)
                            - blended_ramp(xi - (x0 + s1 + s2 + s3), s4, corner_sigma)) for xi in x])
    x.flags.writeable = y.flags.writeable = False
    return x, y


def straight(length=2000.0, spacing=1.0):
    x = np.arange(0.0, length + spacing / 2, spacing)
    return Road(x, np.zeros_like(x)), []


def read_csv_points(path):
    """(x, y) arrays of a road CSV: a header with columns x and y (m, others ignored), one
    finite number per cell, x strictly increasing (roads are functions of x: the costs and the
    controllability watch measure Y against the road at the vehicle's X). ValueError naming the
    line otherwise."""
    import csv
    import io
    try:
        text = open(path, "rb").read().decode("utf-8-sig")
    except UnicodeDecodeError:
        raise ValueError("is not UTF-8 text") from None
    rows = [r for r in csv.reader(io.StringIO(text)) if any(cell.strip() for cell in r)]
    if not rows:
        raise ValueError("is empty: it needs a header x,y and at least two rows")
    header = [h.strip() for h in rows[0]]
    if "x" not in header or "y" not in header:
        raise ValueError(f"line 1: the header {','.join(header)!r} lacks the columns x and y")
    ix, iy = header.index("x"), header.index("y")
    xs, ys = [], []
    for line, row in enumerate(rows[1:], start=2):
        if len(row) != len(header):
            raise ValueError(f"line {line}: {len(row)} cells where the header has {len(header)}")
        try:
            x, y = float(row[ix]), float(row[iy])
        except ValueError:
            raise ValueError(f"line {line}: {row[ix].strip()!r}, {row[iy].strip()!r} is not a pair of numbers") from None
        if not (math.isfinite(x) and math.isfinite(y)):
            raise ValueError(f"line {line}: x and y must be finite, got {x}, {y}")
        if xs and x <= xs[-1]:
            raise ValueError(f"line {line}: x = {x:g} after x = {xs[-1]:g}: x must increase along the road")
        xs.append(x)
        ys.append(y)
    if len(xs) < 2:
        raise ValueError(f"has {len(xs)} point(s): a road needs at least two")
    return np.array(xs), np.array(ys)


def from_csv(path):
    """User road: CSV with header x,y (m), resampled to SPACING along arc length (cubic)."""
    from scipy.interpolate import CubicSpline
    x, y = read_csv_points(path)
    s = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(x), np.diff(y)))])
    if len(x) < 4:
        sx = np.arange(0.0, s[-1], SPACING)
        return Road(np.interp(sx, s, x), np.interp(sx, s, y)), []
    cs_x, cs_y = CubicSpline(s, x), CubicSpline(s, y)
    sx = np.arange(0.0, s[-1] + SPACING / 2, SPACING)
    return Road(cs_x(sx), cs_y(sx)), []


NAMED_ROADS = ("iso3888_1", "straight")


def make_road(spec: str, vehicle_width=1.85, x_start=20.0):
    """One of NAMED_ROADS or a CSV path."""
    if spec == "iso3888_1":
        return iso3888_1(vehicle_width, x_start)
    if spec == "straight":
        return straight()
    return from_csv(spec)
