"""Tests of controllers.exact: the structured SCSW optimum by direct minimisation of J(K)."""

import numpy as np
import pytest

from controllers.exact import cost_and_gradient, minimise_true_cost
from controllers.lmi import DesignError, h2_lmi
from controllers.scsw import scsw_h2
from controllers.sensitivity import augment, sensitivity_weights, true_cost
from models.linear import derivatives, design_model
from models.params import load_vehicle, load_weights

VEH = load_vehicle("paper")
W = load_weights("paper")
VX = 80 / 3.6


@pytest.fixture(scope="module")
def problem():
    m = design_model(VEH, VX, weights=W)
    d = derivatives(VEH, VX)
    h2 = h2_lmi(m.A, m.B1, m.B2, m.C2, m.D22)
    aug = augment(m, d, sensitivity_weights(augment(m, d), h2.K, VEH))
    return aug, h2.K, scsw_h2(aug, m.D22).K


def test_gradient_matches_central_differences(problem):
    aug, K_h2, _ = problem
    J, g = cost_and_gradient(aug, K_h2)
    np.testing.assert_allclose(J, true_cost(aug, K_h2), rtol=1e-12)
    fd = np.zeros_like(K_h2)
    for idx in np.ndindex(K_h2.shape):
        h = 1e-5 * abs(K_h2[idx])
        E = np.zeros_like(K_h2)
        E[idx] = h
        fd[idx] = (true_cost(aug, K_h2 + E) - true_cost(aug, K_h2 - E)) / (2 * h)
    np.testing.assert_allclose(g, fd, rtol=1e-5, atol=1e-6 * np.abs(fd).max())


def test_exact_optimum_beats_both_starts_and_is_stationary(problem):
    aug, K_h2, K_lmi = problem
    res = minimise_true_cost(aug, {"lmi": K_lmi, "h2": K_h2})
    assert res.converged
    assert res.cost <= true_cost(aug, K_h2) and res.cost <= true_cost(aug, K_lmi)
    np.testing.assert_allclose(res.cost, true_cost(aug, res.K), rtol=1e-12)
    # both starts reach the same optimum (no sign of a poor local minimum)
    costs = list(res.costs_by_start.values())
    np.testing.assert_allclose(costs[0], costs[1], rtol=1e-6)
    _, g = cost_and_gradient(aug, res.K)
    assert np.linalg.norm(g * np.abs(res.K)) <= 1e-6 * res.cost


def test_unstable_start_is_refused(problem):
    aug, K_h2, _ = problem
    with pytest.raises(DesignError, match="stabilises"):
        minimise_true_cost(aug, {"bad": -50 * K_h2})
