"""The inverse internal model (5.1.2, interpretation D8): exact inverse made proper by the Butterworth."""
import numpy as np
import pytest

from nms_models import parameters
from nms_models.driver import NMSDriver
from nms_models.internal_model import arm_steering_vehicle, butterworth_denominator, full_inverse_model

ARM = {k: parameters.DRIVER[k].value for k in ("J_arm", "K_cont", "B_cont", "f_act", "beta_act")}
PLANT = {**parameters.values(parameters.STEERING), **parameters.values(parameters.VEHICLE)}


def butterworth(s, f_cut):
    a = butterworth_denominator(f_cut)
    return a[-1] / np.polyval(a, s)


@pytest.mark.parametrize("K_assist", [0.0, 10.0])
def test_inverse_model_times_forward_model_equals_the_butterworth(K_assist):
    G = arm_steering_vehicle(**ARM, **{**PLANT, "K_assist": K_assist})
    inv = full_inverse_model(G, 100.0)
    w = np.logspace(-1, 3.5, 60)
    G_resp = G.frequency_response(w)[0, 0]            # brain command -> sw angle
    inv_resp = inv.frequency_response(w)[0, 0]        # desired angle -> brain command
    bw = butterworth(1j * w, 100.0)
    # |G| spans 1e1 .. 1e-13 and |inverse| 1e-1 .. 1e9 over this range (interpretation H1); the two
    # responses are solved separately, so their product carries up to ~1e-5 of round-off.
    # A modelling error (a missing term, a wrong sign) shows up as O(1e-2 .. 1).
    assert np.max(np.abs(inv_resp * G_resp / bw - 1.0)) < 3e-5


def test_butterworth_is_5th_order_100_Hz():
    a = butterworth_denominator(100.0)
    wc = 2 * np.pi * 100.0
    assert len(a) == 6 and a[-1] == pytest.approx(wc ** 5)
    assert abs(a[-1] / np.polyval(a, 1j * wc)) == pytest.approx(2 ** -0.5, rel=1e-9)   # -3 dB at cutoff


def test_plant_has_relative_degree_5_and_minimum_phase_inverse():
    G = arm_steering_vehicle(**ARM, **PLANT)
    inv = full_inverse_model(G, 100.0)
    assert np.linalg.eigvals(inv.A).real.max() < 0      # zeros of G and Butterworth poles
    c, A, B = G.C[0], G.A, G.B[:, 0]
    markov = [c @ np.linalg.matrix_power(A, i) @ B for i in range(5)]
    assert all(abs(m) < 1e-9 * abs(markov[4]) for m in markov[:4])


def test_moving_reference_is_the_expected_arm_angle():
    """Static: holding theta_d, the expected arm angle leads the wheel by T_hand / K_cont."""
    G = arm_steering_vehicle(**ARM, **PLANT)
    inv = full_inverse_model(G, 100.0)
    x = np.linalg.solve(inv.A, -inv.B[:, 0])
    y = inv.C @ x + inv.D[:, 0]
    T_ff, th_ref, w_ref, th_sw, w_sw, T_hand = y
    assert th_sw == pytest.approx(1.0, rel=1e-9)
    assert th_ref - th_sw == pytest.approx(T_hand / ARM["K_cont"], rel=1e-6)
    assert T_ff == pytest.approx(T_hand, rel=1e-6)      # statically muscle torque = hand torque
    assert T_hand == pytest.approx(0.93, abs=0.02)      # the static steering stiffness


def test_original_variant_has_no_inverse_model():
    p = {**parameters.values(parameters.DRIVER), **parameters.values(parameters.PREVIEW)}
    internal = {k: PLANT[k] for k in parameters.INTERNAL_MODEL_COPY}
    d = NMSDriver(p, internal, variant="original", desired_source="input")
    assert d.desired_path.n_states == 6                  # only the Erlang visual lag
    x = np.linalg.solve(d.desired_path.A, -d.desired_path.B[:, 0])
    y = d.desired_path.C @ x
    assert y[1] == pytest.approx(p["K_brain_original"])  # brain command = 1 Nm/rad * theta_d
    assert y[2] == 0.0 and y[3] == 0.0                    # fixed reference at 0


def test_vehicle_only_inverse_times_steering_vehicle_equals_the_butterworth():
    from nms_models.internal_model import steering_vehicle, vehicle_only_inverse_model
    G = steering_vehicle(**PLANT)
    inv = vehicle_only_inverse_model(100.0, **PLANT)
    w = np.logspace(-1, 3.5, 60)
    ratio = inv.frequency_response(w)[0, 0] * G.frequency_response(w)[0, 0] / butterworth(1j * w, 100.0)
    assert np.max(np.abs(ratio - 1.0)) < 3e-5


def test_reduced_models_keep_the_static_gain_and_positive_damping():
    """interpretations D8/H2: 2nd order K + B s + J s^2 with K = the full inverse's static gain and B > 0
    (the full inverse has negative effective damping at low frequency)."""
    from nms_models.internal_model import fit_second_order, make_internal_model
    G = arm_steering_vehicle(**ARM, **PLANT)
    full = full_inverse_model(G, 100.0)
    K, B, J = fit_second_order(full)
    H = full.frequency_response([2 * np.pi * 0.05])[0, 0, 0]
    assert H.imag < 0                                     # what a naive fit would copy
    assert K == pytest.approx(full.frequency_response([0.0])[0, 0, 0].real)
    assert B >= 1e-3 and J > 0
    assert (K, B, J) == pytest.approx((0.929, 0.21, 0.40), abs=0.01)
    for kind in ("second_order", "zeroth_order", "vehicle_only"):
        im = make_internal_model(kind, G, 100.0, PLANT)
        assert np.linalg.eigvals(im.A).real.max() < 0
        assert im.frequency_response([0.0])[0, 0, 0].real == pytest.approx(K, rel=1e-6)
