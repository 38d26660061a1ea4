"""ISO 3888-1 cone strikes (cosim/nms/results/cones.py, interpretation D10) on synthetic paths whose
answer is known: the body rectangle against the cone discs, between samples, turned by psi."""
import json
import math
import time

import numpy as np
import pytest

from cosim.nms.results.cones import CONE_RADIUS, cone_positions, cone_strikes
from cosim.nms.results.metrics import compute
from nms_models.road import iso3888_1, straight

L, W, R = 4.7, 1.85, 0.15                    # body length, width, cone radius of these tests
LANE = (0.0, 15.0, 0.0, 2.285)               # the first lane of ISO 3888-1 for w = 1.85 m
EDGE = LANE[3] / 2                           # its cone lines at y = -EDGE (right) and +EDGE (left)


def straight_path(y, x0=-10.0, x1=25.0, dx=0.1, psi=0.0):
    X = np.arange(x0, x1 + dx / 2, dx)
    return X, np.full_like(X, y), np.full_like(X, psi)


def test_cones_stand_on_both_edges_at_start_end_and_evenly_no_further_apart_than_the_spacing():
    c = cone_positions([LANE, (30.0, 55.0, 3.0, 2.47)], spacing=3.0)
    assert len(c) == 2 * 6 + 2 * 10                           # 15 m: 5 gaps of 3 m; 25 m: 9 of 2.78 m
    right, left = c[:6], c[6:12]
    assert right[:, 0] == pytest.approx([0, 3, 6, 9, 12, 15]) and left[:, 0] == pytest.approx(right[:, 0])
    assert np.all(right[:, 1] == -EDGE) and np.all(left[:, 1] == EDGE)
    second = c[12:22]
    assert second[0, 0] == 30.0 and second[-1, 0] == 55.0 and np.all(second[:, 1] == pytest.approx(3.0 - 1.235))
    assert np.diff(second[:, 0]) == pytest.approx(np.full(9, 25 / 9))
    assert CONE_RADIUS == R


def test_a_straight_path_along_the_lane_centre_strikes_nothing():
    _, lanes = iso3888_1(vehicle_width=W)
    straight_lanes = [lane for lane in lanes if lane[2] == 0.0]           # lanes 1 and 3, centred on y = 0
    s = cone_strikes(*straight_path(0.0, -10.0, 150.0), cone_positions(straight_lanes), L, W, R)
    assert s.count == 0 and len(s.indices) == 0 and s.positions.shape == (0, 2)


@pytest.mark.parametrize("margin, struck", [(0.01, True), (-0.01, False)])
def test_a_body_edge_1_cm_inside_a_cone_line_strikes_exactly_its_cones(margin, struck):
    cones = cone_positions([LANE])
    y = (EDGE - R) - W / 2 + margin           # left body edge 1 cm into (or short of) the left cone discs
    s = cone_strikes(*straight_path(y), cones, L, W, R)
    assert s.count == (6 if struck else 0)
    assert s.indices.tolist() == (list(range(6, 12)) if struck else [])   # the left line, not the right
    assert s.positions.tolist() == (cones[6:12].tolist() if struck else [])


def test_a_path_that_stops_short_strikes_only_the_cones_its_body_reached():
    cones = cone_positions([LANE])
    y = EDGE - W / 2 + 0.05                    # the left body edge 5 cm beyond the left cones' centres
    front = 6.0 - R + 0.01                     # the body's front 1 cm into the cone at x = 6
    s = cone_strikes(*straight_path(y, -10.0, front - L / 2, 0.01), cones, L, W, R)
    assert s.indices.tolist() == [6, 7, 8] and s.count == 3          # x = 0, 3, 6 on the left; not x = 9
    s = cone_strikes(*straight_path(y, -10.0, front - L / 2 - 0.02, 0.01), cones, L, W, R)
    assert s.indices.tolist() == [6, 7]


def test_a_strike_only_between_two_coarse_samples_is_found():
    cone = np.array([[50.0, W / 2 + R - 0.01]])           # 1 cm inside the body's left edge at y = 0
    X, Y, psi = np.array([45.0, 55.0]), np.zeros(2), np.zeros(2)   # at both samples the body is 2.5 m away
    assert cone_strikes(X, Y, psi, cone, L, W, R, max_travel=100.0).count == 0   # the samples alone
    s = cone_strikes(X, Y, psi, cone, L, W, R)
    assert s.count == 1 and s.indices.tolist() == [0]
    assert cone_strikes(X, Y - 0.02, psi, cone, L, W, R).count == 0               # 1 cm clear


def test_a_turned_body_clips_a_cone_the_straight_body_misses():
    cone = np.array([[2.0, W / 2 + R + 0.01]])           # beside the front half, 1 cm clear of the side
    one = np.zeros(1)
    assert cone_strikes(one, one, one, cone, L, W, R).count == 0
    assert cone_strikes(one, one, one + 0.05, cone, L, W, R).count == 1     # nose to the left: clipped
    assert cone_strikes(one, one, one - 0.05, cone, L, W, R).count == 0     # nose to the right: clear
    # the yaw angle is interpolated too: 0 -> 0.05 rad at rest strikes, at the end
    assert cone_strikes(np.zeros(2), np.zeros(2), np.array([0.0, 0.05]), cone, L, W, R).count == 1
    assert cone_strikes(np.zeros(2), np.zeros(2), np.array([0.0, 0.05]), cone, L, W, R, max_travel=1e-3).count == 1


def test_a_cone_off_a_corner_is_measured_to_the_corner_not_to_the_bounding_box():
    d = (R + 0.01) / math.sqrt(2)            # 1 cm beyond the disc, diagonally off the front-left corner
    one = np.zeros(1)
    assert cone_strikes(one, one, one, np.array([[L / 2 + d, W / 2 + d]]), L, W, R).count == 0
    d = (R - 0.01) / math.sqrt(2)
    assert cone_strikes(one, one, one, np.array([[L / 2 + d, W / 2 + d]]), L, W, R).count == 1
    # the same seen from a body at psi = 90 deg, moved to (10, 5): the corner is now front-left at (-W/2, L/2)
    c = np.array([[10.0 - W / 2 - d, 5.0 + L / 2 + d]])
    assert cone_strikes(one + 10, one + 5, one + math.pi / 2, c, L, W, R).count == 1


def test_count_and_indices_of_a_lane_change_path_and_its_speed():
    road, lanes = iso3888_1(vehicle_width=W)
    cones = cone_positions(lanes)
    X = np.linspace(0.0, 150.0, 700)                      # 700 samples, 0.21 m apart
    Y = road.y_at(X) + 0.6 * np.sin(2 * math.pi * X / 40)
    psi = np.interp(X, road.x_array, road.heading)
    s = cone_strikes(X, Y, psi, cones, L, W, R)
    fine = np.linspace(0.0, 150.0, 30001)                 # 5 mm apart: the reference answer by brute force
    ref = cone_strikes(fine, road.y_at(fine) + 0.6 * np.sin(2 * math.pi * fine / 40),
                       np.interp(fine, road.x_array, road.heading), cones, L, W, R, max_travel=1.0)
    assert s.count == ref.count == len(s.indices) > 0
    assert s.indices.tolist() == ref.indices.tolist() and np.all(np.diff(s.indices) > 0)
    assert s.positions.tolist() == cones[s.indices].tolist()
    t0 = time.perf_counter()
    for _ in range(5):
        cone_strikes(X, Y, psi, cones, L, W, R)
    assert (time.perf_counter() - t0) / 5 < 0.1          # about 2 ms here; the brief asks for < 20 ms


def run_table(X, Y, psi):
    n = len(X)
    return {"time": np.linspace(0, 7, n), "vehicle.X": X, "vehicle.Y": Y, "vehicle.psi": psi,
            "vehicle.ay": np.zeros(n), "driver.T_hand": np.zeros(n), "steering.sw_angle": np.zeros(n),
            "driver.limiter_clip_count": np.zeros(n), "driver.T_brain": np.zeros(n), "driver.T_reflex": np.zeros(n),
            "driver.T_muscle": np.zeros(n), "driver.T_cocontraction": np.zeros(n),
            "driver.sw_angle_desired": np.zeros(n), "driver.T_intrinsic": np.zeros(n),
            "driver.T_correction": np.zeros(n)}


def test_metrics_count_the_strikes_with_the_runs_body_also_for_a_partial_run():
    road, lanes = iso3888_1(vehicle_width=W)
    y = (EDGE - R) - W / 2 + 0.01                          # along lane 1, body 1 cm into its left cones
    data = run_table(*straight_path(y, 0.0, 30.0))
    body = {"vehicle_length": L, "vehicle_width": W}
    m = compute(data, road, "ok", 1.0, cones=lanes, driver_values=body)
    assert m["cones_struck"] == 5 and m["iso3888_1"] == "fail"  # x = 20 .. 32 and the one at the front
    narrow = compute(data, road, "ok", 1.0, cones=lanes, driver_values={**body, "vehicle_width": W - 0.04})
    assert narrow["cones_struck"] == 0 and narrow["iso3888_1"] == "pass"
    partial = compute(data, road, "uncontrollable", 1.0, cones=lanes, driver_values=body)
    assert partial["cones_struck"] == 5 and "J_P" not in partial
    m = compute(data, straight()[0], "ok", 1.0)           # a road without cones: no such metrics
    assert "cones_struck" not in m and "iso3888_1" not in m


def test_the_path_plot_marks_the_struck_cones_and_the_verdict(tmp_path, monkeypatch):
    from cosim.nms.results import plots
    road, lanes = iso3888_1(vehicle_width=W)
    y = (EDGE - R) - W / 2 + 0.01
    data = run_table(*straight_path(y, 0.0, 30.0))
    # the body of the run: from the summary.json run.run stages beside the plots
    (tmp_path / "summary.json").write_text(json.dumps({"parameters": {"driver": {"vehicle_length": L,
                                                                                  "vehicle_width": W}}}))
    figures, save = [], plots._save
    monkeypatch.setattr(plots, "_save", lambda fig, path: (figures.append(fig), save(fig, path))[1])
    files = plots.plot_run(data, road, lanes, "synthetic", tmp_path)
    assert files[0] == tmp_path / "path.png" and files[0].stat().st_size > 0
    ax = figures[0].axes[0]
    assert ax.get_title().endswith("ISO 3888-1 fail, 5 cones struck")
    lines = {line.get_label(): line for line in ax.get_lines()}
    assert len(lines["cone"].get_xdata()) == 44 and len(lines["struck cone (5)"].get_xdata()) == 5
    assert lines["struck cone (5)"].get_color() == "red"
    assert lines["struck cone (5)"].get_markersize() > lines["cone"].get_markersize()


def test_the_struck_cones_are_named_by_lane_and_edge_and_the_verdict_says_why():
    from cosim.nms.results.cones import cone_sites
    from cosim.nms.results.metrics import iso3888_1_reason
    lanes = [LANE, (30.0, 55.0, 3.0, 2.47)]                   # 6 cones per edge, then 10 per edge
    assert cone_sites(lanes, np.array([0, 5, 6, 12, 31])) == [(1, "right", 2), (1, "left", 1), (2, "right", 1),
                                                              (2, "left", 1)]
    X, Y, psi = straight_path(EDGE)                          # the body along lane 1's left cone line
    hit = cone_strikes(X, Y, psi, cone_positions([LANE]), L, W)
    assert iso3888_1_reason(hit, [LANE], (L, W), 1.1) == ("fail: the 4.7 m x 1.85 m body struck 6 of the 12 cones "
                                                         "(6 on lane 1's left edge); the path leaves the road's centre "
                                                         "line by up to 1.10 m and a pass strikes none (docs/results.md)")
    clear = cone_strikes(*straight_path(0.0), cone_positions([LANE]), L, W)
    assert iso3888_1_reason(clear, [LANE], (L, W), 0.0) == "pass: the 4.7 m x 1.85 m body struck none of the 12 cones"
