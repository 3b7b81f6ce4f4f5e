"""Target point method (Ikenaga et al. 2017 §3, after Howell & Pernicka 1993): the planning math as pure functions.

All vectors are in EME2000 and SI units: positions [m], velocities and ΔV [m/s]. Φ(t_b, t_a) are 6×6
state transition matrices of the state (r, v) (e.g. from
:func:`geosk_env.dynamics.stm.stm_finite_difference`), split as in seed eq. (2)::

    Φ(t_b, t_a) = [[A_{t_b t_a}, B_{t_b t_a}],     A: ∂r(t_b)/∂r(t_a) [-],  B: ∂r(t_b)/∂v(t_a) [s]
                   [C_{t_b t_a}, D_{t_b t_a}]]

Linearised position deviation from the nominal at the target epoch t_i (seed eq. 3)::

    m_{t_i} = B_{t_i t0} e(t0) + B_{t_i t} ΔV_c(t) + A_{t_i t0} p(t0)

cost (eq. 4)  J = ΔVᵀ Q ΔV + m_{t1}ᵀ R m_{t1} + m_{t2}ᵀ S m_{t2},
optimum (eq. 5)  ΔV = −(Q + B_{t1t}ᵀ R B_{t1t} + B_{t2t}ᵀ S B_{t2t})⁻¹
                      [(B_{t1t}ᵀ R B_{t1t0} + B_{t2t}ᵀ S B_{t2t0}) e(t0) + (B_{t1t}ᵀ R A_{t1t0} + B_{t2t}ᵀ S A_{t2t0}) p(t0)].

Interpretation where the seed is ambiguous (our reading, stated here so it can be checked):

* p(t0), e(t0) are the *actual − nominal* position and velocity at t0, and m_{t_i} is actual − nominal
  position at t_i; the nominal is assumed to be a solution of the dynamics (the linearisation is about it).
* Only positions are targeted at t1, t2, so eq. (3) has no C, D blocks (they would give velocity
  deviations, which the cost does not weigh).
* Eq. (5) is the stationary point of eq. (4) only for symmetric Q, R, S (the seed's are diagonal) and
  is a minimum when Q + B_{t1t}ᵀRB_{t1t} + B_{t2t}ᵀSB_{t2t} is positive definite; we symmetrise nothing
  and require diagonal/symmetric weights.
* Units of Q, R, S are not stated; we assume SI (ΔV in m/s, m in m), which makes Table 4's
  Q ~ 1e10 give ΔV ~ 1e-4..1e-3 m/s for km-level deviations, consistent with ΔV_min = 1e-4 m/s (Table 6).
* ΔV is impulsive at t (no execution error, seed §3): it enters m_{t_i} only through B_{t_i t}. With
  real-time navigation the plan is made from the current state, t0 = t, so Φ(t_i, t0) = Φ(t_i, t); the
  general t0 ≤ t form of the seed is kept (then the nominal must be propagated over [t0, t] without ΔV).
"""
from __future__ import annotations

import numpy as np

__all__ = ["stm_blocks", "tpm_deviation", "tpm_cost", "tpm_delta_v"]


def _finite(x, name: str, shape: tuple[int, ...], what: str) -> np.ndarray:
    """``x`` as a float array of ``shape`` with finite entries; ValueError naming ``name`` otherwise."""
    a = np.asarray(x, dtype=float)
    if a.shape != shape:
        raise ValueError(f"{name} must be {what}, got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} contains non-finite entries: {a}")
    return a


def _phi(x, name: str) -> np.ndarray:
    return _finite(x, name, (6, 6), "a 6x6 state transition matrix")


def _vec3(x, name: str) -> np.ndarray:
    return _finite(x, name, (3,), "of shape (3,)")


def _weight(x, name: str) -> np.ndarray:
    """A 3×3 symmetric weight, or its diagonal given as (3,)."""
    a = np.asarray(x, dtype=float)
    if a.shape == (3,):
        a = np.diag(a)
    _finite(a, name, (3, 3), "a 3x3 matrix or its diagonal (3,)")
    if not np.all(np.abs(a - a.T) <= 1e-12 * np.abs(a.T)):  # np.allclose(a, a.T, rtol=1e-12, atol=0), 10× cheaper
        raise ValueError(f"{name} must be symmetric (eq. 5 is the optimum of eq. 4 only then)")
    return a


def stm_blocks(phi) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(A, B, C, D) 3×3 blocks of a 6×6 Φ (seed eq. 2)."""
    p = _phi(phi, "phi")
    return p[:3, :3], p[:3, 3:], p[3:, :3], p[3:, 3:]


def tpm_deviation(phi_ti_t0, phi_ti_t, p0, e0, dv) -> np.ndarray:
    """m_{t_i} [m] of eq. (3): B_{t_i t0} e(t0) + B_{t_i t} ΔV + A_{t_i t0} p(t0)."""
    a_i0, b_i0, _, _ = stm_blocks(_phi(phi_ti_t0, "phi_ti_t0"))
    _, b_it, _, _ = stm_blocks(_phi(phi_ti_t, "phi_ti_t"))
    return b_i0 @ _vec3(e0, "e0") + b_it @ _vec3(dv, "dv") + a_i0 @ _vec3(p0, "p0")


def tpm_cost(phi_t1_t0, phi_t2_t0, phi_t1_t, phi_t2_t, p0, e0, dv, Q, R, S) -> float:
    """J of eq. (4) for a given ΔV [m/s]: ΔVᵀQΔV + m_{t1}ᵀ R m_{t1} + m_{t2}ᵀ S m_{t2}.

    ``phi_ti_t0`` = Φ(t_i, t0), ``phi_ti_t`` = Φ(t_i, t) (6×6); ``p0`` [m], ``e0`` [m/s] actual − nominal at
    t0; Q, R, S 3×3 symmetric (or their diagonals).
    """
    Qm, Rm, Sm = _weight(Q, "Q"), _weight(R, "R"), _weight(S, "S")
    dv = _vec3(dv, "dv")
    m1 = tpm_deviation(phi_t1_t0, phi_t1_t, p0, e0, dv)
    m2 = tpm_deviation(phi_t2_t0, phi_t2_t, p0, e0, dv)
    return float(dv @ Qm @ dv + m1 @ Rm @ m1 + m2 @ Sm @ m2)


def tpm_delta_v(phi_t1_t0, phi_t2_t0, phi_t1_t, phi_t2_t, p0, e0, Q, R, S) -> np.ndarray:
    """Optimal impulsive correction ΔV_c(t) (3,) [m/s, EME2000] of eq. (5), the minimiser of eq. (4).

    Arguments as in :func:`tpm_cost`. Solved with ``np.linalg.solve`` (no explicit inverse); raises
    ``np.linalg.LinAlgError`` if the normal matrix is singular.
    """
    Qm, Rm, Sm = _weight(Q, "Q"), _weight(R, "R"), _weight(S, "S")
    p0, e0 = _vec3(p0, "p0"), _vec3(e0, "e0")
    a10, b10, _, _ = stm_blocks(_phi(phi_t1_t0, "phi_t1_t0"))
    a20, b20, _, _ = stm_blocks(_phi(phi_t2_t0, "phi_t2_t0"))
    _, b1t, _, _ = stm_blocks(_phi(phi_t1_t, "phi_t1_t"))
    _, b2t, _, _ = stm_blocks(_phi(phi_t2_t, "phi_t2_t"))
    lhs = Qm + b1t.T @ Rm @ b1t + b2t.T @ Sm @ b2t
    rhs = (b1t.T @ Rm @ b10 + b2t.T @ Sm @ b20) @ e0 + (b1t.T @ Rm @ a10 + b2t.T @ Sm @ a20) @ p0
    return -np.linalg.solve(lhs, rhs)
