"""Batched GeoSK-v0: N satellites stepped by one compiled call (``gym.make_vec("GeoSK-v0", num_envs=N)``).

Sub-environment i, reset with ``seed = s``, reproduces ``GeoSKEnv`` reset with ``seed = s + i`` exactly (the same
per-satellite random streams, drawn in the same order, and the same compiled physics).
"""
from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from .config import GeoSKConfig
from .engine import Engine, real_array
from .env import action_space, observation_space, resolve_config


def positive_int_from_env(name: str) -> int | None:
    """The environment variable ``name`` as a positive integer, None when unset or blank; ValueError naming the
    variable and its value otherwise (``GEOSK_NUM_THREADS`` here, ``GEOSK_WORKERS`` for evaluate.py)."""
    value = os.environ.get(name, "").strip()
    if not value:
        return None
    try:
        n = int(value)
    except ValueError:
        n = 0
    if n < 1:
        raise ValueError(f"{name} must be a positive integer, got {value!r}")
    return n


def default_threads() -> int:
    """Threads for a batched step: ``GEOSK_NUM_THREADS`` if set, else the CPUs this process may use."""
    n = positive_int_from_env("GEOSK_NUM_THREADS")
    if n is not None:
        return n
    try:
        return max(len(os.sched_getaffinity(0)), 1)
    except (AttributeError, OSError):  # not on every platform
        return os.cpu_count() or 1


class GeoSKVectorEnv(VectorEnv):
    """N GeoSK-v0 satellites in one batch (same scenario, independent random streams).

    Arguments as :class:`geosk_env.env.GeoSKEnv`, plus ``num_envs``, ``autoreset_mode`` ("NextStep", the
    Gymnasium default, or "SameStep": the final observation then goes in ``infos["final_obs"]``),
    ``max_episode_steps`` and ``parallel`` (split the batch over threads; the kernel releases the GIL). The
    thread count is ``GEOSK_NUM_THREADS`` if set (a positive integer: a Ray trial or a batch job sets it to the
    cores it was given), else the cores this process may run on.
    """

    metadata = {"render_modes": [], "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(self, num_envs: int = 8, config: GeoSKConfig | str | Path | dict | None = None,
                 autoreset_mode: str | AutoresetMode = AutoresetMode.NEXT_STEP, max_episode_steps: int | None = None,
                 parallel: bool = True, render_mode: str | None = None, **overrides: Any):
        if not isinstance(num_envs, (int, np.integer)) or num_envs < 1:
            raise ValueError(f"num_envs must be a positive integer, got {num_envs!r}")
        if render_mode is not None:
            raise ValueError("the batched GeoSK-v0 does not render; use GeoSKEnv(render_mode=...)")
        self.config = resolve_config(config, overrides)
        self.num_envs = int(num_envs)
        self.autoreset_mode = AutoresetMode(autoreset_mode)
        if self.autoreset_mode == AutoresetMode.DISABLED:
            raise ValueError("autoreset_mode must be NextStep or SameStep")
        self.metadata = dict(self.metadata, autoreset_mode=self.autoreset_mode)
        n_threads = default_threads() if parallel and self.num_envs >= 8 else 1
        self.engine = Engine(self.config, self.num_envs, max_episode_steps, n_threads=n_threads)
        self.single_action_space = action_space(self.config)
        self.single_observation_space = observation_space(self.config)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self._rngs: list[np.random.Generator] = [seeding.np_random(None)[0] for _ in range(self.num_envs)]
        self._needs_reset = np.zeros(self.num_envs, dtype=bool)

    def reset(self, *, seed: int | list[int | None] | None = None, options: dict | None = None):
        with self.engine.exclusive("reset"):
            return self._reset(seed)

    def _reset(self, seed):
        if seed is None:
            seeds: list[int | None] = [None] * self.num_envs
        elif isinstance(seed, (int, np.integer)):
            seeds = [int(seed) + i for i in range(self.num_envs)]
        else:
            seeds = list(seed)
            if len(seeds) != self.num_envs:
                raise ValueError(f"need {self.num_envs} seeds, got {len(seeds)}")
        for i, s in enumerate(seeds):
            if s is not None:  # unseeded: continue the stream, as gymnasium's Env.reset(seed=None) does
                self._rngs[i] = seeding.np_random(s)[0]
            self.engine.reset_one(i, self._rngs[i])
        self._needs_reset[:] = False
        obs, info = self.engine.observe(np.arange(self.num_envs))
        return obs, self._mask(info)

    def step(self, actions):
        """One step of every satellite. A sub-environment whose episode ended in the previous step is reset
        instead of stepped (NextStep mode; its action is ignored), so that no satellite steps beyond its span.
        Calling this from two threads at once raises RuntimeError (an env is not thread-safe)."""
        with self.engine.exclusive("step"):
            return self._step(actions)

    def _step(self, actions):
        a = real_array(actions, "actions")
        dim = self.engine.action_dim
        if a.shape != (self.num_envs, dim):
            raise ValueError(f"actions must have shape ({self.num_envs}, {dim}), got {a.shape}")
        if self.autoreset_mode == AutoresetMode.NEXT_STEP and self._needs_reset.any():
            return self._step_with_resets(a)
        res = self.engine.step(a, self._rngs)
        done = res.terminated | res.truncated
        info = self._mask(res.info)
        if self.autoreset_mode == AutoresetMode.NEXT_STEP:
            self._needs_reset = done.copy()
            return res.obs, res.reward, res.terminated, res.truncated, info
        # SAME_STEP: reset finished satellites now, keep their final observation and info
        obs = res.obs
        if done.any():
            idx = np.flatnonzero(done)
            final_obs = np.zeros_like(obs)
            final_obs[idx] = obs[idx]
            for i in idx:
                self.engine.reset_one(int(i), self._rngs[int(i)])
            new_obs, reset_info = self.engine.observe(idx)
            info = self._info_with_resets(res.info, idx, reset_info)
            info["final_obs"] = final_obs
            info["_final_obs"] = done.copy()
            info["final_info"] = {}
            for k, v in res.info.items():
                info["final_info"][k] = v if not isinstance(v, dict) else {**v, **{"_" + n: done.copy() for n in v}}
                info["final_info"]["_" + k] = done.copy()
            info["_final_info"] = done.copy()
            obs = obs.copy()
            obs[idx] = new_obs
        return obs, res.reward, res.terminated, res.truncated, info

    def _step_with_resets(self, a: np.ndarray):
        """NEXT_STEP mode: satellites that finished last step reset now (their action is ignored)."""
        idx_reset = np.flatnonzero(self._needs_reset)
        res = self.engine.step(a, self._rngs, draw=~self._needs_reset)
        for i in idx_reset:
            self.engine.reset_one(int(i), self._rngs[int(i)])
        new_obs, reset_info = self.engine.observe(idx_reset)
        obs = res.obs.copy()
        obs[idx_reset] = new_obs
        reward = res.reward.copy()
        reward[idx_reset] = 0.0
        term = res.terminated.copy()
        trunc = res.truncated.copy()
        term[idx_reset] = False
        trunc[idx_reset] = False
        self._needs_reset = term | trunc
        return obs, reward, term, trunc, self._info_with_resets(res.info, idx_reset, reset_info)

    def _info_with_resets(self, step_info: dict[str, np.ndarray], idx: np.ndarray,
                          reset_info: dict[str, np.ndarray]) -> dict[str, Any]:
        """Gymnasium 1.x: sub-envs ``idx``, reset in this step, report their reset info (as ``SyncVectorEnv``);
        keys that only a step produces are masked out for them (``info["_" + key][i]`` False)."""
        out: dict[str, Any] = {}
        for k, v in step_info.items():
            if isinstance(v, dict):  # nested (reward_terms): only a step produces it, masked out for idx
                out[k] = self._info_with_resets(v, idx, {})
                out["_" + k] = np.ones(self.num_envs, dtype=bool)
                out["_" + k][idx] = False
                continue
            v = v.copy()
            mask = np.ones(self.num_envs, dtype=bool)
            if k in reset_info:
                v[idx] = reset_info[k]
            else:
                v[idx] = 0
                mask[idx] = False
            out[k], out["_" + k] = v, mask
        for k, v in reset_info.items():
            if k not in step_info:
                full = np.zeros((self.num_envs,) + v.shape[1:], dtype=v.dtype)
                full[idx] = v
                mask = np.zeros(self.num_envs, dtype=bool)
                mask[idx] = True
                out[k], out["_" + k] = full, mask
        return out

    def _mask(self, info: dict[str, np.ndarray]) -> dict[str, Any]:
        out: dict[str, Any] = {}
        for k, v in info.items():
            out[k] = self._mask(v) if isinstance(v, dict) else v
            out["_" + k] = np.ones(self.num_envs, dtype=bool)
        return out

    def close_extras(self, **kwargs):
        pass


def make_vec(num_envs: int = 8, **kwargs: Any) -> GeoSKVectorEnv:
    """The ``vector_entry_point`` of GeoSK-v0 (``gym.make_vec`` passes ``num_envs`` and the env kwargs)."""
    kwargs.pop("vectorization_mode", None)
    return GeoSKVectorEnv(num_envs=num_envs, **kwargs)
