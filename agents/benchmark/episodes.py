"""One evaluation episode of a policy in GeoSK-v0: the scenario, the per-step trace, the episode loop.

The scenario is one :class:`GeoSKConfig` (default: the Ikenaga et al. (2017) case, 143°E from 2024-03-21 12:00 UTC, full
force model, GPS noise) with ``episode_days`` = the evaluation length, ``epoch_range_days = 0`` and
``terminate_on_exit = False`` (a violation is counted, the run goes on). The env seed is the noise seed: with the
same seed every policy gets the same injection error and the same GPS noise sequence (the env draws both from its
``np_random`` in the same order whatever the actions).

Per-step trace (:class:`EpisodeTrace`, sampled at the end of every control step and at t = 0): time, true
longitude/latitude error, radial error, RSW deviation, cumulative ΔV, mass, thrust on-time, window flag. Its
metrics: :mod:`agents.benchmark.metrics`; many policies and seeds in parallel: :mod:`agents.benchmark.runner`.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np

from geosk_env.dynamics.constants import SECONDS_PER_DAY
from geosk_env.config import GeoSKConfig
from geosk_env.env import GeoSKEnv

from ..policies.base import Policy

DAY_S = SECONDS_PER_DAY  # s


@dataclass
class EpisodeTrace:
    """One evaluation episode, sampled at t = 0 and at the end of each control step (arrays of length K + 1)."""

    policy: str
    seed: int
    days: float
    control_interval_s: float
    t_s: np.ndarray
    lon_err_deg: np.ndarray
    lat_err_deg: np.ndarray
    radial_err_m: np.ndarray
    rsw_dev_m: np.ndarray          # (K+1, 3)
    dv_total_mps: np.ndarray
    mass_kg: np.ndarray
    thrust_on_time_s: np.ndarray   # on-time of the step ending at the sample (0 at t = 0)
    outside_window: np.ndarray     # bool
    wall_s: float = 0.0
    extra: dict[str, Any] = field(default_factory=dict)

    def save(self, path: str | Path) -> None:
        np.savez_compressed(path, **{k: v for k, v in self.__dict__.items() if isinstance(v, np.ndarray)},
                            meta=np.array([self.policy, str(self.seed), repr(self.days),
                                           repr(self.control_interval_s), repr(self.wall_s)]))

    @classmethod
    def load(cls, path: str | Path) -> "EpisodeTrace":
        with np.load(path) as z:
            meta = z["meta"]
            arrays = {k: z[k] for k in z.files if k != "meta"}
        return cls(policy=str(meta[0]), seed=int(meta[1]), days=float(meta[2]), control_interval_s=float(meta[3]),
                   wall_s=float(meta[4]), **arrays)


def evaluation_config(base: GeoSKConfig | None = None, days: float = 365.0, **overrides: Any) -> GeoSKConfig:
    """The evaluation scenario: ``base`` (default GeoSK-v0) for ``days``, fixed epoch, no termination on exit."""
    base = GeoSKConfig() if base is None else base
    return base.with_overrides(episode_days=float(days), epoch_range_days=0.0, terminate_on_exit=False, **overrides)


def run_episode(policy: Policy, env_config: GeoSKConfig, seed: int, name: str = "policy",
                progress: Callable[[float], None] | None = None) -> EpisodeTrace:
    """Run ``policy`` for one episode of ``env_config`` from env seed ``seed``; ``progress(day)`` now and then."""
    env = GeoSKEnv(env_config)
    n = env_config.steps_per_episode
    cols = {k: np.zeros(n + 1) for k in ("t_s", "lon", "lat", "rad", "dv", "mass", "on")}
    rsw = np.zeros((n + 1, 3))
    out = np.zeros(n + 1, dtype=bool)

    def record(k: int, info: dict[str, Any]) -> None:
        cols["t_s"][k] = info["elapsed_s"]
        cols["lon"][k] = info["lon_err_deg"]
        cols["lat"][k] = info["lat_err_deg"]
        cols["rad"][k] = info["radial_err_m"]
        cols["dv"][k] = info.get("dv_total_mps", 0.0)
        cols["mass"][k] = info["mass_kg"]
        cols["on"][k] = info.get("thrust_on_time_s", 0.0)
        rsw[k] = info["rsw_deviation_m"]
        out[k] = bool(info.get("outside_window", False))

    t0 = time.perf_counter()
    obs, info = env.reset(seed=int(seed))
    if callable(getattr(policy, "reset", None)):  # optional for a user's policy (agents.benchmark.policyref)
        policy.reset()
    record(0, info)
    out[0] = _outside(env_config, info)
    k, start = 0, True
    report_every = max(1, int(round(30 * DAY_S / env_config.control_interval_s)))
    t_policy = t_env = 0.0
    truth = bool(getattr(policy, "uses_true_state", False))  # a bound (agents/policies/oracle.py): reads info
    while True:
        ta = time.perf_counter()
        if truth:
            policy.observe_truth(info)
        try:
            action, _ = policy.predict(obs, episode_start=start, deterministic=True)
        except Exception as exc:  # a user's policy: name it and the step, not a bare traceback from the worker
            raise ValueError(f"policy {name!r} failed in predict() at step {k} (day "
                             f"{k * env_config.control_interval_s / DAY_S:.2f}): {type(exc).__name__}: {exc}") from exc
        tb = time.perf_counter()
        start = False
        obs, _, terminated, truncated, info = env.step(action)
        t_policy += tb - ta
        t_env += time.perf_counter() - tb
        k += 1
        record(k, info)
        if progress is not None and k % report_every == 0:
            progress(k * env_config.control_interval_s / DAY_S)
        if terminated or truncated:
            break
    env.close()
    sl = slice(0, k + 1)
    trace = EpisodeTrace(name, int(seed), float(env_config.episode_days), float(env_config.control_interval_s),
                         cols["t_s"][sl], cols["lon"][sl], cols["lat"][sl], cols["rad"][sl], rsw[sl], cols["dv"][sl],
                         cols["mass"][sl], cols["on"][sl], out[sl], wall_s=time.perf_counter() - t0)
    trace.extra["policy_s"], trace.extra["env_s"] = t_policy, t_env
    if hasattr(policy, "burns"):
        trace.extra["planned_burns"] = len(policy.burns())
    return trace


def _outside(cfg: GeoSKConfig, info: dict[str, Any]) -> bool:
    w = cfg.window
    o = abs(info["lon_err_deg"]) > w.lon_halfwidth_deg or abs(info["lat_err_deg"]) > w.lat_halfwidth_deg
    if w.radial_halfwidth_m is not None:
        o = o or abs(info["radial_err_m"]) > w.radial_halfwidth_m
    return bool(o)
