"""Training on a mix of GeoSK-v0 scenarios (``train.env_mix``): one SB3 VecEnv that concatenates groups of envs.

GeoSK-v0 flies one station and one spacecraft per batched env (``station_lon_deg``, ``spacecraft`` are fixed at
construction; only the start epoch is drawn per episode). ``train.env_mix`` (a list of GeoSK-v0 override mappings)
splits the ``train.num_envs`` envs into one group per entry (:func:`group_sizes`: sizes differ by at most one, the
first groups take the remainder); group g runs ``env:`` with entry g's overrides, through its own observation
pipeline (:class:`agents.rl.obs.ObsPipeline`: the navigation filter is built for the group's station, window and
spacecraft, and the act transform's ``accel_unit`` scale for its spacecraft's F/m₀), and its envs are seeded
``seed + offset_g, ...`` with ``offset_g`` the number of envs of the groups before it, so that env i of the mix gets
seed ``seed + i`` exactly as env i of an unmixed run. :class:`MixVecEnv` presents the groups to VecMonitor,
VecNormalize and the algorithm as one VecEnv of ``num_envs`` envs (one set of normalization statistics, one
rollout buffer): it concatenates observations, rewards, dones and infos in group order and routes the actions and
the per-env calls (``get_attr``, ``env_method``, ...) to the group that owns the env.

The keys an entry may not set are those that change what an action means for the agent as a whole
(:data:`FIXED_KEYS`: the action mode and frame, which :class:`agents.rl.policy.RLPolicy` takes from ``env:``, and
the control interval, which every evaluated scenario must share with ``env:``).
"""
from __future__ import annotations

from typing import Any, Iterable, Mapping, Sequence

import numpy as np
from stable_baselines3.common.vec_env.base_vec_env import VecEnv

from .act import AGENT_ACTION_KEYS, TRAINING_MATCH_KEYS

FIXED_KEYS = AGENT_ACTION_KEYS + TRAINING_MATCH_KEYS


def group_sizes(num_envs: int, num_groups: int) -> list[int]:
    """``num_envs`` split into ``num_groups`` near-equal groups (ValueError naming both if a group would be empty)."""
    if num_groups < 1:
        raise ValueError(f"train env_mix needs at least one entry, got {num_groups}")
    if num_envs < num_groups:
        raise ValueError(f"train num_envs {num_envs} leaves {num_groups - num_envs} of the {num_groups} train env_mix "
                         f"groups without envs: num_envs must be >= the number of entries ({num_groups})")
    q, r = divmod(num_envs, num_groups)
    return [q + (1 if g < r else 0) for g in range(num_groups)]


def check_mix_entry(index: int, entry: Any) -> dict[str, Any]:
    """Entry ``index`` of ``train.env_mix`` as a plain dict (ValueError naming it if not a mapping or a fixed key)."""
    if not isinstance(entry, Mapping):
        raise ValueError(f"train env_mix[{index}] must be a mapping of GeoSK-v0 overrides "
                         f"(e.g. {{station_lon_deg: 60.0, spacecraft: eutelsat-115wb}}), got {entry!r}")
    fixed = sorted(k for k in entry if k in FIXED_KEYS)
    if fixed:
        raise ValueError(f"train env_mix[{index}] sets {fixed}: these are the same for every group (the agent "
                         f"plays its actions with env:'s action mode, frame and control interval); set them in env:")
    return dict(entry)


class MixVecEnv(VecEnv):
    """VecEnvs of the same observation and action spaces as one VecEnv (their envs concatenated, in order)."""

    def __init__(self, venvs: Sequence[VecEnv]):
        if not venvs:
            raise ValueError("MixVecEnv needs at least one VecEnv")
        self.venvs = list(venvs)
        obs_space, act_space = self.venvs[0].observation_space, self.venvs[0].action_space
        for g, v in enumerate(self.venvs[1:], 1):
            if v.observation_space != obs_space or v.action_space != act_space:
                raise ValueError(f"MixVecEnv group {g} has spaces {v.observation_space} / {v.action_space}, group 0 "
                                 f"{obs_space} / {act_space}: one network cannot act in both")
        self.sizes = [v.num_envs for v in self.venvs]
        self.offsets = np.concatenate([[0], np.cumsum(self.sizes)]).astype(int)  # env i of group g: offsets[g] + j
        self._actions: np.ndarray | None = None
        super().__init__(int(self.offsets[-1]), obs_space, act_space)  # calls get_attr("render_mode")

    # -- stepping ----------------------------------------------------------------------------------------------
    def reset(self):
        obs = np.concatenate([v.reset() for v in self.venvs], axis=0)
        self.reset_infos = [info for v in self.venvs for info in getattr(v, "reset_infos", [{}] * v.num_envs)]
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        actions = np.asarray(actions)
        if len(actions) != self.num_envs:
            raise ValueError(f"MixVecEnv of {self.num_envs} envs got {len(actions)} actions")
        for v, a, b in zip(self.venvs, self.offsets[:-1], self.offsets[1:]):
            v.step_async(actions[a:b])

    def step_wait(self):
        obs, rewards, dones, infos = [], [], [], []
        for v in self.venvs:
            o, r, d, i = v.step_wait()
            obs.append(o)
            rewards.append(r)
            dones.append(d)
            infos.extend(i)
        return np.concatenate(obs, axis=0), np.concatenate(rewards), np.concatenate(dones), infos

    def seed(self, seed: int | None = None) -> list[int | None]:
        """Group g gets ``seed + offsets[g]`` (env i of the mix: ``seed + i``); None lets every group continue."""
        out: list[int | None] = []
        for v, off in zip(self.venvs, self.offsets[:-1]):
            out.extend(v.seed(None if seed is None else int(seed) + int(off)))
        return out

    def set_options(self, options: list[dict] | dict | None = None) -> None:
        for v, a, b in zip(self.venvs, self.offsets[:-1], self.offsets[1:]):
            v.set_options(options[a:b] if isinstance(options, (list, tuple)) else options)

    def close(self) -> None:
        for v in self.venvs:
            v.close()

    def get_images(self) -> Sequence[np.ndarray | None]:
        return [img for v in self.venvs for img in v.get_images()]

    # -- per-env calls, routed to the group that owns the env ---------------------------------------------------
    def _locate(self, indices) -> list[tuple[int, int]]:
        if indices is None:
            idx: Iterable[int] = range(self.num_envs)
        elif isinstance(indices, (int, np.integer)):
            idx = [int(indices)]
        else:
            idx = indices
        out = []
        for i in idx:
            i = int(i)
            if not 0 <= i < self.num_envs:
                raise IndexError(f"env index {i} out of range for a MixVecEnv of {self.num_envs} envs")
            g = int(np.searchsorted(self.offsets, i, side="right")) - 1
            out.append((g, i - int(self.offsets[g])))
        return out

    def get_attr(self, attr_name: str, indices=None) -> list[Any]:
        return [self.venvs[g].get_attr(attr_name, [j])[0] for g, j in self._locate(indices)]

    def set_attr(self, attr_name: str, value: Any, indices=None) -> None:
        for g, j in self._locate(indices):
            self.venvs[g].set_attr(attr_name, value, [j])

    def env_method(self, method_name: str, *method_args, indices=None, **method_kwargs) -> list[Any]:
        return [self.venvs[g].env_method(method_name, *method_args, indices=[j], **method_kwargs)[0]
                for g, j in self._locate(indices)]

    def env_is_wrapped(self, wrapper_class, indices=None) -> list[bool]:
        return [self.venvs[g].env_is_wrapped(wrapper_class, [j])[0] for g, j in self._locate(indices)]
