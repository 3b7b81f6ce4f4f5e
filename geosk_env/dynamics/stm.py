"""State transition matrix Φ(t, t0) of the propagator's dynamics (Ikenaga et al. 2017 §3, eq. 2), frame EME2000.

Φ(t, t0) = ∂x(t)/∂x(t0) for the 6-state x = (r [m], v [m/s]) in EME2000, mass held fixed and no thrust.
Blocks (Ikenaga et al. 2017 eq. 2)::

    Φ = [[A, B],      A = ∂r/∂r0 [-],   B = ∂r/∂v0 [s]
         [C, D]]      C = ∂v/∂r0 [1/s], D = ∂v/∂v0 [-]

Two routes:

* :func:`stm_finite_difference` — the STM of the *full* model (whatever :class:`ForceModel` the
  :class:`Propagator` was built with) by central differences of the propagator itself: the nominal and
  12 perturbed initial states (±δ on each component) in ONE ``propagate_batch`` call (13 spacecraft),
  evaluated at any number of output times, so one call gives Φ(t_i, t0) for all target epochs.
* :func:`stm_two_body_variational` — the variational equations dΦ/dt = [[0, I], [G(r), 0]] Φ of the
  two-body (+ optional J2) model, integrated with scipy's ``solve_ivp`` (DOP853, rtol 1e-12): an
  independent check of the first.

Choice of the finite-difference steps (δr, δv)
---------------------------------------------
The central difference has truncation error ≈ δ²/6 · ∂³x/∂x0³ (relative: ∝ (δr/|r|)² times the
secular along-track growth of the flow's higher derivatives) — it favours small δ. The other error is
the integration (and rounding) noise ε of each propagated state divided by 2δ: ε/δ, which favours
large δ. δv is tied to δr by ~ the mean motion, δv = 1e-4 /s · δr (GEO n = 7.3e-5 /s), so both
halves of the state are perturbed by a similar relative amount.

Measured sweep (GEO at 143°E, 2024-03-21T12:00Z, 0.35 day = seed Δt2, default ``IntegratorSettings``;
error = max over the blocks A, B, C, D of ‖Φ_FD − Φ_var‖_max / ‖Φ_var‖_max, Φ_var from
:func:`stm_two_body_variational` with the matching μ, J2 and pole; δv = 1e-4 /s · δr)::

    δr [m]   δv [m/s]   two-body   J2
    0.01     1e-6       3.0e-06    6.5e-07
    0.1      1e-5       2.2e-07    1.2e-07
    1        1e-4       9.7e-09    1.1e-08
    10       1e-3       2.0e-09    1.6e-09
    100      1e-2       1.9e-10    1.4e-10   <- default
    1000     1e-1       1.3e-08    1.3e-08
    1e4      1.0        1.3e-06    1.3e-06

Below ~100 m the error falls as 1/δ (integration noise ε/δ: the perturbed trajectories take their own
adaptive step sequences); above it rises as δ² (truncation: ×100 per decade). The
defaults δr = 100 m, δv = 1e-2 m/s sit at the measured minimum (also 1.1e-10..1.9e-10 at 0.15 day);
1 m / 1e-4 m/s gives ~1e-8 at 0.35 day but 1.3e-6 (block A) at 0.15 day — the noise term varies along
the trajectory, another reason to stay off the 1/δ slope. Rerun with
``python -m geosk_env.dynamics.stm``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .constants import GM_EARTH_EGM96, R_EARTH_EGM96, SECONDS_PER_DAY

DEFAULT_DR_M = 100.0
DEFAULT_DV_MPS = 1.0e-2


@dataclass
class FiniteDifferenceSTM:
    """Result of :func:`stm_finite_difference`.

    ``t_s`` (M,) output times [TT s after the propagator epoch]; ``phi`` (M, 6, 6) Φ(t_s[i], t0_s);
    ``x_nominal`` (M, 6) the nominal EME2000 state [m, m/s] at ``t_s``; ``t0_s`` the initial time.
    """

    t0_s: float
    t_s: np.ndarray
    phi: np.ndarray
    x_nominal: np.ndarray


def _state6(r0, v0, name: str = "state") -> np.ndarray:
    r0 = np.asarray(r0, dtype=float)
    v0 = np.asarray(v0, dtype=float)
    if r0.shape != (3,) or v0.shape != (3,):
        raise ValueError(f"{name}: r0 and v0 must have shape (3,), got {r0.shape}, {v0.shape}")
    x = np.concatenate([r0, v0])
    if not np.all(np.isfinite(x)):
        raise ValueError(f"{name}: r0/v0 must be finite, got r0={r0}, v0={v0}")
    if np.linalg.norm(r0) == 0.0:
        raise ValueError(f"{name}: r0 must be non-zero")
    return x


def _times(t, name: str) -> tuple[np.ndarray, bool]:
    arr = np.asarray(t, dtype=float)
    scalar = arr.ndim == 0
    arr = arr.reshape(-1)
    if arr.size == 0 or not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be a non-empty array of finite times [s], got {t!r}")
    if np.any(np.diff(arr) < 0):
        raise ValueError(f"{name} must be non-decreasing, got {t!r}")
    return arr, scalar


def stm_finite_difference(prop, r0_eme2000_m, v0_eme2000_mps, t0_s: float, t_out_s, mass_kg: float | None = None,
                          dr_m: float = DEFAULT_DR_M, dv_mps: float = DEFAULT_DV_MPS,
                          parallel: bool = False, columns: str = "all") -> FiniteDifferenceSTM:
    """Φ(t_out_s[i], t0_s) of ``prop``'s full force model by central differences of the propagator.

    Parameters
    ----------
    prop : :class:`geosk_env.dynamics.propagator.Propagator` (its force model, epoch and integrator).
    r0_eme2000_m, v0_eme2000_mps : (3,) nominal state at ``t0_s`` in EME2000 [m, m/s].
    t0_s : initial time [TT s after ``prop.epoch``].
    t_out_s : scalar or (M,) non-decreasing output times ≥ ``t0_s`` [TT s after the epoch].
    mass_kg : spacecraft mass, held fixed (only SRP depends on it); default ``prop.spacecraft.mass_kg``.
    dr_m, dv_mps : central-difference steps on position and velocity (see the module docstring sweep).
    parallel : split the 13-spacecraft batch over threads.
    columns : ``"all"`` (Φ entire) or ``"velocity"`` — only the columns ∂x/∂v0 (blocks B and D; 7 spacecraft, about
        half the cost; the columns ∂x/∂r0 of ``phi`` are then NaN). The target point method needs only B.

    One ``propagate_batch`` call, 13 spacecraft (nominal + 12 perturbed), no thrust. Returns a
    :class:`FiniteDifferenceSTM` with ``phi`` shaped (M, 6, 6) (M = 1 for a scalar ``t_out_s``).
    """
    if columns not in ("all", "velocity"):
        raise ValueError(f"columns must be 'all' or 'velocity', got {columns!r}")
    x0 = _state6(r0_eme2000_m, v0_eme2000_mps)
    t0 = float(t0_s)
    if not math.isfinite(t0):
        raise ValueError(f"t0_s must be finite, got {t0_s!r}")
    t_out, _ = _times(t_out_s, "t_out_s")
    if t_out[0] < t0:
        raise ValueError(f"t_out_s starts at {t_out[0]} s, before t0_s = {t0} s")
    for name, d in (("dr_m", dr_m), ("dv_mps", dv_mps)):
        if not (isinstance(d, (int, float, np.floating)) and math.isfinite(d) and d > 0.0):
            raise ValueError(f"{name} must be a finite number > 0, got {d!r}")
    m = float(prop.spacecraft.mass_kg if mass_kg is None else mass_kg)
    if not (math.isfinite(m) and m > 0.0):
        raise ValueError(f"mass_kg must be finite and > 0, got {mass_kg!r}")
    steps = np.array([dr_m] * 3 + [dv_mps] * 3, dtype=float)
    cols = list(range(6)) if columns == "all" else [3, 4, 5]
    y0 = np.zeros((1 + 2 * len(cols), 7))
    y0[:, :6] = x0
    y0[:, 6] = m
    for i, j in enumerate(cols):
        y0[1 + 2 * i, j] += steps[j]
        y0[2 + 2 * i, j] -= steps[j]
    nb = y0.shape[0]
    t_end = float(t_out[-1])
    out, _ = prop.propagate_batch(y0, np.full(nb, t0), np.full(nb, t_end), t_out=np.tile(t_out, (nb, 1)),
                                  parallel=parallel)
    x = out[:, :, :6]  # (1 + 2·ncols, M, 6)
    phi = np.full((t_out.size, 6, 6), np.nan)
    for i, j in enumerate(cols):
        phi[:, :, j] = (x[1 + 2 * i] - x[2 + 2 * i]) / (2.0 * steps[j])
    return FiniteDifferenceSTM(t0, t_out.copy(), phi, x[0].copy())


def j2_from_field() -> float:
    """J2 = −C20 (unnormalized) = −√5 C̄20 of the EGM96 field the propagator loads."""
    from .gravity import load_gravity_field
    return float(-math.sqrt(5.0) * load_gravity_field(2).cbar[2, 0])


def gravity_gradient(r: np.ndarray, gm: float, j2: float = 0.0, radius_m: float = R_EARTH_EGM96,
                     pole=(0.0, 0.0, 1.0)) -> tuple[np.ndarray, np.ndarray]:
    """Acceleration (3,) [m/s²] and its gradient G = ∂a/∂r (3, 3) [1/s²] of −μ r/r³ + J2 about ``pole``.

    a_J2 = f [(r⁻⁵ − 5 z² r⁻⁷) r + 2 z r⁻⁵ k], f = −(3/2) J2 μ R², z = k·r, k the unit pole.
    """
    k = np.asarray(pole, dtype=float)
    rn = math.sqrt(float(r @ r))
    acc = -gm / rn**3 * r
    grad = gm / rn**3 * (3.0 * np.outer(r, r) / rn**2 - np.eye(3))
    if j2 != 0.0:
        f = -1.5 * j2 * gm * radius_m**2
        z = float(k @ r)
        r5, r7, r9 = rn**-5, rn**-7, rn**-9
        g = r5 - 5.0 * z * z * r7
        acc = acc + f * (g * r + 2.0 * z * r5 * k)
        dg = (-5.0 * r7 + 35.0 * z * z * r9) * r - 10.0 * z * r7 * k
        grad = grad + f * (g * np.eye(3) + np.outer(r, dg) + 2.0 * r5 * np.outer(k, k) - 10.0 * z * r7 * np.outer(k, r))
    return acc, grad


def stm_two_body_variational(r0, v0, t, gm: float = GM_EARTH_EGM96, j2: float = 0.0,
                             radius_m: float = R_EARTH_EGM96, pole_eme2000=(0.0, 0.0, 1.0),
                             rtol: float = 1e-12) -> np.ndarray:
    """Φ(t0 + t, t0) of the two-body (+ J2) model from its variational equations (scipy DOP853).

    Parameters
    ----------
    r0, v0 : (3,) EME2000 state at t0 [m, m/s].
    t : scalar or (M,) non-decreasing elapsed times ≥ 0 [s] since t0.
    gm : μ [m³/s²] (default EGM96, as the propagator). j2 : unnormalized J2 (0: Kepler only; the
        propagator's EGM96 value is :func:`j2_from_field`). radius_m : reference radius of J2 [m].
    pole_eme2000 : unit vector of the J2 symmetry axis in EME2000. The propagator evaluates J2 in ITRF,
        so its axis is the ITRF z axis (the CIP, ~0.3° from EME2000 z in 2024 by precession): pass
        ``prop.frame_table.rotation(t0)[:, 2]`` to match it (its drift over a day, ~1e-6 rad, is ignored).
    rtol : relative tolerance; the problem is scaled by L = |r0|, T = sqrt(L³/μ) so atol = 1e-3·rtol.

    Returns Φ (6, 6) for a scalar ``t``, else (M, 6, 6). Mixed units as in the module docstring.
    """
    from scipy.integrate import solve_ivp

    x0 = _state6(r0, v0, "stm_two_body_variational")
    ts, scalar = _times(t, "t")
    if ts[0] < 0.0:
        raise ValueError(f"t must be >= 0 (elapsed seconds since t0), got {t!r}")
    for name, val in (("gm", gm), ("radius_m", radius_m), ("rtol", rtol)):
        if not (math.isfinite(val) and val > 0.0):
            raise ValueError(f"{name} must be finite and > 0, got {val!r}")
    if not math.isfinite(j2):
        raise ValueError(f"j2 must be finite, got {j2!r}")
    k = np.asarray(pole_eme2000, dtype=float).reshape(-1)
    if k.shape != (3,) or not np.all(np.isfinite(k)) or np.linalg.norm(k) == 0.0:
        raise ValueError(f"pole_eme2000 must be 3 finite numbers, not all zero, got {pole_eme2000!r}")
    k = k / np.linalg.norm(k)
    L = float(np.linalg.norm(x0[:3]))
    T = math.sqrt(L**3 / gm)
    V = L / T
    # nondimensional: μ = 1, R → R/L; Φ_nd = S⁻¹ Φ S with S = diag(L I, V I)
    rad = radius_m / L

    def rhs(_, y):
        r = y[0:3]
        acc, grad = gravity_gradient(r, 1.0, j2, rad, k)
        phi = y[6:].reshape(6, 6)
        dphi = np.empty((6, 6))
        dphi[0:3] = phi[3:6]
        dphi[3:6] = grad @ phi[0:3]
        return np.concatenate([y[3:6], acc, dphi.reshape(-1)])

    y0 = np.concatenate([x0[:3] / L, x0[3:] / V, np.eye(6).reshape(-1)])
    t_nd = ts / T
    sol = solve_ivp(rhs, (0.0, float(t_nd[-1])), y0, method="DOP853", t_eval=t_nd, rtol=rtol,
                    atol=1e-3 * rtol, dense_output=False)
    if not sol.success:
        raise RuntimeError(f"variational integration failed: {sol.message}")
    phi_nd = sol.y[6:].T.reshape(-1, 6, 6)
    s = np.array([L] * 3 + [V] * 3)
    phi = phi_nd * s[None, :, None] / s[None, None, :]
    return phi[0] if scalar else phi


def symplectic_defect(phi: np.ndarray, r0_norm_m: float, gm: float = GM_EARTH_EGM96) -> float:
    """max |Φ_ndᵀ J Φ_nd − J| of the nondimensionalized Φ (L = ``r0_norm_m``, T = sqrt(L³/μ)).

    Hamiltonian flows (two-body, J2: conservative, time-invariant potential) have symplectic Φ,
    Φᵀ J Φ = J with J = [[0, I], [−I, 0]]; scaling by S = diag(L I, V I) keeps that (SᵀJS = L V J).
    """
    L = float(r0_norm_m)
    V = L / math.sqrt(L**3 / gm)
    s = np.array([L] * 3 + [V] * 3)
    p = np.asarray(phi, dtype=float) / s[:, None] * s[None, :]
    J = np.block([[np.zeros((3, 3)), np.eye(3)], [-np.eye(3), np.zeros((3, 3))]])
    return float(np.max(np.abs(p.T @ J @ p - J)))


def block_relative_errors(phi: np.ndarray, phi_ref: np.ndarray) -> dict[str, float]:
    """‖Φ_blk − Φ_ref,blk‖_max / ‖Φ_ref,blk‖_max for the blocks A, B, C, D (Ikenaga et al. 2017 eq. 2)."""
    out = {}
    for name, (i, j) in {"A": (0, 0), "B": (0, 3), "C": (3, 0), "D": (3, 3)}.items():
        ref = phi_ref[..., i:i + 3, j:j + 3]
        out[name] = float(np.max(np.abs(phi[..., i:i + 3, j:j + 3] - ref)) / np.max(np.abs(ref)))
    return out


def _sweep(dt_s: float = 0.35 * SECONDS_PER_DAY, preset: str = "two-body") -> list[tuple[float, float, float]]:
    """The step sweep of the module docstring (GEO at 143°E, 2024-03-21T12:00Z)."""
    from .propagator import FORCE_MODEL_PRESETS, Propagator
    from .station import StationPoint
    prop = Propagator("2024-03-21T12:00:00Z", (0.0, dt_s + 60.0), FORCE_MODEL_PRESETS[preset])
    r0, v0 = StationPoint().state_eme2000(prop.epoch, 0.0)
    j2 = j2_from_field() if prop.force_model.degree >= 2 else 0.0
    ref = stm_two_body_variational(r0, v0, dt_s, gm=float(prop.geopotential.gm_m3ps2) if prop.geopotential
                                   else GM_EARTH_EGM96, j2=j2, pole_eme2000=prop.frame_table.rotation(0.0)[:, 2])
    rows = []
    for dr in (0.01, 0.1, 1.0, 10.0, 100.0, 1000.0, 1e4):
        fd = stm_finite_difference(prop, r0, v0, 0.0, dt_s, dr_m=dr, dv_mps=dr * 1e-4).phi[0]
        rows.append((dr, dr * 1e-4, max(block_relative_errors(fd, ref).values())))
    return rows


if __name__ == "__main__":  # pragma: no cover
    for row in _sweep():
        print("%8.3g %8.3g %.2e" % row)
