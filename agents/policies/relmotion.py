"""The relative-motion model every policy and the navigation filter share (one home; Mandı & Salamcı; Ikenaga et al. 2017).

Relative motion of the satellite with respect to the station point (a virtual leader on the circular station orbit),
in the leader's frame x radial, y along-track, z cross-track — the station RSW frame of the observations. State
x = (x, y, z, ẋ, ẏ, ż) [m, m/s] with the velocity seen in the ROTATING frame; input u an ACCELERATION [m/s²]
(B = [0; I₃]).

* :func:`ss_matrices` / :func:`cw_matrices` — continuous (A, B) of Schweighart–Sedwick J2 (Mandı & Salamcı eqs. 21–24;
  Schweighart & Sedwick, JGCD 25(6), 2002) and Clohessy–Wiltshire (Mandı & Salamcı eq. 13; Vallado 2013 §6.8);
  :func:`ss_c` the SS factor c; :func:`cw_closed_form` the analytic CW solution (Vallado 2013 eq. 6-66).
* :func:`discretize_zoh` — exact zero-order hold, one matrix exponential of [[A, B], [0, 0]]·Δt.
* :func:`bias_observer` — the constant-gain (steady-state Kalman) observer of the discrete model augmented with a
  constant acceleration bias (the LQR's observer and :class:`agents.policies.nav.NavFilter`).
* :class:`StationAccel` — the modelled natural acceleration of a body held at the station point (central-term
  mismatch, J₂, luni-solar tides from the observed Sun/Moon directions, SRP without shadow);
  :func:`tidal_accel_rsw` its third-body term.
* :func:`rotating_velocity` / :func:`inertial_velocity_difference` — the observation's inertial velocity
  difference Δv and the rotating-frame velocity ρ̇ = Δv − ω × ρ (ω = ω Ŵ), in both directions.
* :func:`natural_radius` — the radius of the equatorial circular orbit of a given angular rate under J₂ (the J₂
  synchronous radius).

Constants: μ, R_E and the SRP pressure are :mod:`geosk_env.dynamics.constants`; J₂ = −√5·C̄₂₀ of the EGM96 file the
propagator loads (:func:`geosk_env.dynamics.stm.j2_from_field`). The constants below are not in
``dynamics/constants.py`` (they are the values the reference results were produced with; changing them changes the
results): the station's angular rate, and the mean Sun/Moon GM and distances of the feed-forward.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Sequence

import numpy as np
import scipy.linalg as sla

from geosk_env.dynamics.constants import GM_EARTH_EGM96, R_EARTH_EGM96, SRP_P_REF
from geosk_env.dynamics.stm import j2_from_field
from geosk_env.observe import OBS_MOON, OBS_SUN

from ._nav_nb import station_accel_nb

J2_EGM96 = j2_from_field()  # 1.0826267e-3 = −√5·C̄₂₀ (C̄₂₀ = −0.484165371736e-3, EGM96; Lemoine et al. 1998)
# Angular rate of the station point seen in EME2000: 2π / mean sidereal day (86 164.0905 s, Astronomical Almanac),
# rounded to 8 digits (4.2e-13 rad/s above it). It is the rate relative to the equinox of date, i.e.
# geosk_env.dynamics.constants.EARTH_ROTATION_RATE (the Earth rotation angle rate, 7.2921151467e-5) plus the
# precession in right ascension (4 612.16″/century, IERS 2010 eq. 5.32: 7.1e-12 rad/s; tests/test_relmotion.py).
# Not in constants.py; the LQR, the filter and the trained agents' observation pipeline were built with this value.
OMEGA_STATION = 7.2921159e-5  # rad/s
# Feed-forward third bodies: GM [m³/s²] (DE405 header values: 1.32712440018e11 and 4902.800076 km³/s²; the
# ephemeris file's own GMB/(1 + EMRAT) Moon value differs by 1e-7 relative) and MEAN distances (1 au, IAU 2012;
# the Moon's mean distance 384 400 km).
GM_SUN, GM_MOON = 1.32712440018e20, 4.902800076e12
D_SUN_MEAN, D_MOON_MEAN = 1.495978707e11, 3.844e8
# (name in ForceModel.bodies, GM, mean distance, observation slice of the unit vector)
TIDAL_BODIES = (("sun", GM_SUN, D_SUN_MEAN, OBS_SUN), ("moon", GM_MOON, D_MOON_MEAN, OBS_MOON))


# ----------------------------------------------------------------------------------------------------------------
# continuous models and their discretization
# ----------------------------------------------------------------------------------------------------------------
def ss_c(r_ref: float, j2: float = J2_EGM96, r_earth: float = R_EARTH_EGM96, i_ref: float = 0.0) -> float:
    """Schweighart–Sedwick c = √(1 + 3J₂R_E²/(8r²)(1 + 3cos 2i)) (c = 1 for J₂ = 0)."""
    s = 3.0 * j2 * r_earth ** 2 / (8.0 * r_ref ** 2) * (1.0 + 3.0 * math.cos(2.0 * i_ref))
    return math.sqrt(1.0 + s)


def ss_matrices(omega: float, c: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """Continuous (A, B) of the Schweighart–Sedwick equations (eqs. 21–23); c = 1 is CW (eq. 13). u: m/s²."""
    a = np.zeros((6, 6))
    a[0:3, 3:6] = np.eye(3)
    a[3, 0] = (5.0 * c * c - 2.0) * omega ** 2
    a[3, 4] = 2.0 * c * omega
    a[4, 3] = -2.0 * c * omega
    a[5, 2] = -(3.0 * c * c - 2.0) * omega ** 2
    b = np.zeros((6, 3))
    b[3:6, :] = np.eye(3)
    return a, b


def cw_matrices(omega: float = OMEGA_STATION) -> tuple[np.ndarray, np.ndarray]:
    """Continuous (A, B) of the Clohessy–Wiltshire equations (eq. 13, B = [0; I], u in m/s²)."""
    return ss_matrices(omega, 1.0)


def discretize_zoh(a: np.ndarray, b: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact zero-order-hold discretization: expm([[A, B], [0, 0]]·dt) = [[Φ, Γ], [0, I]]."""
    n, m = b.shape
    blk = np.zeros((n + m, n + m))
    blk[:n, :n] = a
    blk[:n, n:] = b
    e = sla.expm(blk * dt)
    return e[:n, :n], e[:n, n:]


def cw_closed_form(x0: np.ndarray, omega: float, t: float) -> np.ndarray:
    """CW solution (Vallado 2013, eqs. 6-66; Curtis 2014 §7.4) of the free motion from x0 after t."""
    x, y, z, xd, yd, zd = x0
    s, c = math.sin(omega * t), math.cos(omega * t)
    n, nt = omega, omega * t
    return np.array([
        (4.0 - 3.0 * c) * x + s / n * xd + 2.0 / n * (1.0 - c) * yd,
        6.0 * (s - nt) * x + y - 2.0 / n * (1.0 - c) * xd + (4.0 * s - 3.0 * nt) / n * yd,
        z * c + zd / n * s,
        3.0 * n * s * x + c * xd + 2.0 * s * yd,
        -6.0 * n * (1.0 - c) * x - 2.0 * s * xd + (4.0 * c - 3.0) * yd,
        -z * n * s + zd * c,
    ])


def natural_radius(omega: float, j2: float = 0.0, r_earth: float = R_EARTH_EGM96, mu: float = GM_EARTH_EGM96) -> float:
    """Radius of the equatorial circular orbit of angular rate ω under μ/r² + (3/2)J₂μR²/r⁴ (Newton iteration).

    ω = 2π/sidereal day, J₂ = 0: the synchronous radius 42 164.17 km; with EGM96 J₂: 42 164.69 km.
    """
    r = (mu / omega ** 2) ** (1.0 / 3.0)
    for _ in range(30):
        f = omega ** 2 * r - mu / r ** 2 - 1.5 * j2 * mu * r_earth ** 2 / r ** 4
        df = omega ** 2 + 2.0 * mu / r ** 3 + 6.0 * j2 * mu * r_earth ** 2 / r ** 5
        r -= f / df
    return float(r)


# ----------------------------------------------------------------------------------------------------------------
# the steady-state observer with an acceleration bias
# ----------------------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class BiasObserver:
    """Discrete model z⁺ = Φ z + Γ u of z = (x, d) and its steady-state Kalman gain L (x̂⁺ = x̂⁻ + L (y − H x̂⁻))."""

    phi: np.ndarray   # (n, n), n = 6 + 3 with the bias, 6 without
    gam: np.ndarray   # (n, 3)
    h: np.ndarray     # (6, n), the fix measures x
    gain: np.ndarray  # (n, 6)
    qn: np.ndarray | None = None  # (n, n) the process noise per step
    rv: np.ndarray | None = None  # (6, 6) the fix's noise

    def gains_after_coasting(self, fix_every: int, max_coast: int) -> np.ndarray:
        """Kalman gains (max_coast, n, 6) for a fix that comes k = 1..max_coast steps after the previous one.

        With a fix every N = ``fix_every`` steps the steady state is that of the N-step model (Φᴺ, Σᵢ<ᴺ ΦⁱQΦⁱᵀ;
        solve_discrete_are); from its a-posteriori covariance P⁺ the covariance k steps on is
        P⁻(k) = Φᵏ P⁺ Φᵏᵀ + Σᵢ<ₖ Φⁱ Q Φⁱᵀ and the gain P⁻Hᵀ(HP⁻Hᵀ + R)⁻¹ (Simon 2006, §5.1): a fix after an
        outage weighs what the coasting lost. Gain k = N is the N-step steady-state gain."""
        if self.qn is None or self.rv is None:
            raise ValueError("gains_after_coasting needs the observer's noise (qn, rv): build it with bias_observer")
        n_every, phi, qn, h, rv = int(fix_every), self.phi, self.qn, self.h, self.rv
        if n_every < 1 or max_coast < 1:
            raise ValueError(f"fix_every and max_coast must be >= 1, got {fix_every}, {max_coast}")
        phis, qs = [np.eye(phi.shape[0])], [np.zeros_like(qn)]  # Φᵏ and Σᵢ<ₖ ΦⁱQΦⁱᵀ, k = 0..
        for _ in range(max(n_every, max_coast)):
            qs.append(qs[-1] + phis[-1] @ qn @ phis[-1].T)
            phis.append(phi @ phis[-1])
        p_pri = sla.solve_discrete_are(phis[n_every].T, h.T, qs[n_every] + np.eye(phi.shape[0]) * 1e-30, rv)
        k_n = p_pri @ h.T @ np.linalg.inv(h @ p_pri @ h.T + rv)
        p_post = (np.eye(phi.shape[0]) - k_n @ h) @ p_pri
        out = np.empty((max_coast, phi.shape[0], 6))
        for k in range(1, max_coast + 1):
            p_k = phis[k] @ p_post @ phis[k].T + qs[k]
            out[k - 1] = p_k @ h.T @ np.linalg.inv(h @ p_k @ h.T + rv)
        return out


def bias_observer(ad: np.ndarray, bd: np.ndarray, gps_sigmas: Sequence[float], accel_sigma_mps2: float,
                  bias_walk_sigma_mps2: float, estimate_bias: bool = True, min_sigma_m: float = 1.0,
                  min_sigma_mps: float = 1.0e-3) -> BiasObserver:
    """The constant-gain observer of the discrete model (Φ_d, Γ_d) augmented with a constant acceleration bias d.

    z⁺ = [[Φ_d, Γ_d], [0, I]] z + [Γ_d; 0] u (the bias enters as the input does: B = [0; I] matches it). Process
    noise: white acceleration of σ = ``accel_sigma_mps2`` through Γ_d, and a bias random walk of
    ``bias_walk_sigma_mps2`` per step; measurement: the GPS sigmas (6, RSW position [m] then velocity [m/s]) floored
    at ``min_sigma_m``/``min_sigma_mps`` (a noise-free env must not make the gain singular). The gain is the
    a-priori steady state of the dual discrete Riccati equation (scipy ``solve_discrete_are``).
    """
    nb = 3 if estimate_bias else 0
    n = 6 + nb
    phi = np.eye(n)
    phi[:6, :6] = ad
    gam = np.zeros((n, 3))
    gam[:6] = bd
    if nb:
        phi[:6, 6:] = bd
    qn = np.zeros((n, n))
    qn[:6, :6] = bd @ bd.T * accel_sigma_mps2 ** 2
    if nb:
        qn[6:, 6:] = np.eye(3) * bias_walk_sigma_mps2 ** 2
    qn += np.eye(n) * 1e-30  # keep the Riccati solver well posed
    sig = np.array(gps_sigmas, dtype=float)
    sig[:3] = np.maximum(sig[:3], min_sigma_m)
    sig[3:] = np.maximum(sig[3:], min_sigma_mps)
    rv = np.diag(sig ** 2)
    h = np.zeros((6, n))
    h[:, :6] = np.eye(6)
    p = sla.solve_discrete_are(phi.T, h.T, qn, rv)  # predicted (a priori) covariance
    gain = p @ h.T @ np.linalg.inv(h @ p @ h.T + rv)
    return BiasObserver(phi, gam, h, gain, qn, rv)


# ----------------------------------------------------------------------------------------------------------------
# the station point's natural acceleration
# ----------------------------------------------------------------------------------------------------------------
def tidal_accel_rsw(unit_dir: np.ndarray, gm: float, dist_m: float, r_m: float) -> np.ndarray:
    """Third-body tidal acceleration (N, 3) [m/s², station RSW] at (r, 0, 0), the body at ``dist_m`` along the unit
    vectors ``unit_dir`` (N, 3) (the observation's Sun/Moon directions): μ_b[(d − r)/|d − r|³ − d/|d|³]."""
    d = unit_dir * dist_m
    rel = d - np.array([r_m, 0.0, 0.0])
    return gm * (rel / np.linalg.norm(rel, axis=1, keepdims=True) ** 3 - d / dist_m ** 3)


@dataclass(frozen=True)
class StationAccel:
    """Modelled acceleration (station RSW, rotating frame) of a body held at (r₀, 0, 0) in the station frame.

    radial: ω²r₀ − μ/r₀² (the rotating-frame balance: r₀ is not the synchronous radius) − (3/2)J₂μR_E²/r₀⁴ at the
    equator when the force model has degree ≥ 2; tides: :func:`tidal_accel_rsw` of the force model's Sun and Moon
    from the observed directions at MEAN distances (the Moon's ±5.5 % distance leaves ±17 % of its term out); SRP:
    P·C_r·A/m pushing away from the Sun, without shadow (when ``srp_per_mass`` ≠ 0).
    """

    r0_m: float
    radial: float
    tides: tuple[tuple[float, float, slice], ...]  # (GM, mean distance, observation slice)
    srp_per_mass: float = 0.0                      # P·C_r·A/m [m/s²]
    # the tides as the compiled kernel takes them: (K, 3) rows (GM, mean distance, first observation column)
    tide_table: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        table = np.array([(gm, dist, sl.start) for gm, dist, sl in self.tides], dtype=float).reshape(-1, 3)
        object.__setattr__(self, "tide_table", table)

    @classmethod
    def build(cls, force_model, r0_m: float, omega: float = OMEGA_STATION, j2: float = J2_EGM96,
              r_earth: float = R_EARTH_EGM96, mu: float = GM_EARTH_EGM96, spacecraft=None) -> "StationAccel":
        """From a :class:`geosk_env.dynamics.propagator.ForceModel`; ``spacecraft`` given: the SRP term too (if the
        force model has SRP)."""
        radial = omega ** 2 * r0_m - mu / r0_m ** 2
        if force_model.degree >= 2:
            radial -= 1.5 * j2 * mu * r_earth ** 2 / r0_m ** 4
        tides = tuple((gm, dist, sl) for name, gm, dist, sl in TIDAL_BODIES if name in force_model.bodies)
        srp = 0.0
        if spacecraft is not None and force_model.srp:
            srp = SRP_P_REF * spacecraft.cr * spacecraft.area_m2 / spacecraft.mass_kg
        return cls(float(r0_m), radial, tides, srp)

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        """The acceleration (N, 3) [m/s², station RSW] for observations (N, 19) (their Sun/Moon directions)."""
        # compiled (agents/policies/_nav_nb.py): radial, + tidal_accel_rsw of each body, − SRP along the Sun
        # direction, the NumPy formulas row by row (tests/test_nav_compiled.py checks them against each other)
        obs = np.ascontiguousarray(obs, dtype=float)
        if obs.ndim != 2 or obs.shape[1] < OBS_MOON.stop:  # the kernel reads the Sun/Moon columns unchecked
            raise ValueError(f"StationAccel: observations must have shape (N, >= {OBS_MOON.stop}), got {obs.shape}")
        a = np.empty((obs.shape[0], 3))
        station_accel_nb(obs, self.radial, self.tide_table, self.srp_per_mass, OBS_SUN.start, self.r0_m, a)
        return a


# ----------------------------------------------------------------------------------------------------------------
# rotating-frame velocity
# ----------------------------------------------------------------------------------------------------------------
def rotating_velocity(x: np.ndarray, omega: float = OMEGA_STATION) -> np.ndarray:
    """IN PLACE on states x (N, ≥6) [m, m/s]: the inertial velocity difference Δv (station RSW axes, as the
    observation's) → the rotating-frame velocity ρ̇ = Δv − ω × ρ, ω = ω Ŵ: (v_R + ωΔS, v_S − ωΔR, v_W); returns x.
    The two differ by ~3 m/s at 40 km along-track."""
    x[:, 3] += omega * x[:, 1]
    x[:, 4] -= omega * x[:, 0]
    return x


def inertial_velocity_difference(z: np.ndarray, omega: float = OMEGA_STATION) -> np.ndarray:
    """Δv (N, 3) [m/s, station RSW axes] from rotating-frame states z (N, ≥6): Δv = ρ̇ + ω × ρ (a new array)."""
    dv = z[:, 3:6].copy()
    dv[:, 0] -= omega * z[:, 1]
    dv[:, 1] += omega * z[:, 0]
    return dv
