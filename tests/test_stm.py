"""The state transition matrix (geosk_env/dynamics/stm.py) and the target point method math (agents/policies/target_point.py).

Tolerances: the finite-difference STM at the default steps (100 m, 1e-2 m/s) agrees with the variational
STM to ~2e-10 blockwise over 0.35 day (module docstring sweep); we assert 1e-6, which leaves four decades
for integrator-setting changes yet is far below the J2-vs-Kepler STM difference (~1.3e-4) and any
wrong-sign/block/scale error (O(1)). The symplectic defect of the variational STM is ~7e-13 and of the FD
STM ~1.5e-9 (nondimensional), against 1e-8.
"""
from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import minimize

from agents.policies.target_point import stm_blocks, tpm_cost, tpm_delta_v, tpm_deviation
from geosk_env.dynamics import stm
from geosk_env.dynamics.propagator import FORCE_MODEL_PRESETS, Propagator
from geosk_env.dynamics.station import StationPoint

EPOCH = "2024-03-21T12:00:00Z"
DAY = 86400.0
T1, T2 = 0.15 * DAY, 0.35 * DAY  # Ikenaga et al. 2017 Table 6: Δt1, Δt2
Q2 = np.diag([5.0e10, 5.0e10, 4.0e10])  # Ikenaga et al. 2017 Table 4, Case-2
R2 = S2 = np.diag([1.0, 1.0, 2.0])


@pytest.fixture(scope="module")
def props():
    return {name: Propagator(EPOCH, (0.0, T2 + 60.0), FORCE_MODEL_PRESETS[name]) for name in ("two-body", "j2", "full")}


@pytest.fixture(scope="module")
def x0(props):
    return StationPoint().state_eme2000(props["full"].epoch, 0.0)


def _variational(prop, r0, v0, j2):
    pole = prop.frame_table.rotation(0.0)[:, 2]  # the propagator's J2 axis (ITRF z) in EME2000
    return stm.stm_two_body_variational(r0, v0, [T1, T2], gm=prop.geopotential.gm_m3ps2 if prop.geopotential
                                        else stm.GM_EARTH_EGM96, j2=j2, pole_eme2000=pole)


@pytest.mark.parametrize("preset", ["two-body", "j2"])
def test_fd_stm_matches_variational(props, x0, preset):
    prop = props[preset]
    r0, v0 = x0
    j2 = stm.j2_from_field() if preset == "j2" else 0.0
    fd = stm.stm_finite_difference(prop, r0, v0, 0.0, [T1, T2])
    ref = _variational(prop, r0, v0, j2)
    assert fd.phi.shape == (2, 6, 6) and fd.x_nominal.shape == (2, 6)
    for k in range(2):
        err = stm.block_relative_errors(fd.phi[k], ref[k])
        assert max(err.values()) < 1e-6, (preset, k, err)
    if preset == "j2":  # the check discriminates: J2 changes the STM far more than the tolerance
        kep = stm.stm_two_body_variational(r0, v0, T2)
        assert max(stm.block_relative_errors(kep, ref[1]).values()) > 1e-5


def test_fd_stm_linear_prediction_full_model(props, x0):
    prop = props["full"]
    r0, v0 = x0
    fd = stm.stm_finite_difference(prop, r0, v0, 0.0, T2)
    u = np.ones(3) / np.sqrt(3.0)
    dx = np.concatenate([100.0 * u, 0.01 * u])  # |δr| = 100 m, |δv| = 0.01 m/s
    y = np.array([np.r_[r0, v0, 4500.0], np.r_[r0 + dx[:3], v0 + dx[3:], 4500.0]])
    out, _ = prop.propagate_batch(y, 0.0, T2)
    true = out[1, 0, :6] - out[0, 0, :6]
    np.testing.assert_allclose(fd.x_nominal[0], out[0, 0, :6], rtol=0, atol=1e-9)
    lin = fd.phi[0] @ dx
    for sl in (slice(0, 3), slice(3, 6)):
        assert np.linalg.norm(lin[sl] - true[sl]) < 0.01 * np.linalg.norm(true[sl])


def test_symplectic(props, x0):
    r0, v0 = x0
    rn = float(np.linalg.norm(r0))
    var = stm.stm_two_body_variational(r0, v0, [T1, T2])
    fd = stm.stm_finite_difference(props["two-body"], r0, v0, 0.0, [T1, T2]).phi
    for k in range(2):
        assert stm.symplectic_defect(var[k], rn) < 1e-8
        assert stm.symplectic_defect(fd[k], rn) < 1e-8
    # the identity is symplectic: its defect is only the rounding of x / L * L on the diagonal (a few ulp; exactly 0
    # on some CPUs, 1.1e-16 on another, with L from the fixture's state)
    assert stm.symplectic_defect(np.eye(6), rn) <= 4 * np.finfo(float).eps


def test_stm_input_errors(props, x0):
    r0, v0 = x0
    prop = props["two-body"]
    with pytest.raises(ValueError):
        stm.stm_finite_difference(prop, r0[:2], v0, 0.0, T1)
    with pytest.raises(ValueError):
        stm.stm_finite_difference(prop, np.r_[np.nan, r0[1:]], v0, 0.0, T1)
    with pytest.raises(ValueError):
        stm.stm_finite_difference(prop, r0, v0, 100.0, [50.0, 200.0])  # t_out before t0
    with pytest.raises(ValueError):
        stm.stm_finite_difference(prop, r0, v0, 0.0, [200.0, 100.0])  # decreasing
    with pytest.raises(ValueError):
        stm.stm_finite_difference(prop, r0, v0, 0.0, T1, dr_m=0.0)
    with pytest.raises(ValueError):
        stm.stm_two_body_variational(r0, v0, -1.0)
    with pytest.raises(ValueError):
        stm.stm_two_body_variational(r0, np.r_[v0, 0.0], 10.0)
    with pytest.raises(ValueError):
        stm.stm_two_body_variational(r0, v0, [np.nan])
    assert stm.stm_two_body_variational(r0, v0, 10.0).shape == (6, 6)


# -- target point method ------------------------------------------------------------------------------------

def _random_phi(rng, b_scale):
    phi = rng.normal(size=(6, 6))
    phi[:3, 3:] *= b_scale  # B [s]
    phi[3:, :3] /= b_scale  # C [1/s]
    return phi


@pytest.mark.parametrize("b_scale", [1.0e4, 3.0e5])  # GEO-like B (Q dominates); large B (all terms matter)
def test_tpm_delta_v_is_the_minimiser(b_scale):
    rng = np.random.default_rng(7)
    for _ in range(3):
        p10, p20, p1t, p2t = (_random_phi(rng, b_scale) for _ in range(4))
        p0 = rng.normal(size=3) * 2000.0
        e0 = rng.normal(size=3) * 0.1
        dv = tpm_delta_v(p10, p20, p1t, p2t, p0, e0, Q2, R2, S2)
        # direct minimisation of eq. (4) in scaled variables (dv = s·u, s a fixed 1 cm/s, independent of
        # eq. 5) and normalised cost; reaches ~1e-9 (GEO-like B) to ~1e-11 (large B) relative
        s = 0.01
        j0 = tpm_cost(p10, p20, p1t, p2t, p0, e0, np.zeros(3), Q2, R2, S2)
        res = minimize(lambda u: tpm_cost(p10, p20, p1t, p2t, p0, e0, s * u, Q2, R2, S2) / j0,
                       np.zeros(3), method="BFGS", jac="3-point", options={"gtol": 1e-13, "maxiter": 1000})
        dv_num = s * res.x
        assert np.linalg.norm(dv_num - dv) < 1e-6 * np.linalg.norm(dv), (dv, dv_num, res.message)
        # and it is the stationary point: J increases along any direction
        j_opt = tpm_cost(p10, p20, p1t, p2t, p0, e0, dv, Q2, R2, S2)
        for d in np.eye(3):
            assert tpm_cost(p10, p20, p1t, p2t, p0, e0, dv + 1e-3 * s * d, Q2, R2, S2) > j_opt


def test_tpm_deviation_blocks():
    rng = np.random.default_rng(1)
    p_i0, p_it = _random_phi(rng, 1e4), _random_phi(rng, 1e4)
    p0, e0, dv = rng.normal(size=3), rng.normal(size=3), rng.normal(size=3)
    a, b, _, _ = stm_blocks(p_i0)
    m = tpm_deviation(p_i0, p_it, p0, e0, dv)
    np.testing.assert_allclose(m, b @ e0 + p_it[:3, 3:] @ dv + a @ p0, rtol=1e-14)
    # t0 = t: eq. (3) is the position part of Φ(t_i, t)·[p0, e0 + ΔV]
    np.testing.assert_allclose(tpm_deviation(p_it, p_it, p0, e0, dv), (p_it @ np.r_[p0, e0 + dv])[:3], rtol=1e-12)
    with pytest.raises(ValueError):
        tpm_delta_v(p_i0[:5], p_i0, p_it, p_it, p0, e0, Q2, R2, S2)
    with pytest.raises(ValueError):
        tpm_delta_v(p_i0, p_i0, p_it, p_it, np.r_[np.nan, 0, 0], e0, Q2, R2, S2)
    with pytest.raises(ValueError):
        tpm_cost(p_i0, p_i0, p_it, p_it, p0, e0, dv, np.ones((3, 3)) + np.triu(np.ones((3, 3))), R2, S2)
    np.testing.assert_allclose(tpm_delta_v(p_i0, p_i0, p_it, p_it, p0, e0, np.diag(Q2), np.diag(R2), [1, 1, 2]),
                               tpm_delta_v(p_i0, p_i0, p_it, p_it, p0, e0, Q2, R2, S2), rtol=1e-14)


def test_tpm_delta_v_reduces_deviation_in_propagator(props, x0):
    """Impulsive eq. (5) ΔV at t = t0 for a state 2 km (radially) off the nominal, full model."""
    prop = props["full"]
    r0, v0 = x0
    fd = stm.stm_finite_difference(prop, r0, v0, 0.0, [T1, T2])
    p0 = 2000.0 * r0 / np.linalg.norm(r0)
    e0 = np.zeros(3)
    phi1, phi2 = fd.phi
    dv = tpm_delta_v(phi1, phi2, phi1, phi2, p0, e0, Q2, R2, S2)
    assert 1e-4 < np.linalg.norm(dv) < 0.1
    y = np.array([np.r_[r0, v0, 4500.0], np.r_[r0 + p0, v0, 4500.0], np.r_[r0 + p0, v0 + dv, 4500.0]])
    out, _ = prop.propagate_batch(y, 0.0, T2, t_out=np.tile([T1, T2], (3, 1)))
    m_free = out[1, :, :3] - out[0, :, :3]
    m_dv = out[2, :, :3] - out[0, :, :3]
    for k in range(2):
        assert np.linalg.norm(m_dv[k]) < np.linalg.norm(m_free[k])
        # the linear model of eq. (3) predicts the propagated deviation to < 0.1 %
        m_lin = tpm_deviation(fd.phi[k], fd.phi[k], p0, e0, dv)
        assert np.linalg.norm(m_lin - m_dv[k]) < 1e-3 * np.linalg.norm(m_dv[k])
    # the realised cost (eq. 4 with propagated deviations) drops
    j = lambda m, d: d @ Q2 @ d + m[0] @ R2 @ m[0] + m[1] @ S2 @ m[1]
    assert j(m_dv, dv) < j(m_free, np.zeros(3))


def test_velocity_columns_only(props, x0):
    """columns="velocity" (what the target point method uses) gives the same ∂x/∂v0 from 7 spacecraft, not 13."""
    prop = props["full"]
    r0, v0 = x0
    full = stm.stm_finite_difference(prop, r0, v0, 0.0, [T1, T2])
    vel = stm.stm_finite_difference(prop, r0, v0, 0.0, [T1, T2], columns="velocity")
    assert np.array_equal(vel.phi[:, :, 3:], full.phi[:, :, 3:])
    assert np.all(np.isnan(vel.phi[:, :, :3]))
    assert np.array_equal(vel.x_nominal, full.x_nominal)
    with pytest.raises(ValueError, match="columns"):
        stm.stm_finite_difference(prop, r0, v0, 0.0, [T1], columns="position")


def test_looser_planning_tolerance_keeps_the_stm(x0):
    """The target point method plans with rtol 1e-10, atol 1e-2 m (agents/policies/tpm.py): its B blocks agree with the
    default-tolerance ones to 1e-6 relative, and the free drift to 0.1 m after 0.35 d — far below the GPS fix's
    own 0.05 m/s × 0.35 d ≈ 1.5 km prediction error."""
    from dataclasses import replace

    from geosk_env.dynamics.propagator import IntegratorSettings

    r0, v0 = x0
    ref_prop = Propagator(EPOCH, (0.0, T2 + 60.0), FORCE_MODEL_PRESETS["full"])
    loose = replace(IntegratorSettings(), rtol=1e-10, atol_position_m=1e-2, atol_velocity_mps=1e-6)
    loose_prop = Propagator(EPOCH, (0.0, T2 + 60.0), FORCE_MODEL_PRESETS["full"], integrator=loose)
    a = stm.stm_finite_difference(ref_prop, r0, v0, 0.0, [T1, T2], columns="velocity")
    b = stm.stm_finite_difference(loose_prop, r0, v0, 0.0, [T1, T2], columns="velocity")
    for k in range(2):
        bb_ref, bb = a.phi[k, :3, 3:], b.phi[k, :3, 3:]
        assert np.max(np.abs(bb - bb_ref)) / np.max(np.abs(bb_ref)) < 1e-6
    assert np.max(np.abs(a.x_nominal[:, :3] - b.x_nominal[:, :3])) < 0.1
