"""Navigation filter on GeoSK-v0 observations, and a wrapper that puts it in front of any policy.

>>> from agents.policies.nav import NavFilteredPolicy
>>> policy = NavFilteredPolicy(TargetPointPolicy(cfg, "configs/tpm_case2b.yaml"), cfg)
>>> obs, info = env.reset(seed=0); policy.reset()
>>> action, state = policy.predict(obs)       # state[:9]: the filtered (x, y, z, ẋ, ẏ, ż, d_R, d_S, d_W)

Why: the GPS fix's velocity noise (Ikenaga et al. 2017 Table 3: 0.05 m/s per axis per fix) is larger than what one control
step can change (75 mN on 4 500 kg over 1 800 s: 0.03 m/s), and a policy that plans from a single fix (the target
point method propagates it 0.35 d ahead: 0.05 m/s is ~1.5 km there) puts that noise in its plan. The positions are
precise (15 m radial, 2.5 m along-track and cross-track), so a filter on a dynamical model recovers the velocity
from the sequence of positions.

:class:`NavFilter` — constant-gain (steady-state Kalman) filter of the relative state on the discrete
Clohessy–Wiltshire model (Clohessy & Wiltshire 1960; Vallado 2013 §6.8) in the station RSW frame, with a constant
acceleration-bias state for what the model leaves out. Between two fixes it is driven by

* the thrust of the step just taken: the observation carries the command it followed (obs[OBS_PREV_ACTION],
  after the env's norm clipping: the thrust the thruster played, known on board), in every action mode and frame
  of the env (:func:`arc_input_coefficients`): ``throttle`` — |a|·F along a/|a| over the whole step Δt; ``pulse`` — F along
  a/|a| for τ = |a|·Δt from the start of the step, i.e. the input matrix Φ(Δt − τ)·Γ(τ) instead of the
  zero-order-hold Γ(Δt) (which would spread the arc over the step: up to ~6 m of position error per arc). Frame
  ``RSW`` — the direction is held in the satellite's RSW frame, taken as the station's (they differ by the angle of
  the deviation seen from the Earth's centre, < 1e-3 rad); frame ``EME2000`` — the direction is held inertial, so in
  the station RSW frame, which turns by ω·Δt = 7.5° per 1 800-s step, it rotates; it is rotated into the station RSW
  frame of the step start (the station state from the same ITRF→EME2000 table the env uses) and its rotation over
  the arc is part of the exact discretization (the input is augmented with u̇ = Ω u, Ω = −[ω_rsw]×);
* the modelled natural acceleration of a body resting at the station point (central-term mismatch, J₂, Sun and Moon
  tides from the obs[OBS_SUN], obs[OBS_MOON] directions at mean distances, SRP without shadow).

The gain is the steady-state Kalman gain of the env's GPS sigmas (floored at 1 m and 1 mm/s, so that a noise-free
env does not make it singular) and of a white-acceleration process noise plus a bias random walk
(:class:`NavConfig`). The first fix of an episode initializes the state (bias 0). With the ``navigation`` option
:class:`NavFilteredPolicy` coasts on held fixes, and in an outage (no fix for ``fix_every`` steps or more) on the
day mean of the bias estimate (BIAS_MEAN_TIME_S), which holds what the model leaves out better than its latest
value. In the ``throttle``/``RSW`` case (what the RL agents were trained with) the arithmetic is exactly that of
the original ``agents.rl`` filter.

:class:`NavFilteredPolicy` — runs the filter on each raw observation and hands the wrapped policy an observation in
the env's own format (obs[OBS_FIX_DR] the filtered position, obs[OBS_FIX_DV] the filtered INERTIAL velocity
difference in station RSW axes — the filter's state is the rotating-frame velocity, ρ̇ = Δv − ω × ρ —,
obs[OBS_LON_ERR], obs[OBS_LAT_ERR] the fix's longitude and latitude errors moved by the filter's position
correction; every other entry as the env gave it), so that a baseline runs behind the filter unchanged (``evaluate.py --policy tpm-case2b+nav``).

Speed: the per-step arithmetic of :meth:`NavFilter.update`, :meth:`NavFilter.thrust_response`,
:meth:`NavFilteredPolicy.filtered_observation` (and of ``relmotion.StationAccel``) is compiled
(:mod:`agents.policies._nav_nb`, numba, cached on disk): ~10 µs a step on one row against 0.1–0.2 ms for the NumPy
formulas it replaced (``python benchmarks/bench_nav.py``). The classes here keep the validation, the error messages
and the constant matrices; tests/test_nav_compiled.py holds the NumPy formulas and checks the two agree in every
mode to rounding.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping, Protocol

import numpy as np
import scipy.linalg as sla

from geosk_env.config import GeoSKConfig
from geosk_env.dynamics.constants import SECONDS_PER_DAY
from geosk_env.dynamics.frames import META_SIZE as FRAME_META_SIZE
from geosk_env.dynamics.frames import N_COLS as FRAME_N_COLS
from geosk_env.dynamics.frames import build_frame_table
from geosk_env.dynamics.rsw import rsw_rows_nb
from geosk_env.dynamics.station import StationPoint
from geosk_env.dynamics.timescales import Epoch
from geosk_env.observe import (OBS_DIM, OBS_FIX_DR, OBS_FIX_DV, OBS_LAT_ERR, OBS_LON_ERR, OBS_PREV_ACTION,
                               OBS_PROPELLANT, OBS_SUN, VEL_SCALE_MPS, station_states_nb)

from ..config import ConfigIO, check_bool, check_float
from . import _nav_nb
from .base import Policy, first_non_finite, position_scale_m
from .relmotion import OMEGA_STATION, StationAccel, bias_observer, cw_matrices, discretize_zoh

if ((_nav_nb.FIX_DR, _nav_nb.FIX_DV, _nav_nb.PROPELLANT, _nav_nb.PREV_ACTION, _nav_nb.LON_ERR, _nav_nb.LAT_ERR)
        != (OBS_FIX_DR.start, OBS_FIX_DV.start, OBS_PROPELLANT, OBS_PREV_ACTION.start, OBS_LON_ERR, OBS_LAT_ERR)):
    raise ImportError("agents/policies/_nav_nb.py: its observation columns differ from geosk_env.observe's")

PULSE_MIN_S = 1e-3          # the env's shortest pulse (engine.step_batch_nb)
_NO_TIDES = np.zeros((0, 3))  # the compiled step's tide table when the natural acceleration is off
ACTION_ON = 1e-9            # the env thrusts only above this action norm
BIAS_MEAN_TIME_S = SECONDS_PER_DAY  # the time constant of the bias's running mean that an outage coasts on
# what the filter and the wrapped policy must agree on (the meaning of an action and of an observation)
MATCHING_ENV_KEYS = ("action_mode", "action_frame", "control_interval_s", "spacecraft", "station_lon_deg",
                     "station_lat_deg", "station_radius_m", "window", "epoch")
# Taylor terms of the arc input matrix in s = τ/Δt (arc_input_coefficients takes as many as bring (ωΔt)^k/k! below
# 1e-17; at ωΔt = 0.13, 1 800 s, that is 12), at least:
MIN_TAYLOR_TERMS = 12


class FilterSettings(Protocol):
    """What :class:`NavFilter` reads from its settings (:class:`NavConfig`, or the RL ``agents.rl.obs.ObsConfig``)."""

    filter_accel_sigma_mps2: float
    filter_bias_walk_mps2: float
    filter_natural_accel: bool


@dataclass(frozen=True)
class NavConfig(ConfigIO):
    """Settings of :class:`NavFilter` (the same names and defaults as the ``obs:`` section of the RL configs)."""

    filter_accel_sigma_mps2: float = 5.0e-7   # process noise: white acceleration, 1σ per axis [m/s²]
    filter_bias_walk_mps2: float = 1.0e-7     # bias random walk per control step, 1σ per axis [m/s²]
    filter_natural_accel: bool = True         # feed the modelled station-point acceleration to the filter

    CONFIG_NAME = "nav config"

    def __post_init__(self):
        for name in ("filter_accel_sigma_mps2", "filter_bias_walk_mps2"):
            object.__setattr__(self, name, check_float(f"nav {name}", getattr(self, name), 0.0, lo_open=True))
        check_bool("nav filter_natural_accel", self.filter_natural_accel)


# ----------------------------------------------------------------------------------------------------------------
# thrust arcs in the CW model
# ----------------------------------------------------------------------------------------------------------------
def frame_rotation_generator(omega_rad_s: float, station_lat_deg: float) -> np.ndarray:
    """Ω (3, 3) with u̇_rsw = Ω u_rsw for a vector FIXED IN EME2000 seen in the station RSW frame.

    The station point is at rest in ITRF, so its RSW frame turns with the Earth: angular velocity ω ẑ, which in the
    station's RSW axes is ω (sin φ, 0, cos φ) (φ the geocentric latitude; ẑ = sin φ R̂ + cos φ Ŵ). Components of a
    fixed vector then obey u̇ = −ω_rsw × u.
    """
    lat = math.radians(station_lat_deg)
    w = omega_rad_s * np.array([math.sin(lat), 0.0, math.cos(lat)])
    skew = np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])
    return -skew


def arc_input_coefficients(a_c: np.ndarray, b_c: np.ndarray, rot_gen: np.ndarray, dt_s: float,
                           n_terms: int | None = None) -> np.ndarray:
    """Coefficients E (K, n, m) of the input matrix of a thrust arc from the step start: Γ(τ) = Σₖ Eₖ (τ/Δt)^k.

    For ẋ = A x + B u(t), u(t) = e^{Ω t} u₀ during [0, τ] (Ω = 0: direction held in the model frame) and no thrust
    after, x(Δt) = Φ(Δt) x(0) + Γ(τ) u₀ with

        Γ(τ) = Φ(Δt − τ) G(τ),   G(τ) = ∫₀^τ e^{A(τ−s)} B e^{Ωs} ds = upper-right block of exp([[A, B], [0, Ω]] τ)

    (Van Loan 1978). Both factors are entire in τ: with Φ(Δt − τ) = Φ(Δt) e^{−Aτ}, Γ(τ) = Φ(Δt) Σₖ Pₖ s^k, s = τ/Δt,
    Pₖ = Σ_{j=1..k} (−AΔt)^{k−j}/(k−j)! · UR((MΔt)^j)/j! (Cauchy product of the two Taylor series). τ = Δt, Ω = 0 is
    the zero-order hold (:func:`agents.policies.lqr.discretize_zoh`). Checked against scipy's expm in tests/test_nav.py.
    """
    n, m = b_c.shape
    aug = np.zeros((n + m, n + m))
    aug[:n, :n], aug[:n, n:], aug[n:, n:] = a_c, b_c, rot_gen
    if n_terms is None:  # terms fall like (ρΔt)^k/k!, ρ the largest rate of the model (ω): to below 1e-17
        rho = max(float(np.max(np.abs(np.linalg.eigvals(a_c)))), float(np.max(np.abs(np.linalg.eigvals(rot_gen)))))
        x, k, term = rho * dt_s, 1, 1.0
        while term > 1e-17 or k < MIN_TAYLOR_TERMS:
            k += 1
            term *= max(x, 1e-3) / k
        n_terms = k
    g_terms = [np.zeros((n, m))]            # UR((MΔt)^j)/j!, j = 0..K
    n_series = [np.eye(n)]                  # (−AΔt)^i/i!, i = 0..K
    pw = np.eye(n + m)
    for j in range(1, n_terms + 1):
        pw = pw @ (aug * dt_s) / j
        g_terms.append(pw[:n, n:].copy())
        n_series.append(n_series[-1] @ (-a_c * dt_s) / j)
    phi_dt = sla.expm(a_c * dt_s)
    coefs = np.zeros((n_terms, n, m))
    for k in range(1, n_terms + 1):
        p_k = sum(n_series[k - j] @ g_terms[j] for j in range(1, k + 1))
        coefs[k - 1] = phi_dt @ p_k
    return coefs


def arc_input_matrix(coefs: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Γ (N, n, m) at the arc fractions s = τ/Δt (N,) from :func:`arc_input_coefficients` (Horner, vectorized)."""
    s = np.asarray(s, dtype=float).reshape(-1)
    out = np.zeros((s.size,) + coefs.shape[1:])
    for c in coefs[::-1]:
        out = (out + c) * s[:, None, None]
    return out


def arc_input_matrix_expm(a_c: np.ndarray, b_c: np.ndarray, rot_gen: np.ndarray, dt_s: float,
                          tau_s: float) -> np.ndarray:
    """The same Γ(τ) (n, m) from two matrix exponentials (the reference of the tests; ~2 ms per call)."""
    n, m = b_c.shape
    aug = np.zeros((n + m, n + m))
    aug[:n, :n], aug[:n, n:], aug[n:, n:] = a_c, b_c, rot_gen
    g = sla.expm(aug * tau_s)[:n, n:]
    return sla.expm(a_c * (dt_s - tau_s)) @ g


# ----------------------------------------------------------------------------------------------------------------
# the filter
# ----------------------------------------------------------------------------------------------------------------
class NavFilter:
    """Constant-gain Kalman filter of the relative state on the discrete CW model, with an acceleration bias.

    State z = (x, y, z, ẋ, ẏ, ż, d_R, d_S, d_W) in the station RSW frame [m, m/s, m/s²], the velocity in the
    ROTATING frame. Between two fixes z⁻ = Φ z⁺ + Γ_nat a_nat + Γ_thrust u (module docstring), then
    z⁺ = z⁻ + L (fix − H z⁻). Per-row filter state (N, 11): z, an "initialized" flag, and the number of fixes
    filtered in this episode (the clock of the EME2000 frame: the step that just ended started at (k − 1)·Δt).

    ``NavFilter(env_config, settings)``: the env config fixes Δt, F, m₀, the GPS sigmas, the force model and the
    action mode/frame; ``settings`` a :class:`NavConfig` (default) or the RL ``ObsConfig`` (same field names).
    ``action_frame="EME2000"`` needs ``epoch_range_days = 0`` (the time of a step is k·Δt after the config epoch).
    """

    STATE_DIM = 11
    C_INIT, C_FIXES = 9, 10

    def __init__(self, env_config: GeoSKConfig, settings: FilterSettings | None = None):
        c = env_config
        s = NavConfig() if settings is None else settings
        sc = c.spacecraft_model
        self.pos_scale_m = position_scale_m(c)
        self.thrust_n, self.mass0_kg = float(sc.thrust_n), float(sc.mass_kg)
        self.accel_unit = self.thrust_n / self.mass0_kg  # scale of the bias output [m/s²]
        if c.thrusters is not None:  # obs[OBS_PREV_ACTION] is then the mean commanded force over the thrusters' sum
            self.thrust_n = float(sum(u.thrust_n for u in c.thrusters.resolve(sc.thrust_n)))
        self.r0 = float(c.station_radius_m)
        self.dt_s = float(c.control_interval_s)
        a_c, b_c = cw_matrices(OMEGA_STATION)
        ad, bd = discretize_zoh(a_c, b_c, c.control_interval_s)
        # GPS sigmas floored at 1 m and 1 mm/s (bias_observer's defaults)
        observer = bias_observer(ad, bd, c.gps_noise.sigmas(), s.filter_accel_sigma_mps2, s.filter_bias_walk_mps2)
        self.phi, self.gam, self.gain = (np.ascontiguousarray(m, dtype=float)
                                         for m in (observer.phi, observer.gam, observer.gain))
        # the gain of a fix k steps after the previous one (k = 1..): with a fix every step, the steady gain alone;
        # with the navigation option's sparse fixes and outages, the gains after coasting up to a day
        self.gains = self.gain[None]
        if c.navigation is not None:  # up to a day of coasting (a longer gap restarts the filter at the fix)
            self.gains = np.ascontiguousarray(observer.gains_after_coasting(
                c.navigation.fix_every, max(int(round(SECONDS_PER_DAY / self.dt_s)), c.navigation.fix_every)))
        self._natural = (StationAccel.build(c.force_model_resolved, self.r0, spacecraft=c.spacecraft_model)
                         if s.filter_natural_accel else None)
        self._init_thrust_model(c, a_c, b_c)

    # -- thrust model ----------------------------------------------------------------------------------------
    def _init_thrust_model(self, c: GeoSKConfig, a_c: np.ndarray, b_c: np.ndarray) -> None:
        self.throttle = c.action_mode == "throttle"
        self.inertial = c.action_frame == "EME2000"
        # throttle in RSW: the command is held in (nearly) the model frame over the whole step, so the ZOH Γ of the
        # prediction is exact; this branch keeps the arithmetic of the filter the RL agents were trained with
        self.zoh_exact = self.throttle and not self.inertial
        self.arc_coefs = None
        # what the compiled step reads when a mode does not use it (same dtypes and flags as the real ones, so
        # that one compiled specialization serves every mode)
        # (zoh_exact: thrust_response's whole-step Γ is the ZOH Γ, the arc series' Γ(Δt) there to 1e-14)
        self._arc_coefs_nb, self._gamma_full_nb = np.zeros((0, 6, 3)), np.array(self.gam[:6], order="C")
        if not self.zoh_exact:
            rot = frame_rotation_generator(OMEGA_STATION, c.station_lat_deg) if self.inertial else np.zeros((3, 3))
            self.arc_coefs = arc_input_coefficients(a_c, b_c, rot, self.dt_s)
            self.gamma_full = arc_input_matrix(self.arc_coefs, np.ones(1))[0]  # a whole step (throttle)
            self._arc_coefs_nb = np.ascontiguousarray(self.arc_coefs, dtype=float)
            self._gamma_full_nb = np.array(self.gamma_full, dtype=float, order="C")
        self._frames = None
        self.span_end_s = 0.0
        meta, values = np.zeros(FRAME_META_SIZE), np.zeros((1, FRAME_N_COLS))
        meta.setflags(write=False)  # the frame table's arrays are read-only
        values.setflags(write=False)
        self._frame_arrays = (meta, values, np.zeros(3))
        if self.inertial:
            if c.epoch_range_days != 0.0:
                raise ValueError("the navigation filter with action_frame 'EME2000' rotates the inertial thrust "
                                 "direction into the station frame at the time of each step, k·Δt after the config "
                                 f"epoch: it needs epoch_range_days = 0, got {c.epoch_range_days}")
            self.span_end_s = (c.steps_per_episode + 2) * self.dt_s
            self._frames = build_frame_table(Epoch.from_utc_iso(str(c.epoch)), 0.0, self.span_end_s)
            station = StationPoint(c.station_lon_deg, c.station_lat_deg, c.station_radius_m)
            self._r_station_itrf = np.ascontiguousarray(station.r_itrf_m, dtype=float)
            self._frame_arrays = (self._frames.meta, self._frames.values, self._r_station_itrf)

    def station_basis(self, t_s: np.ndarray) -> np.ndarray:
        """Station RSW bases (N, 3, 3) at TT seconds t_s (N,) after the epoch: rows R̂, Ŝ, Ŵ; u_rsw = basis @ u_eme.

        The env's fast path (the same interpolation table and kernel as its observations)."""
        t = np.ascontiguousarray(np.asarray(t_s, dtype=float).reshape(-1))
        bad = t[(t < 0.0) | (t > self.span_end_s)]
        if bad.size:
            raise ValueError(f"navigation filter: step time {bad[0]} s is outside the episode [0, {self.span_end_s}] s "
                             "the filter was built for (its env config's episode_days)")
        x_eme2000 = np.zeros((t.size, 6))
        station_states_nb(t, self._r_station_itrf, self._frames.meta, self._frames.values, x_eme2000)
        basis = np.empty((t.size, 3, 3))
        for i in range(t.size):  # the env's own RSW kernel (what its observations use); numpy's cross is slower
            rsw_rows_nb(x_eme2000[i, :3], x_eme2000[i, 3:], basis[i])
        return basis

    def thrust_response(self, obs: np.ndarray, fixes: np.ndarray, mass_kg: np.ndarray) -> np.ndarray:
        """Change (N, 6) of (x, y, z, ẋ, ẏ, ż) at the end of the step from the thrust of the step just taken.

        obs[OBS_PREV_ACTION] is the command of that step after the env's norm clipping; ``fixes`` (N,) the fixes
        filtered before this one (the step started at (fixes − 1)·Δt). Rows with fixes = 0 are fresh (no step yet).
        """
        obs = np.ascontiguousarray(obs, dtype=float)
        fixes = np.ascontiguousarray(np.asarray(fixes, dtype=float).reshape(-1))
        mass_kg = np.ascontiguousarray(np.asarray(mass_kg, dtype=float).reshape(-1))
        if obs.ndim != 2 or obs.shape[1] != OBS_DIM or fixes.shape != (obs.shape[0],) or fixes.shape != mass_kg.shape:
            raise ValueError(f"thrust_response: needs observations (N, {OBS_DIM}), fixes (N,) and masses (N,), got "
                             f"{obs.shape}, {fixes.shape} and {mass_kg.shape}")
        dz = np.empty((obs.shape[0], 6))
        bad = _nav_nb.thrust_response_nb(obs, fixes, mass_kg, *self._thrust_args(), dz)
        if bad != _nav_nb.OK:
            self._raise_step_time(fixes[bad])
        return dz

    def _thrust_args(self) -> tuple:
        """The thrust model's arguments of the compiled kernels (read at each call: the mode flags may be set)."""
        if not self.throttle and self.arc_coefs is None:
            raise ValueError("navigation filter: pulse arcs need the arc input coefficients; this filter was built "
                             "for throttle/RSW (zoh_exact)")
        meta, values, r_itrf = self._frame_arrays
        return (self.thrust_n, self.dt_s, ACTION_ON, PULSE_MIN_S, self.span_end_s, bool(self.throttle),
                bool(self.inertial), self._gamma_full_nb, self._arc_coefs_nb, meta, values, r_itrf)

    def _raise_step_time(self, fixes: float) -> None:
        t = (float(fixes) - 1.0) * self.dt_s
        raise ValueError(f"navigation filter: step time {t} s is outside the episode [0, {self.span_end_s}] s "
                         "the filter was built for (its env config's episode_days)")

    # -- natural acceleration --------------------------------------------------------------------------------
    def natural_accel(self, obs: np.ndarray) -> np.ndarray:
        """Modelled natural acceleration (N, 3) [m/s², station RSW] at the station point
        (:class:`agents.policies.relmotion.StationAccel`, with SRP; zeros if ``filter_natural_accel`` is off)."""
        if self._natural is None:
            return np.zeros((obs.shape[0], 3))
        return self._natural(obs)

    # -- filtering -------------------------------------------------------------------------------------------
    def initial_state(self, n: int) -> np.ndarray:
        return np.zeros((n, self.STATE_DIM))

    def check_input(self, obs: Any, state: Any) -> tuple[np.ndarray, np.ndarray]:
        """(N, 19) observations and (N, 11) states as float arrays; ValueError naming a bad shape or value."""
        obs = np.ascontiguousarray(obs, dtype=float)
        state = np.ascontiguousarray(state, dtype=float)
        if obs.ndim != 2 or obs.shape[1] != OBS_DIM:
            raise ValueError(f"navigation filter: observations must have shape (N, {OBS_DIM}), got {obs.shape}")
        if state.shape != (obs.shape[0], self.STATE_DIM):
            raise ValueError(f"navigation filter: state must have shape ({obs.shape[0]}, {self.STATE_DIM}) for "
                             f"{obs.shape[0]} observation(s), got {state.shape}")
        if not _nav_nb.all_finite_nb(obs):  # the fast check; the message names the first bad value
            raise ValueError(f"navigation filter: non-finite observation {first_non_finite(obs)}")
        return obs, state

    def update(self, obs: np.ndarray, state: np.ndarray,
               coast: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Filtered (N, 9) estimates [m, m/s, m/s²] and the new state, from observations (N, 19) and the state.

        ``coast`` (N,) ints, with the ``navigation`` option: 0 where the observation holds a fix already filtered
        (``fix_age_days`` > 0: the row coasts on the model, without a measurement update), else the steps since the
        previous fix: its gain weighs the coasting (:attr:`gains`), and after more than a day without a fix the
        filter restarts at the new one (its constant-bias model drifts by ~5 km a day when it coasts, and the gain
        would put that into the bias). None: a new fix every step."""
        obs, state = self.check_input(obs, state)
        n = obs.shape[0]
        if coast is None:
            which = np.zeros(n, dtype=np.int64)
        else:
            c = np.asarray(coast).reshape(-1)
            if c.shape != (n,) or np.any(c < 0):
                raise ValueError(f"navigation filter: coast must be ({n},) non-negative step counts, got {coast!r}")
            which = np.where(c > len(self.gains), _nav_nb.RESTART, c - 1).astype(np.int64)  # 0 → COAST (−1)
        z, new_state = np.empty((n, 9)), np.empty((n, self.STATE_DIM))
        nat = self._natural
        # compiled (agents/policies/_nav_nb.nav_update_nb), per row: the fix's velocity is the INERTIAL difference
        # in station axes, CW's state the velocity in the rotating station frame, ρ̇ = Δv − ω × ρ (at 40 km
        # along-track the two differ by 3 m/s); z⁻ = Φ z + Γ a_nat + the thrust response (zoh_exact: Φ z +
        # Γ (u + a_nat), the arithmetic of the RL agents' filter); z⁺ = z⁻ + L (y − H z⁻); fresh rows start at y
        thrust_n, dt_s, action_on, pulse_min_s, span_end_s, throttle, inertial, gamma_full, arc_coefs, meta, \
            values, r_itrf = self._thrust_args()
        bad = _nav_nb.nav_update_nb(
            obs, state, self.phi, self.gam, self.gains, gamma_full, arc_coefs,
            _NO_TIDES if nat is None else nat.tide_table, self.pos_scale_m, VEL_SCALE_MPS, OMEGA_STATION,
            self.mass0_kg, thrust_n, dt_s, 0.0 if nat is None else nat.radial,
            0.0 if nat is None else nat.srp_per_mass, OBS_SUN.start, self.r0 if nat is None else nat.r0_m,
            action_on, pulse_min_s, span_end_s, bool(self.zoh_exact), throttle, inertial, nat is not None, meta,
            values, r_itrf, which, z, new_state)
        if bad != _nav_nb.OK:
            self._raise_step_time(state[bad, self.C_FIXES])
        return z, new_state


# ----------------------------------------------------------------------------------------------------------------
# the filter in front of a policy
# ----------------------------------------------------------------------------------------------------------------
def _lon_lat_rad(p_rsw: np.ndarray, r0: float) -> tuple[np.ndarray, np.ndarray]:
    """Longitude and latitude offsets [rad] of station-RSW positions (N, 3) seen from the Earth's centre."""
    x = r0 + p_rsw[:, 0]
    return np.arctan2(p_rsw[:, 1], x), np.arctan2(p_rsw[:, 2], np.hypot(x, p_rsw[:, 1]))


class NavFilteredPolicy(Policy):
    """Any :class:`agents.policies.base.Policy` behind a :class:`NavFilter` (module docstring).

    ``NavFilteredPolicy(policy, env_config=None, obs_config=None)``: the wrapped policy, the env config it runs in
    (default: the policy's) and the filter settings (:class:`NavConfig`, a mapping of its keys, or the RL
    ``ObsConfig``; default NavConfig()). Per-row state: the filter's (N, 11; the first 9 columns are the filtered
    estimate), with the ``navigation`` option the steps since the last fix and the bias's day mean (R, S, W) [m/s²],
    then the wrapped policy's. Attributes the wrapper lacks are the wrapped policy's (e.g. the TPM's
    ``plans`` and ``burns()``).
    """

    reads_ops_extras = True  # coasts on a held fix; passes the entries to the wrapped policy

    def __init__(self, policy: Policy, env_config: GeoSKConfig | None = None,
                 obs_config: FilterSettings | Mapping[str, Any] | None = None):
        if not isinstance(policy, Policy):
            raise TypeError(f"NavFilteredPolicy wraps an agents.policies.base.Policy, got {type(policy).__name__}")
        super().__init__(policy.env_config if env_config is None else env_config)
        mine, theirs = self.env_config.to_dict(), policy.env_config.to_dict()
        differ = [k for k in MATCHING_ENV_KEYS if mine[k] != theirs[k]]
        if differ:  # the filter would model another thrust, step or scaling than the policy commands
            raise ValueError(f"NavFilteredPolicy: the env config differs from the wrapped policy's in {differ} "
                             f"({', '.join(f'{k}: {mine[k]!r} vs {theirs[k]!r}' for k in differ)})")
        if isinstance(obs_config, Mapping):
            obs_config = NavConfig.from_dict(obs_config)
        self.policy = policy
        self.filter = NavFilter(self.env_config, obs_config)
        self.lon_hw_rad = math.radians(self.env_config.window.lon_halfwidth_deg)
        self.lat_hw_rad = math.radians(self.env_config.window.lat_halfwidth_deg)
        self.name = f"{getattr(policy, 'name', type(policy).__name__)}+nav"
        from geosk_env.engine import obs_extra_names

        extra = obs_extra_names(self.env_config)
        self._age_col = extra.index("fix_age_days") if "fix_age_days" in extra else None
        # a fix later than the scenario's fix_every is an outage: the filter then coasts on its day-mean bias
        nav = self.env_config.navigation
        self._fix_every = 1 if nav is None else nav.fix_every
        self._slow_weight = min(1.0, self._fix_every * self.dt_s / BIAS_MEAN_TIME_S)

    def __getattr__(self, name: str) -> Any:
        policy = self.__dict__.get("policy")
        if policy is None or name.startswith("__"):
            raise AttributeError(name)
        return getattr(policy, name)

    def reset(self) -> None:
        super().reset()
        self.policy.reset()

    def initial_state(self, n: int) -> np.ndarray:
        # with navigation: the steps since the last fix, then the day-mean bias (R, S, W) [m/s²]
        since = [np.zeros((n, 1 + 3))] if self._age_col is not None else []
        return np.concatenate([self.filter.initial_state(n), *since, self.policy.initial_state(n)], axis=1)

    def filtered_observation(self, obs: np.ndarray, z: np.ndarray) -> np.ndarray:
        """The env-format observation (N, 19) float64 of the filtered states z (N, ≥6) and the raw obs (N, 19)."""
        obs = np.ascontiguousarray(obs, dtype=float)
        z = np.ascontiguousarray(z, dtype=float)
        if obs.ndim != 2 or obs.shape[1] != OBS_DIM or z.ndim != 2 or z.shape[0] != obs.shape[0] or z.shape[1] < 6:
            raise ValueError(f"filtered_observation: needs observations (N, {OBS_DIM}) and states (N, >=6), got "
                             f"{obs.shape} and {z.shape}")
        out = np.empty(obs.shape)
        # compiled (_nav_nb.filtered_observation_nb): the filtered position, the inertial velocity difference
        # Δv = ρ̇ + ω × ρ, and the env's longitude/latitude errors (from the fix's ITRF position) moved by the
        # filter's correction: atan2 of the filtered minus that of the raw station-RSW position (_lon_lat_rad)
        _nav_nb.filtered_observation_nb(obs, z, self.pos_scale_m, self.vel_scale_mps, OMEGA_STATION,
                                        self.station_radius_m, self.lon_hw_rad, self.lat_hw_rad, out)
        return out

    def _act(self, obs: np.ndarray, state: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        nf = self.filter.STATE_DIM
        # the operations entries: a held fix (its age > 0) is not measured again, the filter coasts; the entries
        # pass on to the wrapped policy after the filtered 19
        obs19, extras = obs[:, :OBS_DIM], obs[:, OBS_DIM:]
        coast = None
        filter_in = state[:, :nf]
        if self._age_col is not None:  # the steps since the last fix and the day-mean bias (state columns after
            since = state[:, nf] + 1.0  # the filter's)
            fresh = extras[:, self._age_col] <= 0.0
            slow = state[:, nf + 1:nf + 4].copy()
            coast = np.where(fresh, since, 0.0).astype(np.int64)
            # an outage (no fix for fix_every steps or more): coast on the bias's day mean, not on its latest value.
            # The latest swings by ~5e-7 m/s² within a day around each firing (the thrusters' on-times are filtered
            # as one pulse), which coasting turns into along-track errors of 1.5·b·t² (5 km after a day, 90 km
            # after four); its mean over a day holds what the model leaves out
            outage = ~fresh & (since >= self._fix_every)
            if np.any(outage):
                filter_in = filter_in.copy()
                filter_in[outage, 6:9] = slow[outage]
            since = np.where(fresh, 0.0, since)
            nf_all = nf + 4
        else:
            nf_all = nf
        z, filter_state = self.filter.update(obs19, filter_in, coast)
        if coast is not None:  # the day mean follows the bias at each new fix (exponential, BIAS_MEAN_TIME_S)
            slow[fresh] += self._slow_weight * (z[fresh, 6:9] - slow[fresh])
        filtered = self.filtered_observation(obs19, z)
        if extras.shape[1] and self.policy.obs_dim > OBS_DIM:  # a policy planning on GeoSK-v0's 19 gets those only
            filtered = np.concatenate([filtered, extras], axis=1)
        actions, policy_state = self.policy.predict(filtered, state=state[:, nf_all:])
        policy_state = np.asarray(policy_state, dtype=float).reshape(obs.shape[0], -1)
        mine = [filter_state] if coast is None else [filter_state, since[:, None], slow]
        return actions, np.concatenate([*mine, policy_state], axis=1)
