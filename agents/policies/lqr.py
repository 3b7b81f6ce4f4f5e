"""LQR station keeping on the Clohessy–Wiltshire / Schweighart–Sedwick relative-motion models (Mandı & Salamcı).

Relative motion of the satellite with respect to a virtual leader on the circular station orbit (the station
point), in the leader's frame x radial, y along-track, z cross-track — the station RSW frame of the observations
obs[OBS_FIX_DR], obs[OBS_FIX_DV], whose velocity (the inertial difference) is turned into the rotating-frame velocity v − ω×Δr (3 m/s
apart at 40 km along-track; :meth:`Policy.relative_state_rotating`). State x = (x, y, z, ẋ, ẏ, ż) [m, m/s]; the input u is the control ACCELERATION [m/s²], so
B = [0; I₃] (the seed's eq. 14 is mangled; its u in newtons would be B = [0; I₃/m]). The thrust is m·u and the env
action is the thrust fraction a = m·u/F, norm-saturated at 1 (the thruster limit).

Models (continuous A, ẋ = A x + B u; the code of the model, its discretization, the observer gain and the station
point's acceleration is :mod:`agents.policies.relmotion`, shared with the navigation filter):

* Clohessy–Wiltshire (Mandı & Salamcı eqs. 6–13; Vallado 2013 §6.8), ω = the station's inertial angular rate
  2π/sidereal day = 7.2921159e-5 rad/s:  ẍ − 2ωẏ − 3ω²x = u_x,  ÿ + 2ωẋ = u_y,  z̈ + ω²z = u_z.
* Schweighart–Sedwick J2 (Mandı & Salamcı eqs. 21–24; Schweighart & Sedwick, JGCD 25(6), 2002):
  ẍ − 2cωẏ − (5c² − 2)ω²x = u_x,  ÿ + 2cωẋ = u_y,  z̈ + (3c² − 2)ω²z = u_z, with
  c = √(1 + s), s = 3 J₂ R_E² / (8 r_ref²) · (1 + 3 cos 2i_ref). The seed's eq. 24 is garbled (a stray μ and 3/2
  for 3/8); this is the form of Schweighart & Sedwick. J₂ = −√5·C̄₂₀ of EGM96 (C̄₂₀ = −0.484165371736e-3, the
  coefficient file the env uses) = 1.0826267e-3, R_E = 6378136.3 m, μ = 3.986004415e14 m³/s² (EGM96),
  r_ref = the station radius, i_ref = 0. With J₂ = 0, c = 1 and the model is exactly CW.

Discretization: exact zero-order hold over the control interval Δt (the env holds the action over Δt in
``throttle`` mode) with one matrix exponential of [[A, B], [0, 0]]·Δt (scipy.linalg.expm).

Discrete LQR, J = Σ xᵀQx + uᵀRu:

* steady state: S from scipy.linalg.solve_discrete_are, K = (R + BᵀSB)⁻¹BᵀSA;
* finite horizon N (``horizon_steps`` > 0): the backward Riccati recursion (Mandı & Salamcı eqs. 17–20; its eq. 18 is
  garbled, the textbook form is used — Lewis, Vrabie & Syrmos, *Optimal Control*, 3rd ed., §2.2):
  S_N = Q_f,  K_k = (R + BᵀS_{k+1}B)⁻¹BᵀS_{k+1}A,  S_k = Q + AᵀS_{k+1}A − AᵀS_{k+1}B (R + BᵀS_{k+1}B)⁻¹BᵀS_{k+1}A,
  and u_k = −K_k x_k; after the horizon the steady-state gain is used. Q_f = Q by default.

Weights (Bryson's rule): Q = diag(1/σ_pos², 1/σ_pos², 1/σ_pos², 1/σ_vel² ×3), R = I/σ_acc².

Navigation (``observer: true``, default): the GPS fix is noisy (Ikenaga et al. 2017 Table 3: 15 m radial, 2.5 m, 2.5 m,
0.05 m/s per axis per fix — the velocity noise alone, fed straight back, would command ~0.05 m/s of ΔV per step),
so the policy runs a constant-gain (steady-state Kalman) observer on the discrete CW/SS model, augmented with a
constant-acceleration bias d (3 states, random walk): z = (x, d), z⁺ = [[Φ, Γ], [0, I]] z + [Γ; 0] u. The bias
absorbs what the linear model leaves out — chiefly the station point not being a Keplerian orbit (the station
radius is not the synchronous radius: 2.5e-5 m/s² radially in two-body), J₂, the tesseral and luni-solar terms —
and it is cancelled by the control (u = −K x̂ − d̂; B = [0; I] matches it exactly), which gives the loop an integral
action and no steady-state offset. The measurement covariance is the env's GPS sigmas (floored at
``min_sigma_m``/``min_sigma_mps``), the process noise ``process_accel_sigma_mps2`` (white acceleration) and
``bias_walk_sigma_mps2`` (per step); the gain comes from the dual discrete Riccati equation. The first fix of an
episode initializes x̂ (d̂ = 0). The applied (saturated) command is fed to the prediction, with the current mass
from obs[OBS_PROPELLANT]. With ``observer: false`` the fix is fed straight back (no filtering, no bias estimate).

Feed-forward (``feedforward: true``, default): the acceleration that holds the station point itself, from what the
policy knows — the env's force model and the Sun/Moon directions obs[OBS_SUN], obs[OBS_MOON]: the central-term mismatch
(ω²r₀ − μ/r₀², outward: the station radius is not the synchronous radius), the J₂ radial term if the force model has
degree ≥ 2 (−1.5 J₂ μ R_E²/r₀⁴ at the equator) and the luni-solar tidal acceleration at the station,
μ_b[(d − r₀)/|d − r₀|³ − d/|d|³] with the MEAN distances (1 au; 384 400 km) — the Moon's ±5.5 % distance leaves
±17 % of its tidal term to the bias estimate. The command is u = −K x̂ − d̂ − a_ff.

Approximations: the env's thrust frame is the satellite's instantaneous RSW, the model's the station RSW (they
differ by the angle of the deviation seen from the Earth's centre, ~1e-5 rad); in ``pulse`` mode the same ΔV is
spent in an arc at the start of the step, not held (ZOH is exact only for ``throttle``).

Per-row policy state (N, 11): the predicted x̂ (6), d̂ (3), the step index k (for the finite-horizon gains) and an
"initialized" flag.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Mapping

import numpy as np
import scipy.linalg as sla

from geosk_env.config import GeoSKConfig, load_config
from geosk_env.dynamics.constants import GM_EARTH_EGM96, R_EARTH_EGM96

from ..config import ConfigIO, check_bool, check_float, check_int
from .base import Policy
from .relmotion import (J2_EGM96, OMEGA_STATION, StationAccel, bias_observer, discretize_zoh, natural_radius, ss_c,
                        ss_matrices)

MODELS = ("cw", "ss")
REFERENCES = ("station", "natural")


# ----------------------------------------------------------------------------------------------------------------
# LQR
# ----------------------------------------------------------------------------------------------------------------
def dlqr(ad: np.ndarray, bd: np.ndarray, q: np.ndarray, r: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Steady-state discrete LQR: (K, S) with S from solve_discrete_are, K = (R + BᵀSB)⁻¹BᵀSA."""
    s = sla.solve_discrete_are(ad, bd, q, r)
    k = np.linalg.solve(r + bd.T @ s @ bd, bd.T @ s @ ad)
    return k, s


def finite_horizon_gains(ad: np.ndarray, bd: np.ndarray, q: np.ndarray, r: np.ndarray, n_steps: int,
                         s_final: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Backward Riccati recursion (textbook form, Lewis–Vrabie–Syrmos §2.2): gains K_k (N, m, n), k = 0..N−1,
    and S_k (N + 1, n, n) from S_N = s_final (Q by default)."""
    n, m = bd.shape
    s = np.array(q if s_final is None else s_final, dtype=float)
    ks = np.empty((n_steps, m, n))
    ss = np.empty((n_steps + 1, n, n))
    ss[n_steps] = s
    for k in range(n_steps - 1, -1, -1):
        bs = bd.T @ s
        kk = np.linalg.solve(r + bs @ bd, bs @ ad)
        s = q + ad.T @ s @ ad - ad.T @ s @ bd @ kk
        s = 0.5 * (s + s.T)
        ks[k] = kk
        ss[k] = s
    return ks, ss


# ----------------------------------------------------------------------------------------------------------------
# config
# ----------------------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class LQRConfig(ConfigIO):
    """Settings of :class:`LQRPolicy`; the defaults are ``configs/lqr_seed002.yaml`` (every key shown, tested equal),
    and ``configs/lqr.yaml`` (the benchmark's ``lqr``) overrides seven of them. Unknown keys raise ValueError.

    Defaults are tuned for the Mandı & Salamcı scenario (Eutelsat 115 West B, Δt = 1800 s) with the Ikenaga et al. (2017) GPS noise:
    a gentle loop (closed-loop time constants of several hours, i.e. many fixes) behind the bias-estimating
    observer; see the module docstring.
    """

    model: str = "cw"                      # "cw" (Clohessy–Wiltshire) or "ss" (Schweighart–Sedwick J2)
    omega_rad_s: float = OMEGA_STATION     # angular rate of the circular reference (station) orbit
    j2: float = J2_EGM96                   # SS only
    r_earth_m: float = R_EARTH_EGM96       # SS only
    inclination_ref_deg: float = 0.0       # SS only
    position_sigma_m: float = 30.0         # Bryson's rule: Q position weight 1/σ²
    velocity_sigma_mps: float = 0.01       # Q velocity weight 1/σ²
    accel_sigma_mps2: float = 1.0e-5       # R = I/σ² (u in m/s²)
    horizon_steps: int = 0                 # 0: steady-state gain; N > 0: finite-horizon time-varying gains
    terminal_weight: float = 1.0           # S_N = terminal_weight · Q (finite horizon)
    observer: bool = True                  # constant-gain observer with a bias estimate; False: raw fix fed back
    estimate_bias: bool = True             # augment the observer with a constant acceleration bias, cancelled
    process_accel_sigma_mps2: float = 2.0e-7   # observer: white acceleration noise (1σ, per axis)
    bias_walk_sigma_mps2: float = 1.0e-7   # observer: bias random walk per control step (1σ, per axis)
    min_sigma_m: float = 1.0               # floors on the GPS sigmas used by the observer (noise-free runs)
    min_sigma_mps: float = 1.0e-3
    feedforward: bool = True               # cancel the modelled hover acceleration of the reference point
    reference: str = "station"             # "station": hold the station point (Mandı & Salamcı); "natural": the leader
                                           # on the synchronous circular orbit of the model at the station longitude

    CONFIG_NAME = "LQR config"
    BOOLS = ("observer", "estimate_bias", "feedforward")
    ANY_SIGN = ("j2", "inclination_ref_deg")

    def __post_init__(self):
        if self.model not in MODELS:
            raise ValueError(f"unknown LQR model {self.model!r}; valid: {MODELS}")
        if self.reference not in REFERENCES:
            raise ValueError(f"unknown LQR reference {self.reference!r}; valid: {REFERENCES}")
        for f in fields(self):
            name, v = f.name, getattr(self, f.name)
            if name in ("model", "reference"):
                continue
            if name in self.BOOLS:
                check_bool(f"LQR {name}", v)
            elif name == "horizon_steps":
                object.__setattr__(self, name, check_int(f"LQR {name}", v, 0))
            elif name in self.ANY_SIGN:
                object.__setattr__(self, name, check_float(f"LQR {name}", v))
            elif name == "terminal_weight":
                object.__setattr__(self, name, check_float(f"LQR {name}", v, 0.0))
            else:
                object.__setattr__(self, name, check_float(f"LQR {name}", v, 0.0, lo_open=True))


# ----------------------------------------------------------------------------------------------------------------
# policy
# ----------------------------------------------------------------------------------------------------------------
class LQRPolicy(Policy):
    """Discrete LQR on the CW/SS model behind a constant-gain observer (module docstring).

    ``LQRPolicy(env_config, lqr_config)``: the env config (``GeoSKConfig``, YAML path or mapping) gives the scaling,
    Δt, F, m₀, the station radius and the GPS sigmas; ``lqr_config`` an :class:`LQRConfig`, mapping or YAML path.
    """

    STATE_DIM = 11  # x̂ (6), d̂ (3), step index, initialized flag

    def __init__(self, env_config: GeoSKConfig | str | Path | dict | None = None,
                 lqr_config: LQRConfig | str | Path | Mapping | None = None):
        super().__init__(env_config)
        cfg = load_config(LQRConfig, lqr_config)
        self.cfg = cfg
        self.c = (ss_c(self.station_radius_m, cfg.j2, cfg.r_earth_m, math.radians(cfg.inclination_ref_deg))
                  if cfg.model == "ss" else 1.0)
        self.a_c, self.b_c = ss_matrices(cfg.omega_rad_s, self.c)
        self.ad, self.bd = discretize_zoh(self.a_c, self.b_c, self.dt_s)
        self.q = np.diag([cfg.position_sigma_m ** -2] * 3 + [cfg.velocity_sigma_mps ** -2] * 3)
        self.r = np.eye(3) * cfg.accel_sigma_mps2 ** -2
        self.k, self.s = dlqr(self.ad, self.bd, self.q, self.r)
        if cfg.horizon_steps > 0:
            self.k_seq, _ = finite_horizon_gains(self.ad, self.bd, self.q, self.r, cfg.horizon_steps,
                                                 cfg.terminal_weight * self.q)
        else:
            self.k_seq = None
        observer = bias_observer(self.ad, self.bd, self.env_config.gps_noise.sigmas(), cfg.process_accel_sigma_mps2,
                                 cfg.bias_walk_sigma_mps2, cfg.estimate_bias, cfg.min_sigma_m, cfg.min_sigma_mps)
        self.obs_phi, self.obs_gam, self.obs_h, self.obs_gain = observer.phi, observer.gam, observer.h, observer.gain
        self.n_obs = observer.phi.shape[0]
        fm = self.env_config.force_model_resolved
        j2_on = fm.degree >= 2
        if cfg.reference == "natural":
            r0 = natural_radius(cfg.omega_rad_s, cfg.j2 if j2_on else 0.0, cfg.r_earth_m, GM_EARTH_EGM96)
        else:
            r0 = self.station_radius_m
        self.reference_radius_m = r0
        # the reference point in the station RSW frame of the observations (same longitude, other radius)
        self.x_ref = np.array([r0 - self.station_radius_m, 0.0, 0.0, 0.0, 0.0, 0.0])
        # the hover acceleration of the reference point (no SRP: the LQR leaves it to the bias estimate)
        self.station_accel = StationAccel.build(fm, r0, cfg.omega_rad_s, cfg.j2, cfg.r_earth_m, GM_EARTH_EGM96)

    def feedforward(self, obs: np.ndarray) -> np.ndarray:
        """Acceleration (N, 3) [m/s², station RSW] that holds the reference point in the known force model."""
        if not self.cfg.feedforward:
            return np.zeros((obs.shape[0], 3))
        return -self.station_accel(obs)

    def initial_state(self, n: int) -> np.ndarray:
        return np.zeros((n, self.STATE_DIM))

    def gain(self, k: int) -> np.ndarray:
        """Feedback gain at step k (finite-horizon sequence, then the steady-state gain)."""
        if self.k_seq is not None and k < len(self.k_seq):
            return self.k_seq[k]
        return self.k

    def _act(self, obs: np.ndarray, state: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        # relative to the leader, velocity in the rotating (CW) frame: obs[OBS_FIX_DV] is the inertial difference
        y = self.relative_state_rotating(obs, self.cfg.omega_rad_s) - self.x_ref
        mass = self.mass_kg(obs)
        st = state.copy()
        n = self.n_obs
        if self.cfg.observer:
            z = np.zeros((obs.shape[0], n))
            z[:, :6] = st[:, 0:6]
            if n > 6:
                z[:, 6:] = st[:, 6:9]
            fresh = st[:, 10] == 0.0
            innov = y - z @ self.obs_h.T
            z = z + innov @ self.obs_gain.T
            z[fresh] = 0.0
            z[fresh, :6] = y[fresh]
            xhat = z[:, :6]
            dhat = z[:, 6:9] if n > 6 else np.zeros((obs.shape[0], 3))
        else:
            xhat, dhat = y, np.zeros((obs.shape[0], 3))
        u = np.empty((obs.shape[0], 3))
        for i in range(obs.shape[0]):
            u[i] = -self.gain(int(st[i, 9])) @ xhat[i] - dhat[i]
        u_ff = self.feedforward(obs)
        u += u_ff
        a = self.accel_to_action(u, mass)
        if self.cfg.observer:
            u_applied = a * (self.thrust_n / mass)[:, None] - u_ff  # the model's input: thrust less hover accel
            z = z @ self.obs_phi.T + u_applied @ self.obs_gam.T
            st[:, 0:6] = z[:, :6]
            if n > 6:
                st[:, 6:9] = z[:, 6:9]
        st[:, 9] += 1.0
        st[:, 10] = 1.0
        return a, st

    # -- diagnostics -------------------------------------------------------------------------------------------
    def closed_loop_spectral_radius(self) -> float:
        """max |eig(Φ − ΓK)| of the steady-state loop on the model."""
        return float(np.max(np.abs(np.linalg.eigvals(self.ad - self.bd @ self.k))))
