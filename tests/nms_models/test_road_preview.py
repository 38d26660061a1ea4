"""Road geometry (interpretation D10) and the single-point preview controller (chapter 3)."""
import math

import numpy as np
import pytest

from nms_models import parameters
from nms_models.preview import PreviewController
from nms_models.road import Road, from_csv, iso3888_1, straight
from nms_models.vehicle import BicycleVehicle


def test_iso3888_1_lane_geometry():
    road, cones = iso3888_1(vehicle_width=1.85, x_start=20.0)
    w = 1.85
    assert [c[3] for c in cones] == pytest.approx([1.1 * w + 0.25, 1.2 * w + 0.25, 1.3 * w + 0.25])
    assert [c[1] - c[0] for c in cones] == pytest.approx([15.0, 25.0, 15.0])
    # 3.5 m between the right cone lines of the entry lane and the side lane
    right_entry = cones[0][2] - cones[0][3] / 2
    right_side = cones[1][2] - cones[1][3] / 2
    assert right_side - right_entry == pytest.approx(3.5)
    assert road.y_at(77.5) == pytest.approx(3.5 + 0.05 * w, abs=1e-5)     # mid side lane (Gaussian tails)
    assert abs(road.y_at(0.0)) < 1e-12 and abs(road.y_at(145.0)) < 1e-9


def test_iso3888_1_centre_line_stays_inside_every_lane_with_the_vehicle():
    road, cones = iso3888_1()
    for x0, x1, yc, width in cones:
        x = np.linspace(x0, x1, 200)
        assert np.max(np.abs(road.y_at(x) - yc)) + 1.85 / 2 < width / 2


def test_iso3888_1_is_smooth_to_high_order():
    road, _ = iso3888_1()
    y = np.asarray(road.y_array)
    h = road.x[1] - road.x[0]
    d3 = np.diff(y, 3) / h ** 3
    d4 = np.diff(y, 4) / h ** 4
    assert np.max(np.abs(d3)) < 0.01 and np.max(np.abs(d4)) < 0.01   # no jumps in jerk


def test_errors_sign_convention():
    road, _ = straight()
    e_lat, e_psi = road.errors(10.0, -0.5, 0.1)
    assert e_lat == pytest.approx(0.5)           # road to the left of the point: positive
    assert e_psi == pytest.approx(-0.1)


def test_csv_road_round_trip(tmp_path):
    x = np.linspace(0, 100, 11)
    path = tmp_path / "road.csv"
    np.savetxt(path, np.c_[x, 0.02 * x], delimiter=",", header="x,y", comments="")
    road, _ = from_csv(path)
    assert road.y_at(55.0) == pytest.approx(1.1, abs=1e-6)
    e_lat, e_psi = road.errors(50.0, 0.0, 0.0)
    assert e_lat == pytest.approx(1.0 * math.cos(math.atan(0.02)), rel=1e-4)
    assert e_psi == pytest.approx(math.atan(0.02), rel=1e-6)


def test_preview_predicts_straight_motion_and_steers_towards_the_road():
    veh = BicycleVehicle(**parameters.values(parameters.VEHICLE))
    road = Road([0.0, 1000.0], [2.0, 2.0])       # road 2 m to the left
    pc = PreviewController(veh, 14.7, 0.2, 1.6, 13.0, road)
    X, Y, psi = pc.predicted_pose(0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    assert (X, Y, psi) == pytest.approx((veh.vx * 0.2, 0.0, 0.0))
    assert pc.desired_sw_angle(0.0, 0.0, 0.0, 0.0, 0.0, 0.0) == pytest.approx(1.6 * 2.0)


def test_preview_prediction_matches_the_linear_bicycle_for_a_held_steering_angle():
    from scipy.integrate import solve_ivp
    veh = BicycleVehicle(**parameters.values(parameters.VEHICLE))
    pc = PreviewController(veh, 14.7, 0.2, 1.6, 13.0, Road([0.0, 1.0], [0.0, 0.0]))
    A, B, _ = veh.lateral_matrices()
    delta = 0.5 / 14.7
    def f(t, z):                                  # vy, r, psi, y_local
        vy, r, psi, _ = z
        d = A @ [vy, r] + B * delta
        return [d[0], d[1], r, veh.vx * psi + vy]
    z = solve_ivp(f, (0, 0.2), [0.1, 0.05, 0, 0], rtol=1e-11, atol=1e-12).y[:, -1]
    X, Y, psi = pc.predicted_pose(0.0, 0.0, 0.0, 0.1, 0.05, 0.5)
    assert (Y, psi) == pytest.approx((z[3], z[2]), rel=1e-8)


def test_the_iso_centre_line_is_computed_once_per_geometry_and_each_road_searches_on_its_own():
    """A worker sets up hundreds of runs on the same road: the centre line is shared, read-only,
    and every Road keeps its own search position (two drivers in one process must not meet)."""
    a, cones_a = iso3888_1(1.85, 20.0)
    b, cones_b = iso3888_1(1.85, 20.0)
    assert a.x_array is b.x_array and a is not b and cones_a == cones_b
    with pytest.raises(ValueError):
        a.y_array[0] = 1.0
    a.errors(100.0, 3.0, 0.0)
    assert a._hint > 0 and b._hint == 0
    wider, _ = iso3888_1(2.0, 20.0)
    assert wider.y_array.max() == pytest.approx(3.5 + 0.05 * 2.0) and a.y_array.max() == pytest.approx(3.5 + 0.05 * 1.85)


def test_a_copied_road_shares_its_geometry_and_searches_from_its_own_hint():
    """An FMU state deep-copies the driver: the road's geometry is shared (never changed after
    it is made), its search hint is the copy's own, and both answer the same."""
    import copy
    road, _ = iso3888_1()
    road.errors(60.0, 1.0, 0.0)                        # moves the hint along the road
    twin = copy.deepcopy({"road": road})["road"]
    assert twin is not road and twin.seg_x is road.seg_x and twin._hint == road._hint
    far = twin.errors(120.0, 2.0, 0.05)
    assert twin._hint != road._hint
    assert road.errors(120.0, 2.0, 0.05) == far
