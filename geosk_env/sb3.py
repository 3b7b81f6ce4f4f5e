"""stable-baselines3 adapter: train directly on the batched GeoSK-v0 (one compiled call per step for all envs).

>>> from stable_baselines3 import PPO
>>> from geosk_env.sb3 import GeoSKSB3VecEnv
>>> venv = GeoSKSB3VecEnv(num_envs=16, seed=0, episode_days=10)
>>> PPO("MlpPolicy", venv).learn(10_000)

SB3's ``VecEnv`` contract: ``step_wait`` returns ``dones`` and resets finished envs at once, with the last
observation in ``infos[i]["terminal_observation"]`` and ``infos[i]["TimeLimit.truncated"]`` on truncation.
SB3's own ``SubprocVecEnv``/``DummyVecEnv`` over single ``GeoSKEnv`` instances work too.
"""
from __future__ import annotations

from typing import Any, Iterable, Sequence

import numpy as np
from gymnasium.vector import AutoresetMode
try:
    from stable_baselines3.common.vec_env.base_vec_env import VecEnv
except ModuleNotFoundError as exc:  # the rl extra (agents.extras)
    raise ImportError(f"geosk_env.sb3 needs stable-baselines3 ({exc.name} not installed): pip install 'geosk[rl]' "
                      "(from a checkout: pip install -e '.[rl]')") from None

from .vector import GeoSKVectorEnv

_PER_ENV_INFO_KEYS = ("lon_err_deg", "lat_err_deg", "radial_err_m", "dv_mps", "dv_total_mps", "propellant_used_kg",
                      "thrust_on_time_s", "outside_window", "elapsed_s")


class GeoSKSB3VecEnv(VecEnv):
    """A :class:`GeoSKVectorEnv` (same-step autoreset) behind SB3's ``VecEnv`` interface."""

    def __init__(self, num_envs: int = 8, seed: int | None = None, **env_kwargs: Any):
        self.venv = GeoSKVectorEnv(num_envs=num_envs, autoreset_mode=AutoresetMode.SAME_STEP, **env_kwargs)
        super().__init__(num_envs, self.venv.single_observation_space, self.venv.single_action_space)
        self._seed = seed
        self._actions: np.ndarray | None = None

    # -- VecEnv API ------------------------------------------------------------------------------------------
    def reset(self) -> np.ndarray:
        obs, _ = self.venv.reset(seed=self._seed)
        self._seed = None  # later resets continue the random streams
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions, dtype=float).reshape(self.num_envs, 3)

    def step_wait(self):
        if self._actions is None:
            raise RuntimeError("step_wait() called before step_async()")
        obs, rew, term, trunc, info = self.venv.step(self._actions)
        self._actions = None
        dones = term | trunc
        infos: list[dict[str, Any]] = []
        src = info.get("final_info", info)
        for i in range(self.num_envs):
            d = {k: (src[k][i] if dones[i] else info[k][i]) for k in _PER_ENV_INFO_KEYS if k in info}
            if dones[i]:
                d["terminal_observation"] = info["final_obs"][i]
                d["TimeLimit.truncated"] = bool(trunc[i] and not term[i])
            infos.append(d)
        return obs, rew.astype(np.float32), dones, infos

    def close(self) -> None:
        self.venv.close()

    def seed(self, seed: int | None = None) -> Sequence[None | int]:
        self._seed = seed
        return [None if seed is None else seed + i for i in range(self.num_envs)]

    def get_attr(self, attr_name: str, indices=None) -> list[Any]:
        return [getattr(self.venv, attr_name) for _ in self._indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices=None) -> None:
        setattr(self.venv, attr_name, value)

    def env_method(self, method_name: str, *method_args, indices=None, **method_kwargs) -> list[Any]:
        return [getattr(self.venv, method_name)(*method_args, **method_kwargs) for _ in self._indices(indices)]

    def env_is_wrapped(self, wrapper_class, indices=None) -> list[bool]:
        return [False for _ in self._indices(indices)]

    def _indices(self, indices) -> Iterable[int]:
        if indices is None:
            return range(self.num_envs)
        if isinstance(indices, int):
            return [indices]
        return indices
