"""Any GeoSK-v0 policy flying body-fixed thrusters: its thrust vector allocated to the thrusters each step.

>>> inner = MPCPolicy(scenario.without_ops().with_overrides(action_mode="throttle"))
>>> policy = ThrusterAllocation(inner, scenario)          # scenario: a GeoSK config with ``thrusters``
>>> action, _ = policy.predict(obs)                       # (K,) thruster commands in [0, 1]

The inner policy plans as on GeoSK-v0 (a thrust vector f = a·F in RSW, held over the step). Each step the wrapper
chooses the commands u ∈ [0, 1]^K that deliver f's along-track and cross-track parts with the least propellant,

    min Σ u_i F_i   s.t.   Σ u_i F_i (d_i·Ŝ, d_i·Ŵ) = (f_S, f_W),   0 ≤ u_i ≤ 1 (0 for a thruster announced failed),

a linear programme (HiGHS through ``scipy.optimize.linprog``). The radial part is what the thrusters give (the
anti-nadir layout pushes toward the Earth): the inner policy's feedback absorbs it, as the yardstick
(:mod:`geosk_env.ops.limit`) leaves it free. A force the thrusters cannot deliver (too large, or a direction a
layout with a failed thruster lacks) becomes the closest deliverable one, |error|₁ least. In pulse mode u is the
on-time fraction: the same impulse as the throttle command. The firing rules, eclipses and errors are the env's: the
inner policy does not know them.
"""
from __future__ import annotations

import numpy as np
from scipy.optimize import linprog

from geosk_env.config import GeoSKConfig

from .base import Policy

OBS_DIM_V0 = 19  # the inner policy's observation: GeoSK-v0's entries (the operations entries follow them)


class ThrusterAllocation(Policy):
    """``inner`` (a GeoSK-v0 policy with an RSW thrust vector) on the thrusters of ``env_config``."""

    def __init__(self, inner: Policy, env_config: GeoSKConfig):
        super().__init__(env_config)
        c = self.env_config
        if c.thrusters is None:
            raise ValueError("ThrusterAllocation needs a scenario with thrusters")
        if inner.env_config.action_frame != "RSW":
            raise ValueError(f"ThrusterAllocation needs an inner policy commanding RSW thrust, got action_frame "
                             f"{inner.env_config.action_frame!r}")
        self.inner = inner
        self.units = c.thrusters.resolve(c.spacecraft_model.thrust_n)
        self.f_inner = float(inner.env_config.spacecraft_model.thrust_n)
        self.thrust = np.array([u.thrust_n for u in self.units])
        self.a_eq = (np.array([u.unit for u in self.units])[:, 1:3] * self.thrust[:, None]).T  # (2, K) [N]
        self.announced = c.failures is not None and c.failures.announced
        self.health_at = OBS_DIM_V0 + (1 if c.navigation is not None else 0)
        from geosk_env.engine import obs_extra_names

        self._extra = obs_extra_names(c)
        inner_extra = obs_extra_names(inner.env_config)
        if inner_extra != self._extra[:len(inner_extra)]:
            raise ValueError(f"ThrusterAllocation: the inner policy's observation entries {list(inner_extra)} are not "
                             f"the first of the scenario's {list(self._extra)}")
        self.inner_dim = OBS_DIM_V0 + len(inner_extra)

    def reset(self) -> None:
        self.inner.reset()

    def allocate(self, f_sw: np.ndarray, working: np.ndarray) -> np.ndarray:
        """Commands (K,) for the along/cross-track force ``f_sw`` (2,) [N] with the thrusters ``working`` (K,) bool."""
        k = len(self.units)
        bounds = [(0.0, 1.0 if w else 0.0) for w in working]
        if not np.any(f_sw):
            return np.zeros(k)
        res = linprog(self.thrust, A_eq=self.a_eq, b_eq=f_sw, bounds=bounds, method="highs")
        if res.status == 0:
            return np.clip(res.x, 0.0, 1.0)
        # beyond the thrusters' reach (too large, or a direction a failed layout cannot give): the closest deliverable
        # force in the L1 sense, propellant as the tie-break (variables u, then the slacks s+ and s- of S and W)
        c = np.concatenate([1e-6 * self.thrust / self.thrust.max(), np.ones(4)])
        a = np.hstack([self.a_eq, np.eye(2), -np.eye(2)])
        res = linprog(c, A_eq=a, b_eq=f_sw, bounds=bounds + [(0.0, None)] * 4, method="highs")
        return np.clip(res.x[:k], 0.0, 1.0) if res.status == 0 else np.zeros(k)

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        """The inner policy's step on GeoSK-v0's 19 entries, its vector allocated; the state is the inner's."""
        obs = np.asarray(observation, dtype=np.float64)
        dim = OBS_DIM_V0 + len(self._extra)
        if obs.shape[-1:] != (dim,) or obs.ndim not in (1, 2):
            raise ValueError(f"observation must have shape ({dim},) or (N, {dim}), got {obs.shape}")
        single = obs.ndim == 1
        rows = obs.reshape(1, -1) if single else obs
        # the inner policy's own entries: GeoSK-v0's 19, then the fix's age if it coasts its filter on held fixes
        a, new_state = self.inner.predict(rows[:, :self.inner_dim], state, episode_start, deterministic)
        out, _ = self._act(np.hstack([np.asarray(a, dtype=np.float64).reshape(len(rows), 3), rows[:, OBS_DIM_V0:]]),
                           None)
        return (out[0] if single else out), new_state

    def _act(self, obs: np.ndarray, state):
        """Commands (N, K) from rows (inner action (3,), then the operations entries of the observation)."""
        k = len(self.units)
        out = np.zeros((len(obs), k), dtype=np.float32)
        for i, row in enumerate(obs):
            h = self.health_at - OBS_DIM_V0 + 3
            working = row[h:h + k] > 0.5 if self.announced else np.ones(k, dtype=bool)
            out[i] = self.allocate(row[1:3] * self.f_inner, working)
        return out, state
