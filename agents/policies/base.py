"""Common interface of the GeoSK-v0 reference policies (stable-baselines3 style).

>>> policy = LQRPolicy(env.unwrapped.config)
>>> obs, info = env.reset(seed=0); policy.reset()
>>> action, state = policy.predict(obs)

``predict`` takes one observation (shape (19,)) or a batch (N, 19) and returns actions of the same leading
shape in the env's action space ``Box(-1, 1, (3,))`` (thrust as a fraction of F, norm ≤ 1). A policy may keep an
internal state per batch row (e.g. a navigation filter): it is reset by :meth:`Policy.reset`, by
``episode_start`` (a bool per row, as SB3 passes it), and when the batch size changes. The ``state`` argument, when
given, replaces the internal state (functional use); the new state is always returned.
"""
from __future__ import annotations

import math
from abc import ABC, abstractmethod
from pathlib import Path
from typing import Any

import numpy as np

from geosk_env.config import GeoSKConfig
from geosk_env.dynamics.rsw import rsw_basis
from geosk_env.observe import (OBS_DIM, OBS_FIX_DR, OBS_FIX_DV, OBS_NAMES, OBS_PROPELLANT, VEL_SCALE_MPS,
                               station_states_nb)

from .relmotion import rotating_velocity


def station_states(frame_table: Any, r_itrf_m: np.ndarray, t_s: Any) -> np.ndarray:
    """EME2000 states (M, 6) of the station point (at rest in ITRF, ``r_itrf_m`` C-contiguous (3,)) at TT seconds
    ``t_s`` (M,) after the epoch, through a propagator's ``frame_table`` (the env's own compiled fast path)."""
    t = np.ascontiguousarray(np.atleast_1d(np.asarray(t_s, dtype=float)))
    out = np.zeros((t.size, 6))
    station_states_nb(t, r_itrf_m, frame_table.meta, frame_table.values, out)
    return out


def absolute_state(x_station: np.ndarray, rel: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(EME2000 state (6,), station RSW basis (3, 3)) of a deviation ``rel`` (6,) [m, m/s] in the RSW axes of the
    station state ``x_station`` (6,): rows R̂, Ŝ, Ŵ, so EME2000 = basisᵀ · RSW."""
    basis = rsw_basis(x_station[:3], x_station[3:])
    return np.concatenate([x_station[:3] + basis.T @ rel[:3], x_station[3:] + basis.T @ rel[3:]]), basis


def position_scale_m(config: GeoSKConfig) -> float:
    """The env's scale of obs[OBS_FIX_DR] [m]: the along-track half-width of the window at the station radius."""
    return config.station_radius_m * math.radians(config.window.lon_halfwidth_deg)


def fix_deviation(obs: np.ndarray, pos_scale_m: float) -> np.ndarray:
    """GPS-fix deviation from the station point in station RSW, SI: (N, 6) [m, m, m, m/s, m/s, m/s], the velocity
    the INERTIAL difference (as the observation's)."""
    return np.concatenate([obs[:, OBS_FIX_DR] * pos_scale_m, obs[:, OBS_FIX_DV] * VEL_SCALE_MPS], axis=1)


def first_non_finite(obs: np.ndarray) -> str:
    """'' if the observations (N, 19) are finite, else the first bad one: "nan (row r, index i 'name')"."""
    if np.all(np.isfinite(obs)):
        return ""
    r, i = np.argwhere(~np.isfinite(obs))[0]
    return f"{obs[r, i]} (row {r}, index {i} {OBS_NAMES[i]!r})"


def mass_from_obs(obs: np.ndarray, mass0_kg: float) -> np.ndarray:
    """Current mass (N,) [kg] from the propellant-used observation (% of m0)."""
    return mass0_kg * (1.0 - obs[:, OBS_PROPELLANT] / 100.0)


class Policy(ABC):
    """Base of the reference policies: the env scaling, observation decoding and thrust-fraction encoding."""

    # A policy that reads the operations options' observation entries (after GeoSK-v0's 19: the fix's age, the
    # thrusters' health) sets this; the others get the first 19 in ``_act``.
    reads_ops_extras: bool = False

    def __init__(self, env_config: GeoSKConfig | str | Path | dict | None = None):
        from geosk_env.env import resolve_config

        self.env_config: GeoSKConfig = resolve_config(env_config, {})
        c = self.env_config
        sc = c.spacecraft_model
        from geosk_env.engine import obs_extra_names

        self.obs_dim = OBS_DIM + len(obs_extra_names(c))  # with the operations options' entries
        self.station_radius_m = float(c.station_radius_m)
        self.pos_scale_m = position_scale_m(c)
        self.vel_scale_mps = VEL_SCALE_MPS
        self.dt_s = float(c.control_interval_s)
        self.thrust_n = float(sc.thrust_n)
        self.mass0_kg = float(sc.mass_kg)
        self._state: np.ndarray | None = None

    # -- interface -------------------------------------------------------------------------------------------
    def reset(self) -> None:
        """Forget the internal state (call at every env reset, or pass ``episode_start``)."""
        self._state = None

    def predict(self, observation: Any, state: Any = None, episode_start: Any = None,
                deterministic: bool = True) -> tuple[np.ndarray, Any]:
        obs = np.asarray(observation, dtype=float)
        single = obs.ndim == 1
        dim = self.obs_dim
        if obs.shape[-1:] != (dim,) or obs.ndim not in (1, 2):
            raise ValueError(f"observation must have shape ({dim},) or (N, {dim}), got {obs.shape}")
        obs2 = obs.reshape(1, dim) if single else obs
        if dim != OBS_DIM and not self.reads_ops_extras:  # the operations entries follow GeoSK-v0's 19
            obs2 = obs2[:, :OBS_DIM]
        n = obs2.shape[0]
        if not np.isfinite(obs2).all():
            raise ValueError(f"observation holds a non-finite value {first_non_finite(obs2)}")
        # (a per-step path: no arrays built for the common cases, one copy of the state)
        start = None
        if episode_start is not None and episode_start is not False:
            start = np.broadcast_to(np.asarray(episode_start, dtype=bool).reshape(-1), (n,))
        st = self._state if state is None else np.asarray(state, dtype=float)
        if st is not None:
            st = st.reshape(1, -1) if single and st.ndim == 1 else st
            if st.shape[0] != n:
                st = None
        # a copy: _act may write into it, and the caller may hold the state returned last time
        st = np.asarray(self.initial_state(n), dtype=float) if st is None else np.array(st, dtype=float)
        if start is not None and start.any():
            st[start] = self.initial_state(int(start.sum()))
        actions, st = self._act(obs2, st)
        actions = np.asarray(actions, dtype=np.float32)
        self._state = st
        if single:
            return actions[0], st[0]
        return actions, st

    # -- for subclasses ----------------------------------------------------------------------------------------
    def initial_state(self, n: int) -> np.ndarray:
        """The state of ``n`` fresh rows (N, 0) for a memoryless policy."""
        return np.zeros((n, 0))

    @abstractmethod
    def _act(self, obs: np.ndarray, state: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Actions (N, 3) and the new state from observations (N, 19; N, 19 + extras with ``reads_ops_extras``)
        and the state (N, ·)."""

    # -- helpers ---------------------------------------------------------------------------------------------
    def relative_state(self, obs: np.ndarray) -> np.ndarray:
        """GPS-fix deviation from the station point in station RSW, SI: (N, 6) [m, m, m, m/s, m/s, m/s]."""
        return fix_deviation(obs, self.pos_scale_m)

    def relative_state_rotating(self, obs: np.ndarray, omega_rad_s: float) -> np.ndarray:
        """The same deviation with the velocity seen in the frame rotating with the station (CW/Hill frame).

        obs[OBS_FIX_DV] is the INERTIAL velocity difference in station RSW axes; the rotating-frame velocity is
        v − ω × Δr (:func:`agents.policies.relmotion.rotating_velocity`).
        """
        return rotating_velocity(self.relative_state(obs), omega_rad_s)

    def mass_kg(self, obs: np.ndarray) -> np.ndarray:
        """Current mass (N,) from the propellant-used observation (% of m0)."""
        return mass_from_obs(obs, self.mass0_kg)

    def accel_to_action(self, accel: np.ndarray, mass: np.ndarray) -> np.ndarray:
        """Thrust fraction a = u·m/F (N, 3), scaled to norm ≤ 1 (the thruster limit, as the env does)."""
        a = accel * (mass / self.thrust_n)[:, None]
        nrm = np.linalg.norm(a, axis=1)
        scale = np.where(nrm > 1.0, 1.0 / np.maximum(nrm, 1e-300), 1.0)
        return a * scale[:, None]
