"""The training config of a PPO or SAC run on GeoSK-v0: schema, validation, YAML loading, ``--set`` overrides.

A run is one YAML config with four sections, validated once here into dataclasses with the idiom of
:mod:`agents.config` (an unknown key fails with a message naming it and listing the valid ones):

* ``env``   — GeoSK-v0 keyword arguments (validated by building :class:`GeoSKConfig`; ``config:`` may name a scenario
  YAML to start from);
* ``obs``   — the observation pipeline shared by training and evaluation (:class:`agents.rl.obs.ObsConfig`);
* ``act``   — the action transform shared by training and evaluation (:class:`agents.rl.act.ActConfig`: a thrust
  dead zone, actions in a fixed acceleration unit); optional (default: the env's action unchanged);
* ``algo``  — ``name`` (ppo | sac) and any keyword of SB3's ``PPO`` / ``SAC`` constructor (:data:`PPOConfig`,
  :data:`SACConfig`: dataclasses generated from SB3's signature with this project's defaults, :data:`ALGO_DEFAULTS`),
  including ``policy_kwargs`` (:class:`PolicyKwargs`);
* ``train`` — budget, vectorization, normalization, evaluation, checkpoints, seeds (:class:`TrainSettings`), and
  ``env_mix``: training envs split into groups that fly other stations or spacecraft (:mod:`agents.rl.mix`).

``docs/training.md`` documents every key, the run folder and the resume rules.

The other parts of a run: :mod:`agents.rl.runs` (the run folder), :mod:`agents.rl.callbacks`,
:mod:`agents.rl.train` (env factory and loop), :mod:`agents.rl.cli` (``train.py``, ``geosk-train``).
"""
from __future__ import annotations

import inspect
from dataclasses import asdict, dataclass, field, fields, make_dataclass
from pathlib import Path
from typing import Any, Iterable, Mapping, Sequence

import numpy as np
import torch
import yaml
from stable_baselines3 import PPO, SAC

from geosk_env.config import GeoSKConfig, config_from_yaml, dataclass_from_mapping, load_config
from geosk_env.resources import packaged_config, resolve_config_path

from ..config import check_bool, check_float, check_int

from .act import ActConfig
from .mix import check_mix_entry, group_sizes
from .obs import ObsConfig, ObsPipeline

DEFAULT_CONFIG = packaged_config("ppo.yaml")
SECTIONS = ("env", "obs", "act", "algo", "train")
ACTIVATIONS = ("tanh", "relu", "elu", "leaky_relu")


def _set(obj: Any, name: str, value: Any) -> None:
    object.__setattr__(obj, name, value)


# ----------------------------------------------------------------------------------------------------------------
# config dataclasses
# ----------------------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class PolicyKwargs:
    """``algo.policy_kwargs``: the actor/critic networks (SB3 ``policy_kwargs``)."""

    net_arch: Any = (64, 64)        # hidden widths, shared shape for actor and critic; or {pi: [...], vf|qf: [...]}
    activation_fn: str = "tanh"     # tanh | relu | elu | leaky_relu
    log_std_init: float | None = -1.0  # initial log σ of the Gaussian policy (PPO; SAC only with use_sde); None: SB3's

    def __post_init__(self):
        arch = self.net_arch
        if isinstance(arch, Mapping):
            if not arch or not set(arch) <= {"pi", "vf", "qf"}:
                raise ValueError(f"policy_kwargs net_arch mapping takes keys pi, vf (PPO), qf (SAC), got {dict(arch)}")
            arch = {k: tuple(check_int(f"policy_kwargs net_arch.{k} width", w, 1) for w in v) for k, v in arch.items()}
        elif isinstance(arch, (list, tuple)):
            arch = tuple(check_int("policy_kwargs net_arch width", w, 1) for w in arch)
        else:
            raise ValueError(f"policy_kwargs net_arch must be a list of layer widths or a mapping, got {arch!r}")
        _set(self, "net_arch", arch)
        if self.activation_fn not in ACTIVATIONS:
            raise ValueError(f"unknown policy_kwargs activation_fn {self.activation_fn!r}; valid: {list(ACTIVATIONS)}")
        if self.log_std_init is not None:
            _set(self, "log_std_init", check_float("policy_kwargs log_std_init", self.log_std_init))

    def to_sb3(self) -> dict[str, Any]:
        nn = torch.nn
        act = {"tanh": nn.Tanh, "relu": nn.ReLU, "elu": nn.ELU, "leaky_relu": nn.LeakyReLU}[self.activation_fn]
        arch = ({k: list(v) for k, v in self.net_arch.items()} if isinstance(self.net_arch, Mapping)
                else list(self.net_arch))
        out: dict[str, Any] = {"net_arch": arch, "activation_fn": act}
        if self.log_std_init is not None:
            out["log_std_init"] = self.log_std_init
        return out

    def to_dict(self) -> dict[str, Any]:
        arch = ({k: list(v) for k, v in self.net_arch.items()} if isinstance(self.net_arch, Mapping)
                else list(self.net_arch))
        return {"net_arch": arch, "activation_fn": self.activation_fn, "log_std_init": self.log_std_init}


# ``algo:`` — any keyword argument of SB3's PPO / SAC constructor (read from its signature, so the schema follows the
# installed SB3), except those the training loop sets itself; the values below are where this project departs from
# SB3's defaults (docs/training.md, docs/rl.md say why). An unknown key fails naming it, with the valid list.
SET_BY_TRAINING = ("self", "env", "seed", "device", "verbose", "tensorboard_log", "_init_setup_model")
ALGO_DEFAULTS: dict[str, dict[str, Any]] = {
    "ppo": {"learning_rate": 1.0e-4, "n_steps": 128, "batch_size": 1024, "gamma": 0.999},
    "sac": {"buffer_size": 300_000, "learning_starts": 10_000, "gamma": 0.995, "gradient_steps": 2},
}
POLICY_KWARGS_DEFAULTS: dict[str, dict[str, Any]] = {
    "ppo": {},
    "sac": {"net_arch": (128, 128), "activation_fn": "relu", "log_std_init": None},
}


def _positive_int(name: str, v: Any) -> int:
    return check_int(name, v, 1)


def _gradient_steps(name: str, v: Any) -> int:
    v = check_int(name, v, -1)
    if v == 0:
        raise ValueError(f"{name} must be >= 1 or -1 (as many as env steps collected), got 0")
    return v


def _sac_ent_coef(name: str, v: Any) -> Any:
    if isinstance(v, str) and (v == "auto" or v.startswith("auto_")):  # SAC's learned coefficient
        return v
    return check_float(f"{name} (or 'auto', 'auto_<init>')", v, 0.0)


class LinearSchedule:
    """``learning_rate: lin_<x>`` (the rl-baselines3-zoo spelling): x at the start, falling linearly to 0 at the
    end of the run. SB3 calls it with the remaining progress (1 → 0). A class, not a lambda: SB3 pickles it into
    the saved model."""

    def __init__(self, initial: float):
        self.initial = float(initial)

    def __call__(self, progress_remaining: float) -> float:
        return self.initial * progress_remaining

    def __repr__(self) -> str:
        return f"LinearSchedule({self.initial!r})"


def _learning_rate(name: str, v: Any) -> Any:
    if isinstance(v, str) and v.startswith("lin_"):
        try:
            x = check_float(name, v[4:], 0.0, lo_open=True)
        except ValueError:
            raise ValueError(f"{name} 'lin_<initial>' needs a positive finite initial rate, got {v!r}") from None
        return f"lin_{x!r}"
    return check_float(f"{name} (a number or 'lin_<initial>')", v, 0.0, lo_open=True)


# value checks of the keys whose ranges SB3 does not check before training starts (name → check(label, value))
ALGO_CHECKS: dict[str, Any] = {
    "learning_rate": _learning_rate,
    "n_steps": _positive_int, "batch_size": _positive_int, "n_epochs": _positive_int, "buffer_size": _positive_int,
    "train_freq": _positive_int, "target_update_interval": _positive_int,
    "learning_starts": lambda n, v: check_int(n, v, 0),
    "gradient_steps": _gradient_steps,
    "gamma": lambda n, v: check_float(n, v, 0.0, 1.0), "gae_lambda": lambda n, v: check_float(n, v, 0.0, 1.0),
    "tau": lambda n, v: check_float(n, v, 0.0, 1.0, lo_open=True),
    "clip_range": lambda n, v: check_float(n, v, 0.0, lo_open=True),
    "clip_range_vf": lambda n, v: None if v is None else check_float(n, v, 0.0, lo_open=True),
    "target_kl": lambda n, v: None if v is None else check_float(n, v, 0.0, lo_open=True),
    "ent_coef": lambda n, v: check_float(n, v, 0.0),
    "vf_coef": lambda n, v: check_float(n, v, 0.0), "max_grad_norm": lambda n, v: check_float(n, v, 0.0),
    "target_entropy": lambda n, v: v if v == "auto" else check_float(f"{n} (or 'auto')", v),
    "sde_sample_freq": lambda n, v: check_int(n, v, -1),
    "stats_window_size": _positive_int,
}
CHECKS_BY_ALGO: dict[str, dict[str, Any]] = {"ppo": ALGO_CHECKS, "sac": {**ALGO_CHECKS, "ent_coef": _sac_ent_coef}}


class AlgoConfigBase:
    """Validation and SB3 arguments of the generated :data:`PPOConfig` / :data:`SACConfig` dataclasses."""

    SB3_DEFAULTS: dict[str, Any] = {}

    def __post_init__(self):
        name = type(self).ALGO
        if self.name != name:
            raise ValueError(f"{type(self).__name__} holds algo name {name!r}, got {self.name!r}")
        _check_policy(self)
        checks = CHECKS_BY_ALGO[name]
        for f in fields(self):
            if f.name in ("name", "policy", "policy_kwargs"):
                continue
            v, label = getattr(self, f.name), f"algo {f.name}"
            if f.name in checks:
                v = checks[f.name](label, v)
            else:  # any other SB3 keyword: the type of SB3's default (YAML may give "1e-4" as a string)
                d = self.SB3_DEFAULTS.get(f.name)
                if isinstance(d, bool):
                    v = check_bool(label, v)
                elif isinstance(d, int) and not isinstance(v, (tuple, list)):
                    v = check_int(label, v)
                elif isinstance(d, float):
                    v = check_float(label, v)
            _set(self, f.name, v)

    def sb3_kwargs(self) -> dict[str, Any]:
        """The keyword arguments of SB3's constructor (``policy`` included)."""
        d = {f.name: getattr(self, f.name) for f in fields(self) if f.name not in ("name", "policy_kwargs")}
        lr = d.get("learning_rate")
        if isinstance(lr, str):  # "lin_<x>", checked in __post_init__
            d["learning_rate"] = LinearSchedule(float(lr[4:]))
        d["policy_kwargs"] = self.policy_kwargs.to_sb3()
        return d


def _algo_config_class(name: str, algo_cls: type, doc: str) -> type:
    """A frozen dataclass of ``algo_cls``'s keyword arguments (its signature), with this project's defaults."""
    sig = {p.name: p.default for p in inspect.signature(algo_cls.__init__).parameters.values()
           if p.name not in SET_BY_TRAINING and p.name not in ("policy", "policy_kwargs")}
    defaults = {**sig, **ALGO_DEFAULTS[name]}
    pk = POLICY_KWARGS_DEFAULTS[name]
    specs: list[tuple[str, Any, Any]] = [("name", str, field(default=name)),
                                         ("policy", str, field(default="MlpPolicy"))]
    specs += [(k, Any, field(default=v)) for k, v in defaults.items()]
    specs.append(("policy_kwargs", PolicyKwargs, field(default_factory=lambda: PolicyKwargs(**pk))))
    cls = make_dataclass(f"{name.upper()}Config", specs, bases=(AlgoConfigBase,), frozen=True,
                         namespace={"ALGO": name, "SB3_DEFAULTS": sig, "__doc__": doc, "__module__": __name__})
    return cls


PPOConfig = _algo_config_class("ppo", PPO, "``algo:`` for PPO: every SB3 ``PPO`` keyword (``n_steps`` is per env, "
                                           "so a rollout is n_steps × num_envs).")
SACConfig = _algo_config_class("sac", SAC, "``algo:`` for SAC: every SB3 ``SAC`` keyword (``train_freq`` and "
                                           "``gradient_steps`` count vectorized steps).")
ALGO_CONFIGS: dict[str, type] = {"ppo": PPOConfig, "sac": SACConfig}


def _check_policy(cfg: Any) -> None:
    if cfg.policy != "MlpPolicy":
        raise ValueError(f"algo policy must be 'MlpPolicy' (the observation is a vector), got {cfg.policy!r}")
    if isinstance(cfg.policy_kwargs, Mapping):
        defaults = type(cfg)().policy_kwargs.to_dict()  # this algo's defaults under the given keys
        _set(cfg, "policy_kwargs",
             dataclass_from_mapping(PolicyKwargs, {**defaults, **cfg.policy_kwargs}, "algo policy_kwargs"))
    elif not isinstance(cfg.policy_kwargs, PolicyKwargs):
        raise ValueError(f"algo policy_kwargs must be a mapping, got {cfg.policy_kwargs!r}")


@dataclass(frozen=True)
class TrainSettings:
    """``train:`` the budget, vectorization, normalization, held-out evaluation, checkpoints and seeds."""

    total_timesteps: int = 8_000_000   # env steps (summed over the vectorized envs)
    num_envs: int = 64                 # satellites in the batched env (one compiled call steps them all)
    env_mix: Any = None                # None: every env runs env:. A list of GeoSK-v0 override mappings: the envs
    #                                    are split into one group per entry, group g runs env: + entry g (agents/rl/mix.py)
    seed: int = 0                      # model seed; the training envs are seeded seed, seed + 1, ...
    device: str = "cpu"                # torch device ("cpu" is right for these small MLPs)
    torch_threads: int = 1             # torch.set_num_threads (0: torch's default); 1, because torch's idle OpenMP
    #                                    threads spin against the env kernel's (2 threads: 8x slower on 2 cores)
    normalize_obs: bool = True         # VecNormalize observation statistics (saved as vecnormalize.pkl)
    normalize_reward: bool = True      # VecNormalize return scaling (training only)
    clip_obs: float = 10.0
    clip_reward: float = 10.0
    eval_freq: int = 100_000           # env steps between evaluations (0: none)
    eval_episodes: int = 8             # held-out episodes per evaluation (run in parallel, one per env)
    eval_seed: int = 1_000_000         # seed of the evaluation envs: GPS noise and injection errors not trained on
    eval_env: Mapping[str, Any] = field(default_factory=lambda: {"epoch": "2025-04-01T00:00:00Z",
                                                                 "epoch_range_days": 180.0})
    checkpoint_freq: int = 250_000     # env steps between checkpoints (model, VecNormalize, SAC replay buffer)
    keep_replay_buffers: int = 1       # replay-buffer checkpoints kept (each is large); older ones are deleted
    log_interval: int = 1              # SB3 log_interval: PPO iterations / SAC episodes between log lines
    progress_bar: bool = True
    smooth_arcs: float = 0.0           # λ > 0: a temporal-smoothness loss on the actor's mean arc commands (w, and ε
    #                                    with act.s_phase) after each PPO update (CAPS; callbacks.ActionSmoothness)
    smooth_s: float = 0.0              # λ_S > 0: the same loss on the S (along-track throttle) output (PPO, w_phase)
    smooth_after_days: float = 0.0     # the smoothness loss leaves out each episode's first days (its start transient)

    def __post_init__(self):
        for k, lo in (("total_timesteps", 1), ("num_envs", 1), ("seed", 0), ("torch_threads", 0), ("eval_freq", 0),
                      ("eval_episodes", 1), ("eval_seed", 0), ("checkpoint_freq", 1), ("keep_replay_buffers", 1),
                      ("log_interval", 1)):
            _set(self, k, check_int(f"train {k}", getattr(self, k), lo))
        if self.device not in ("cpu", "auto", "cuda") and not str(self.device).startswith("cuda:"):
            raise ValueError(f"train device must be cpu, auto or cuda[:n], got {self.device!r}")
        for k in ("normalize_obs", "normalize_reward", "progress_bar"):
            check_bool(f"train {k}", getattr(self, k))
        for k in ("clip_obs", "clip_reward"):
            _set(self, k, check_float(f"train {k}", getattr(self, k), 0.0, lo_open=True))
        for k in ("smooth_arcs", "smooth_s"):
            _set(self, k, check_float(f"train {k}", getattr(self, k), 0.0, 1e6))
        _set(self, "smooth_after_days", check_float("train smooth_after_days", self.smooth_after_days, 0.0, 1e4))
        if not isinstance(self.eval_env, Mapping):
            raise ValueError(f"train eval_env must be a mapping of GeoSK-v0 overrides, got {self.eval_env!r}")
        _set(self, "eval_env", dict(self.eval_env))
        if self.env_mix is not None:
            mix = self.env_mix
            if isinstance(mix, (str, bytes, Mapping)) or not isinstance(mix, (list, tuple)) or not mix:
                raise ValueError(f"train env_mix must be null or a non-empty list of GeoSK-v0 override mappings "
                                 f"(e.g. [{{station_lon_deg: 143.0}}, {{station_lon_deg: 60.0}}]), got {mix!r}")
            _set(self, "env_mix", tuple(check_mix_entry(i, e) for i, e in enumerate(mix)))
            group_sizes(self.num_envs, len(self.env_mix))  # every group needs at least one env


@dataclass(frozen=True)
class RunConfig:
    """A whole training run: the sections, each validated (``act`` last: older runs have none)."""

    env: GeoSKConfig
    obs: ObsConfig
    algo: PPOConfig | SACConfig
    train: TrainSettings
    act: ActConfig = field(default_factory=ActConfig)

    def __post_init__(self):
        if not isinstance(self.act, ActConfig):
            raise ValueError(f"RunConfig act must be an ActConfig, got {self.act!r}")
        self.eval_env_config()  # the held-out overrides must be valid GeoSK-v0 keys
        for k in ("smooth_arcs", "smooth_s"):
            lam = getattr(self.train, k)
            if lam > 0.0 and self.act.w_phase == 0.0:
                # the loss smooths the arc commands (w: the R, W outputs under w_phase; ε under s_phase) and the S
                # throttle over consecutive steps (PPO: the rollout's; SAC: the replay pairs, agents/rl/smooth_sac.py);
                # on plain throttles it would flatten the once-per-orbit modulation the N-S job needs
                raise ValueError(f"train {k} {lam:g} smooths the arc commands: it needs act.w_phase > 0 "
                                 f"(got {self.act.w_phase:g})")
        d = self.train.smooth_after_days
        if self.algo.name == "sac" and d > 0.0 and (self.train.smooth_arcs > 0.0 or self.train.smooth_s > 0.0):
            # a replay buffer has no episode index: SAC reads the age from the episode_age input
            if self.obs.age_days < d or "episode_age" in self.obs.mask:
                raise ValueError(f"train smooth_after_days {d:g} with SAC reads the episode_age input: it needs "
                                 f"obs.age_days >= {d:g} (got {self.obs.age_days:g}) and episode_age not in obs.mask")
        if self.train.smooth_after_days > 0.0 and self.train.smooth_arcs == 0.0 and self.train.smooth_s == 0.0:
            raise ValueError(f"train smooth_after_days {self.train.smooth_after_days:g} shapes the smoothness loss: set "
                             "train.smooth_arcs or train.smooth_s too (or smooth_after_days 0)")
        ObsPipeline(self.env, self.obs, self.act)  # the filter must suit the env (e.g. its action frame)
        for g, env in enumerate(self.mix_env_configs() or ()):
            try:
                ObsPipeline(env, self.obs, self.act)  # each group's pipeline is built for its own scenario
            except ValueError as exc:
                raise ValueError(f"train env_mix[{g}]: {exc}") from None

    def mix_env_configs(self) -> list[GeoSKConfig] | None:
        """The env config of each ``train.env_mix`` group (``env:`` + the entry's overrides); None without a mix."""
        if self.train.env_mix is None:
            return None
        out = []
        for g, entry in enumerate(self.train.env_mix):
            try:
                out.append(self.env.with_overrides(**entry))
            except (ValueError, TypeError) as exc:
                raise ValueError(f"train env_mix[{g}]: {exc}") from None
        return out

    def mix_groups(self) -> list[tuple[GeoSKConfig, int, int]]:
        """(env config, number of envs, seed offset) of each group: one group of ``env:`` without a mix."""
        configs = self.mix_env_configs() or [self.env]
        sizes = group_sizes(self.train.num_envs, len(configs))
        offsets = np.concatenate([[0], np.cumsum(sizes)[:-1]]).astype(int)
        return [(c, n, int(o)) for c, n, o in zip(configs, sizes, offsets)]

    def eval_env_config(self) -> GeoSKConfig:
        try:
            return self.env.with_overrides(**self.train.eval_env)
        except (ValueError, TypeError) as exc:
            raise ValueError(f"train eval_env: {exc}") from None

    def to_dict(self) -> dict[str, Any]:
        """Every key with its value (what ``config.yaml`` of a run holds)."""
        algo = {f.name: getattr(self.algo, f.name) for f in fields(self.algo) if f.name != "policy_kwargs"}
        algo["policy_kwargs"] = self.algo.policy_kwargs.to_dict()
        return _plain({"env": self.env.to_dict(), "obs": self.obs.to_dict(), "act": self.act.to_dict(),
                       "algo": algo, "train": asdict(self.train)})

    @classmethod
    def from_dict(cls, raw: Mapping[str, Any]) -> "RunConfig":
        if not isinstance(raw, Mapping):
            raise ValueError(f"a training config must be a mapping of sections {list(SECTIONS)}, got {raw!r}")
        unknown = sorted(set(raw) - set(SECTIONS))
        if unknown:
            raise ValueError(f"unknown config section(s) {unknown}; valid sections: {list(SECTIONS)}")
        sec = {k: (raw.get(k) if raw.get(k) is not None else {}) for k in SECTIONS}
        for k, v in sec.items():
            if not isinstance(v, Mapping):
                raise ValueError(f"config section {k!r} must be a mapping, got {v!r}")
        env = _env_config(sec["env"])
        try:
            obs = ObsConfig.from_dict(sec["obs"])
        except (ValueError, TypeError) as exc:
            raise ValueError(f"obs: {exc}") from None
        try:
            act = ActConfig.from_dict(sec["act"])
        except (ValueError, TypeError) as exc:
            raise ValueError(f"act: {exc}") from None
        algo_raw = dict(sec["algo"])
        name = algo_raw.get("name", "ppo")
        if name not in ALGO_CONFIGS:
            raise ValueError(f"unknown algo name {name!r}; valid: {sorted(ALGO_CONFIGS)}")
        algo_raw["name"] = name
        algo = dataclass_from_mapping(ALGO_CONFIGS[name], algo_raw, f"algo ({name})")
        train = dataclass_from_mapping(TrainSettings, sec["train"], "train")
        return cls(env, obs, algo, train, act)


def _env_config(data: Mapping[str, Any]) -> GeoSKConfig:
    """GeoSK-v0 keyword arguments → GeoSKConfig (``config:`` names a scenario YAML or a benchmark scenario to start
    from)."""
    d = dict(data)
    try:
        cfg = d.pop("config", None)
        if isinstance(cfg, str):
            cfg = resolve_config_path(cfg)  # a benchmark scenario by name, or a shipped config file
        base = load_config(GeoSKConfig, cfg)
        return base.with_overrides(**d) if d else base
    except (ValueError, TypeError) as exc:
        raise ValueError(f"env: {exc}") from None


def _plain(x: Any) -> Any:
    """Tuples → lists, recursively (YAML safe_dump and JSON take plain types)."""
    if isinstance(x, Mapping):
        return {str(k): _plain(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_plain(v) for v in x]
    if isinstance(x, np.generic):
        return x.item()
    return x


# ----------------------------------------------------------------------------------------------------------------
# loading: file ← smoke ← --set
# ----------------------------------------------------------------------------------------------------------------
SMOKE: dict[str, Any] = {
    "env": {"episode_days": 1.0},
    "train": {"total_timesteps": 2048, "num_envs": 4, "eval_freq": 1024, "eval_episodes": 2,
              "checkpoint_freq": 1024},
}
SMOKE_ALGO: dict[str, dict[str, Any]] = {
    "ppo": {"n_steps": 64, "batch_size": 128, "n_epochs": 2, "policy_kwargs": {"net_arch": [32, 32]}},
    "sac": {"buffer_size": 10_000, "learning_starts": 256, "batch_size": 64, "gradient_steps": 1,
            "policy_kwargs": {"net_arch": [32, 32]}},
}


def parse_set(items: Iterable[str]) -> dict[str, Any]:
    """``["algo.learning_rate=1e-4", "env.window.lon_halfwidth_deg=0.05"]`` → nested mapping (YAML scalar values)."""
    out: dict[str, Any] = {}
    for item in items:
        key, sep, text = item.partition("=")
        parts = key.strip().split(".")
        if not sep or not all(parts):
            raise ValueError(f"--set takes KEY=VALUE with a dotted key (e.g. algo.learning_rate=1e-4), got {item!r}")
        try:
            value = yaml.safe_load(text) if text.strip() else None
        except yaml.YAMLError:
            value = text
        node = out
        for p in parts[:-1]:
            nxt = node.setdefault(p, {})
            if not isinstance(nxt, dict):
                raise ValueError(f"--set {item!r}: {p!r} was given a value above and cannot also hold keys")
            node = nxt
        node[parts[-1]] = value
    return out


def deep_merge(base: Mapping[str, Any], over: Mapping[str, Any]) -> dict[str, Any]:
    """``over`` on ``base``; nested mappings merge key by key, anything else replaces."""
    out = dict(base)
    for k, v in over.items():
        if isinstance(v, Mapping) and isinstance(out.get(k), Mapping):
            out[k] = deep_merge(out[k], v)
        else:
            out[k] = v
    return out


class _Sections:
    """What :func:`geosk_env.config.config_from_yaml` builds of a training config file: the raw mapping of sections
    (validated by :meth:`RunConfig.from_dict` after the smoke and ``--set`` merges)."""

    @staticmethod
    def from_dict(data: Mapping[str, Any]) -> dict[str, Any]:
        return dict(data)


def read_yaml_mapping(path: str | Path, what: str = "training config") -> dict[str, Any]:
    """The mapping of a YAML file (FileNotFoundError naming it if missing; ValueError if it is not a mapping)."""
    return config_from_yaml(_Sections, path, what)


def load_run_config(path: str | Path | None = None, sets: Sequence[str] = (), smoke: bool = False) -> RunConfig:
    """The validated config of a run: ``path`` (default configs/ppo.yaml; a bare name such as ``sac.yaml`` that is not
    a file here names a shipped config), then smoke sizes, then ``--set`` items."""
    where = str(resolve_config_path(path) if path is not None else DEFAULT_CONFIG)
    raw = read_yaml_mapping(where)
    over = parse_set(sets)
    if smoke:
        name = (over.get("algo") or {}).get("name") or (raw.get("algo") or {}).get("name") or "ppo"
        smoke_over = deep_merge(SMOKE, {"algo": SMOKE_ALGO.get(name, {})})
        raw = deep_merge(raw, smoke_over)
    raw = deep_merge(raw, over)
    try:
        return RunConfig.from_dict(raw)
    except (ValueError, TypeError) as exc:
        raise ValueError(f"{where}{' + --set' if sets else ''}: {exc}") from None
