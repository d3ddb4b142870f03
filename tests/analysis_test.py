"""Tests of controllers.analysis: input sensitivity and steer Bode magnitudes (Fig. 6-7)."""

import numpy as np
import pytest

from controllers.analysis import input_sensitivity, steer_response
from controllers.lmi import lqr_gain
from models.linear import design_model
from models.params import G, load_vehicle, load_weights

VEH = load_vehicle("paper")
W = load_weights("paper")
M = design_model(VEH, 80 / 3.6, weights=W)
K, _ = lqr_gain(M.A, M.B1, M.B2, M.C2, M.D22)


def test_open_loop_dc_gain_is_the_steady_state():
    r = steer_response(M, None, [1e-4])
    # SPEC §5: 2.10 deg of road-wheel angle gives 0.3 g at 80 km/h (steady state)
    np.testing.assert_allclose(r.ay[0], 0.3 * G / np.radians(2.10), rtol=3e-3)
    # open loop at DC: r = r_d = K_r delta_f, so e_r -> 0
    assert r.er[0] < 1e-3 * M.K_r


def test_sensitivity_matches_a_direct_evaluation():
    f = np.array([0.05, 0.5, 5.0])
    s = input_sensitivity(M, K, f)
    for i, fi in enumerate(f):
        Lj = K @ np.linalg.solve(2j * np.pi * fi * np.eye(5) - M.A, M.B2)
        S = np.linalg.inv(np.eye(2) + Lj)
        np.testing.assert_allclose(s.singular_values[:, i], np.linalg.svd(S, compute_uv=False))
        np.testing.assert_allclose(s.per_input[:, i], np.abs(np.diag(S)))
    assert s.per_input_db.shape == (2, 3)


def test_closed_loop_steer_response_matches_a_direct_evaluation():
    f = np.array([0.1, 1.0])
    r = steer_response(M, K, f)
    Acl = M.A - M.B2 @ K
    for i, fi in enumerate(f):
        x = np.linalg.solve(2j * np.pi * fi * np.eye(5) - Acl, M.B1)[:, 0]
        ay = (M.Cz[1] - M.Dz[1] @ K) @ x + M.Dzw[1, 0]
        er = (M.Cz[0] - M.Dz[0] @ K) @ x
        np.testing.assert_allclose([r.ay[i], r.er[i]], [abs(ay), abs(er)], rtol=1e-9)
    # the H2 loop lowers a_y below the open loop at low frequency (paper Fig. 7a)
    assert r.ay[0] < steer_response(M, None, f).ay[0]


def test_bad_frequencies_are_refused():
    with pytest.raises(ValueError, match="positive"):
        steer_response(M, K, [0.0, 1.0])
