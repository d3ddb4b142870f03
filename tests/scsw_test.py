"""Tests of controllers.scsw: the SCSW-H2 LMI (Eq. 32) at the paper's design point."""

import numpy as np
import pytest

from controllers.lmi import DesignError, h2_lmi, lyapunov_cost
from controllers.scsw import lmi_output, scsw_h2
from controllers.sensitivity import augment, sensitivity_weights, true_cost
from models.linear import derivatives, design_model
from models.params import load_vehicle, load_weights

VEH = load_vehicle("paper")
W = load_weights("paper")
VX = 80 / 3.6


@pytest.fixture(scope="module")
def solved():
    m = design_model(VEH, VX, weights=W)
    d = derivatives(VEH, VX)
    h2 = h2_lmi(m.A, m.B1, m.B2, m.C2, m.D22)
    aug = augment(m, d, sensitivity_weights(augment(m, d), h2.K, VEH))
    return m, aug, h2, scsw_h2(aug, m.D22)


def test_scsw_gain_stabilises_the_design_model_over_the_grid(solved):
    _, _, _, res = solved
    # issue 2: hs in [0.25, 0.6] m x vx in [40, 140] km/h
    for hs in np.linspace(0.25, 0.6, 8):
        for kmh in np.linspace(40, 140, 11):
            m = design_model(VEH, kmh / 3.6, hs=hs, weights=W)
            assert np.max(np.linalg.eigvals(m.A - m.B2 @ res.K).real) < 0, (hs, kmh)


def test_bound_covers_the_block_gain_loop_and_exceeds_the_h2_optimum(solved):
    m, aug, h2, res = solved
    assert res.status == "optimal"
    assert len(res.block_gains) == 5
    np.testing.assert_array_equal(res.K, res.block_gains[0])
    # the LMI value bounds the cost of the loop with the block gains L_i X_i^-1 (Eq. 32)
    import scipy.linalg as sla

    G = sla.block_diag(*res.block_gains)
    C, D = lmi_output(aug, m.D22)
    assert lyapunov_cost(aug.A - aug.B2 @ G, aug.B1, C - D @ G) <= res.bound * (1 + 1e-6)
    # block 0 of Eq. 32 contains Eq. 13: the bound is at least the nominal H2 optimum
    assert res.bound >= h2.bound
    assert np.isfinite(true_cost(aug, res.K))


def test_design_is_deterministic(solved):
    m, aug, _, res = solved
    np.testing.assert_array_equal(scsw_h2(aug, m.D22).K, res.K)


def test_negative_input_sensitivity_weight_is_refused(solved):
    m, aug, _, _ = solved
    with pytest.raises(DesignError, match="input_sensitivity_weight"):
        scsw_h2(aug, m.D22, rho=-1.0)
