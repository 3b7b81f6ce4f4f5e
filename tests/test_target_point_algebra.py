"""The target point method's algebra (agents/policies/target_point.py): the STM blocks, the ΔV that minimises the
cost of Ikenaga et al. (2017, eqs. 2-6), the deviation, and the errors that name the argument."""
from __future__ import annotations

import numpy as np
import pytest

from agents.policies.target_point import stm_blocks, tpm_cost, tpm_delta_v, tpm_deviation

RNG = np.random.default_rng(7)
PHIS = [np.eye(6) + 0.1 * RNG.standard_normal((6, 6)) for _ in range(4)]
P0, E0 = np.array([100.0, -50.0, 20.0]), np.array([0.01, 0.02, -0.005])
Q, R, S = np.array([1e6, 2e6, 3e6]), np.diag([1.0, 2.0, 0.5]), np.array([[2.0, 0.1, 0.0], [0.1, 1.0, 0.0],
                                                                          [0.0, 0.0, 3.0]])


def test_stm_blocks_are_the_four_3x3_quarters():
    phi = np.arange(36.0).reshape(6, 6)
    a, b, c, d = stm_blocks(phi)
    assert np.array_equal(np.block([[a, b], [c, d]]), phi)


def test_delta_v_minimises_the_cost_and_deviation_is_eq3():
    dv = tpm_delta_v(*PHIS, P0, E0, Q, R, S)
    j0 = tpm_cost(*PHIS, P0, E0, dv, Q, R, S)
    for k in range(3):
        for h in (1e-5, -1e-5):
            step = np.zeros(3)
            step[k] = h
            assert tpm_cost(*PHIS, P0, E0, dv + step, Q, R, S) > j0
    # eq. (3) from the blocks, and the cost from its definition with distinct weights (a swap of R and S shows)
    a10, b10, _, _ = stm_blocks(PHIS[0])
    b1t = stm_blocks(PHIS[2])[1]
    m1 = b10 @ E0 + b1t @ dv + a10 @ P0
    assert np.allclose(tpm_deviation(PHIS[0], PHIS[2], P0, E0, dv), m1, rtol=1e-14)
    m2 = tpm_deviation(PHIS[1], PHIS[3], P0, E0, dv)
    assert j0 == pytest.approx(dv @ np.diag(Q) @ dv + m1 @ R @ m1 + m2 @ S @ m2, rel=1e-14)


@pytest.mark.parametrize("bad,arg,match", [
    ("phi", 0, "phi_t1_t0 must be a 6x6"), ("phi", 1, "phi_t2_t0 must be a 6x6"), ("phi", 2, "phi_t1_t must be"),
    ("phi", 3, "phi_t2_t must be"), ("nan_phi", 0, "phi_t1_t0 contains non-finite"),
    ("p0", 4, "p0 must be of shape"), ("e0", 5, "e0 must be of shape"), ("nan_e0", 5, "e0 contains non-finite"),
    ("Q", 6, "Q must be a 3x3"), ("R", 7, "R must be a 3x3"), ("S", 8, "S must be a 3x3"),
    ("nan_R", 7, "R contains non-finite"), ("asym_S", 8, "S must be symmetric")])
def test_tpm_input_errors_name_the_argument(bad, arg, match):
    args = [*PHIS, P0, E0, Q, R, S]
    args[arg] = {"phi": np.eye(5), "nan_phi": np.full((6, 6), np.nan), "p0": np.zeros(2), "e0": np.zeros(4),
                 "nan_e0": np.array([0.0, np.nan, 0.0]), "Q": np.eye(2), "R": np.zeros(4), "S": np.ones((3, 2)),
                 "nan_R": np.array([1.0, np.inf, 1.0]),
                 # asymmetric by 1e-9 relative: refused (only rounding-level asymmetry, 1e-12, is tolerated)
                 "asym_S": np.array([[2.0, 0.1 * (1 + 1e-9), 0.0], [0.1, 1.0, 0.0], [0.0, 0.0, 3.0]])}[bad]
    with pytest.raises(ValueError, match=match):
        tpm_delta_v(*args)
    if bad in ("nan_e0", "e0"):
        with pytest.raises(ValueError, match=match):
            tpm_deviation(PHIS[0], PHIS[2], P0, args[5], np.zeros(3))
    with pytest.raises(ValueError, match="phi must be a 6x6"):
        stm_blocks(np.eye(3))
    with pytest.raises(ValueError, match="dv must be of shape"):
        tpm_cost(*PHIS, P0, E0, np.zeros(2), Q, R, S)


def test_weight_symmetry_tolerance_scales_with_the_entries():
    big = np.diag([1e6, 1e6, 1e6]) + np.array([[0, 1.0, 0], [1.0 + 1e-7, 0, 0], [0, 0, 0]])  # 1e-7 absolute, 1e-7 rel
    with pytest.raises(ValueError, match="symmetric"):
        tpm_delta_v(*PHIS, P0, E0, big, R, S)
    ok = S.copy()
    ok[0, 1] *= 1 + 1e-14  # rounding-level asymmetry is accepted
    tpm_delta_v(*PHIS, P0, E0, Q, R, ok)


def test_tpm_deviation_and_cost_errors_name_the_argument():
    args = [PHIS[0], PHIS[2], P0, E0, np.zeros(3)]
    for i, name in ((0, "phi_ti_t0"), (1, "phi_ti_t")):
        bad = list(args)
        bad[i] = np.eye(2)
        with pytest.raises(ValueError, match=f"{name} must be a 6x6"):
            tpm_deviation(*bad)
    for i, name in ((2, "p0"), (4, "dv")):
        bad = list(args)
        bad[i] = np.zeros(2)
        with pytest.raises(ValueError, match=f"{name} must be of shape"):
            tpm_deviation(*bad)
    for i, name in ((7, "Q"), (8, "R"), (9, "S")):
        cost_args = [*PHIS, P0, E0, np.zeros(3), Q, R, S]
        cost_args[i] = np.eye(2)
        with pytest.raises(ValueError, match=f"{name} must be a 3x3"):
            tpm_cost(*cost_args)
