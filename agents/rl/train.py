"""Training (or resuming) a PPO or SAC run on GeoSK-v0: the vectorized envs and the loop behind ``train.py``."""
from __future__ import annotations

import math
import pickle
import time
import warnings
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import torch
from gymnasium import spaces
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.logger import CSVOutputFormat, Logger, TensorBoardOutputFormat
from stable_baselines3.common.utils import set_random_seed
from stable_baselines3.common.vec_env import DummyVecEnv, VecMonitor, VecNormalize

from geosk_env.config import GeoSKConfig
from geosk_env.sb3 import GeoSKSB3VecEnv

from .callbacks import ActionSmoothness, GeoSKEval, GeoSKStats, RunCheckpoint, SaveVecNormalize
from .config import RunConfig
from .mix import MixVecEnv
from .obs import GeoSKObsVecEnv, ObsPipeline
from .policy import ALGO_CLASSES
from .runs import CHECKPOINT_PREFIX, Checkpoint, RunFolder
from .smooth_sac import SmoothSAC


def _obs_vec_env(cfg: RunConfig, env_config: GeoSKConfig, num_envs: int, seed: int,
                 reset_seed: int | None = None) -> GeoSKObsVecEnv:
    """Batched GeoSK-v0 of one scenario → its observation pipeline (filter and act transform for that scenario)."""
    base = GeoSKSB3VecEnv(num_envs=num_envs, seed=seed, config=env_config)
    return GeoSKObsVecEnv(base, ObsPipeline(env_config, cfg.obs, cfg.act), reset_seed=reset_seed)


def make_vec_env(cfg: RunConfig, env_config: GeoSKConfig, num_envs: int, seed: int, monitor_file: Path | None,
                 reset_seed: int | None = None):
    """Batched GeoSK-v0 → observation pipeline → VecMonitor (true episode returns) → VecNormalize (if any)."""
    return _monitor_and_normalize(cfg, _obs_vec_env(cfg, env_config, num_envs, seed, reset_seed), monitor_file)


def make_train_env(cfg: RunConfig, monitor_file: Path | None):
    """The training env: :func:`make_vec_env` of ``env:`` (``train.env_mix`` null), or the groups of the mix, each
    batched GeoSK-v0 with its own pipeline and seed offset, concatenated (:class:`agents.rl.mix.MixVecEnv`) under one
    VecMonitor and one VecNormalize."""
    t = cfg.train
    if t.env_mix is None:
        return make_vec_env(cfg, cfg.env, t.num_envs, t.seed, monitor_file)
    groups = [_obs_vec_env(cfg, env, n, t.seed + off) for env, n, off in cfg.mix_groups()]
    return _monitor_and_normalize(cfg, MixVecEnv(groups), monitor_file)


def _monitor_and_normalize(cfg: RunConfig, venv, monitor_file: Path | None):
    venv = VecMonitor(venv, filename=None if monitor_file is None else str(monitor_file),
                      info_keywords=("dv_total_mps",))
    t = cfg.train
    if t.normalize_obs or t.normalize_reward:
        venv = VecNormalize(venv, norm_obs=t.normalize_obs, norm_reward=t.normalize_reward, clip_obs=t.clip_obs,
                            clip_reward=t.clip_reward, gamma=cfg.algo.gamma)
    return venv


def make_eval_env(cfg: RunConfig):
    """The held-out evaluation env: ``train.eval_env`` overrides, ``train.eval_seed``, the same episodes each time."""
    t = cfg.train
    venv = make_vec_env(cfg, cfg.eval_env_config(), t.eval_episodes, t.eval_seed, None, reset_seed=t.eval_seed)
    if isinstance(venv, VecNormalize):
        venv.training = False  # statistics come from the training env (EvalCallback syncs them)
        venv.norm_reward = False  # report true returns
    return venv



def _log(msg: str) -> None:
    print(f"[train] {msg}", flush=True)


def _finite_or_none(x: float | None) -> float | None:
    return None if x is None or not math.isfinite(x) else float(x)


def _smoothness(cfg: RunConfig) -> tuple[dict[int, float], dict[str, tuple[int, ...]]]:
    """({action component: λ}, {log name: components}) of ``train.smooth_arcs`` / ``smooth_s`` (empty: off)."""
    t = cfg.train
    # the arc commands (w of act.w_phase: R = w_y, W = w_x; ε of act.s_phase: e_x, e_y) and the S throttle
    arcs = cfg.act.arc_outputs if t.smooth_arcs > 0.0 else ()
    weights = {c: t.smooth_arcs for c in arcs} | ({1: t.smooth_s} if t.smooth_s > 0.0 else {})
    groups = ({"arc": arcs} if arcs else {}) | ({"s": (1,)} if t.smooth_s > 0.0 else {})
    return weights, groups


def _algo_class(cfg: RunConfig) -> type:
    """SB3's class for ``algo.name``; SAC with a smoothness loss is :class:`SmoothSAC`."""
    if cfg.algo.name == "sac" and _smoothness(cfg)[0]:
        return SmoothSAC
    return ALGO_CLASSES[cfg.algo.name]


def _set_sac_smoothness(cfg: RunConfig, model) -> None:
    """SmoothSAC's settings from the config (they are not saved with the model); the age filter reads the raw
    ``episode_age`` input (min(t, c)/c, so t ≥ smooth_after_days ⟺ entry ≥ smooth_after_days / c)."""
    if not isinstance(model, SmoothSAC):
        return
    weights, groups = _smoothness(cfg)
    skip = None
    if cfg.train.smooth_after_days > 0.0:
        names = ObsPipeline(cfg.env, cfg.obs, cfg.act).names
        skip = (names.index("episode_age"), cfg.train.smooth_after_days / cfg.obs.age_days)
    model.set_smoothness(weights, groups, skip_age=skip)


class _SpacesOnly(gym.Env):
    """An env with the training env's spaces, never reset or stepped: what SB3's constructor checks needs."""

    def __init__(self, observation_space: spaces.Space, action_space: spaces.Space):
        self.observation_space, self.action_space = observation_space, action_space


def check_training_setup(cfg: RunConfig) -> None:
    """ValueError naming the setting if this machine or SB3 would refuse ``cfg`` — before a run folder is claimed.

    * ``train.device``: a CUDA device on a machine without one (SB3 would fall back to the CPU silently, and the run
      would record a device it never used);
    * ``algo``: SB3's own checks in its constructor (e.g. PPO's ``batch_size`` > 1 with advantage normalisation),
      run on an env of the training env's spaces and count (the replay buffer cut to one transition: its size is
      checked by the config, and the real one is allocated by the run).
    """
    device = str(cfg.train.device)
    if device.startswith("cuda") and not torch.cuda.is_available():
        raise ValueError(f"train device {device!r}: CUDA is not available on this machine (torch "
                         f"{torch.__version__}); use cpu (or auto, which picks CUDA where there is one)")
    pipe = ObsPipeline(cfg.env, cfg.obs, cfg.act)
    obs_space, act_space = pipe.observation_space(), pipe.act.action_space
    venv = DummyVecEnv([lambda: _SpacesOnly(obs_space, act_space)] * cfg.train.num_envs)
    kwargs = cfg.algo.sb3_kwargs()
    policy = kwargs.pop("policy")
    if "buffer_size" in kwargs:
        kwargs["buffer_size"] = 1
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # SB3's advice (e.g. on batch sizes) belongs to the real run's log
            _algo_class(cfg)(policy, venv, seed=0, device="cpu", verbose=0, **kwargs)
    except (AssertionError, ValueError, TypeError, RuntimeError) as exc:
        raise ValueError(f"algo: stable-baselines3's {cfg.algo.name.upper()} refuses these settings: "
                         f"{exc or type(exc).__name__}") from exc


def _new_model(cfg: RunConfig, venv):
    algo_cls = _algo_class(cfg)
    kwargs = cfg.algo.sb3_kwargs()
    policy = kwargs.pop("policy")
    model = algo_cls(policy, venv, seed=cfg.train.seed, device=cfg.train.device, verbose=0, **kwargs)
    _set_sac_smoothness(cfg, model)
    return model


def monitor_file(run: RunFolder, start: int) -> Path:
    """Episode log of a training session (SB3's ``load_results(run)`` reads them all: ``*monitor.csv``)."""
    return run.path / (f"resume-{start}.monitor.csv" if start else "monitor.csv")


def find_resumable_checkpoint(cfg: RunConfig, run: RunFolder) -> tuple[Checkpoint | None, list[str]]:
    """The newest checkpoint whose files load, and why each newer one does not; reads only (nothing is written).

    A checkpoint needs its model zip (loaded by the algorithm's class) and, if the run normalizes, its VecNormalize
    pickle (unpickled). ``(None, reasons)`` if there is none: the caller must refuse to resume (never retrain).
    """
    needs_vn = cfg.train.normalize_obs or cfg.train.normalize_reward
    reasons: list[str] = []
    for ck in run.list_checkpoints():
        if needs_vn and ck.vecnormalize is None:
            reasons.append(f"{ck.model.name}: no VecNormalize file (killed while the checkpoint was written?)")
            continue
        try:
            if needs_vn:
                with open(ck.vecnormalize, "rb") as fh:
                    vn = pickle.load(fh)
                if not isinstance(vn, VecNormalize):
                    raise ValueError(f"{ck.vecnormalize.name} holds a {type(vn).__name__}, not a VecNormalize")
            _algo_class(cfg).load(str(ck.model), device=cfg.train.device)
        except Exception as exc:  # noqa: BLE001 — any damage (zip, pickle, torch) means: not this checkpoint
            reasons.append(f"{ck.model.name}: cannot be loaded ({type(exc).__name__}: {exc})")
            continue
        return ck, reasons
    return None, reasons


def _load_checkpoint(cfg: RunConfig, run: RunFolder, ck: Checkpoint):
    """(model, env) from checkpoint ``ck`` (found by :func:`find_resumable_checkpoint`); raises if it fails now."""
    needs_vn = cfg.train.normalize_obs or cfg.train.normalize_reward
    mon = monitor_file(run, ck.steps)
    venv = make_train_env(cfg, mon)
    if needs_vn:
        venv = VecNormalize.load(str(ck.vecnormalize), venv.venv)
        venv.training = True
    model = _algo_class(cfg).load(str(ck.model), env=venv, device=cfg.train.device)
    _set_sac_smoothness(cfg, model)
    if hasattr(model, "replay_buffer"):
        if ck.replay_buffer is not None:
            model.load_replay_buffer(str(ck.replay_buffer))
            _log(f"replay buffer restored: {model.replay_buffer.size() * model.replay_buffer.n_envs} transitions")
        else:
            # without it, SAC would sample an empty buffer: collect learning_starts fresh steps first
            warnings.warn(f"no replay buffer saved with {ck.model.name}: refilling for learning_starts steps")
            model.learning_starts = model.num_timesteps + cfg.algo.learning_starts
    return model, venv


def no_checkpoint_message(run: RunFolder, reasons: list[str]) -> str:
    """Why ``--resume`` refuses a folder without a loadable checkpoint (and what to do instead)."""
    why = "; ".join(reasons) if reasons else f"no {CHECKPOINT_PREFIX}_*_steps.zip in {run.checkpoints}"
    return (f"--resume: {run.path} has no loadable checkpoint ({why}); nothing was changed. A released agent or a "
            f"run without checkpoints cannot be continued: start a new run, e.g. train.py --config "
            f"{run.config} --name <new-name>")


def _restore_eval_history(eval_cb, run: RunFolder, upto: int) -> None:
    """Evaluations up to the checkpoint stay in evaluations.npz; the best reward is that of best_model.zip on disk."""
    f = run.path / "evaluations.npz"
    if eval_cb is None or not f.is_file():
        return
    with np.load(f) as d:
        ts, res, lens = list(d["timesteps"]), list(d["results"]), list(d["ep_lengths"])
    if not ts:
        return
    eval_cb.best_mean_reward = float(max(np.mean(r) for r in res))
    keep = [i for i, t in enumerate(ts) if t <= upto]
    eval_cb.evaluations_timesteps = [int(ts[i]) for i in keep]
    eval_cb.evaluations_results = [list(res[i]) for i in keep]
    eval_cb.evaluations_length = [list(lens[i]) for i in keep]
    if keep:
        eval_cb.last_mean_reward = float(np.mean(res[keep[-1]]))


def _make_logger(run: RunFolder, progress_file: Path):
    run.tb.mkdir(parents=True, exist_ok=True)
    return Logger(str(run.path), [CSVOutputFormat(str(progress_file)), TensorBoardOutputFormat(str(run.tb))])


def _save_checkpoint(model, run: RunFolder, keep_buffers: int) -> None:
    """A checkpoint at the current timestep (the end of a run, or an interrupt), named as SB3's callback names them."""
    run.checkpoints.mkdir(parents=True, exist_ok=True)
    n = model.num_timesteps
    model.save(str(run.checkpoints / f"{CHECKPOINT_PREFIX}_{n}_steps.zip"))
    if getattr(model, "replay_buffer", None) is not None:
        model.save_replay_buffer(str(run.checkpoints / f"{CHECKPOINT_PREFIX}_replay_buffer_{n}_steps.pkl"))
        run.prune_replay_buffers(keep_buffers)
    vn = model.get_vec_normalize_env()
    if vn is not None:
        vn.save(str(run.checkpoints / f"{CHECKPOINT_PREFIX}_vecnormalize_{n}_steps.pkl"))


def train(cfg: RunConfig, run: RunFolder, resume: bool = False, checkpoint: Checkpoint | None = None,
          after_eval: BaseCallback | None = None) -> dict[str, Any]:
    """Train (or continue) the run in ``run``; returns the metrics written to train_metrics.json.

    ``resume``: continue from ``checkpoint`` (default: :func:`find_resumable_checkpoint`); ValueError, before
    anything is written, if there is no loadable one — a resume never starts again from 0.
    ``after_eval``: an SB3 callback run after each held-out evaluation (its ``parent`` is the
    :class:`~agents.rl.callbacks.GeoSKEval`; returning False stops the training), e.g. a Ray Tune report.
    """
    t = cfg.train
    if t.torch_threads:
        torch.set_num_threads(t.torch_threads)
    set_random_seed(t.seed)
    previous = run.read_metrics() if resume else {}
    model = venv = ck = None
    if resume:
        ck = checkpoint
        if ck is None:
            ck, reasons = find_resumable_checkpoint(cfg, run)
            if ck is None:
                raise ValueError(no_checkpoint_message(run, reasons))
        if ck.steps >= t.total_timesteps:
            _log(f"nothing to do: the checkpoint has {ck.steps} >= total_timesteps {t.total_timesteps} "
                 "(nothing was changed; raise it with --set train.total_timesteps=N to train further)")
            return previous
        model, venv = _load_checkpoint(cfg, run, ck)
    start = model.num_timesteps if model is not None else 0
    suffix = f"-resume-{start}" if start else ""
    if model is not None:
        _log(f"resuming from checkpoint {ck.model.name} at {start} timesteps (target {t.total_timesteps})")
    else:
        venv = make_train_env(cfg, monitor_file(run, 0))
        model = _new_model(cfg, venv)
    model.set_logger(_make_logger(run, run.path / f"progress{suffix}.csv"))

    eval_cb = None
    callbacks: list[BaseCallback] = [GeoSKStats()]
    if (t.smooth_arcs > 0.0 or t.smooth_s > 0.0) and cfg.algo.name == "ppo":  # SAC: SmoothSAC (_new_model)
        weights, groups = _smoothness(cfg)
        skip = int(round(t.smooth_after_days * 86400.0 / cfg.env.control_interval_s))
        callbacks.append(ActionSmoothness(weights, cfg.algo.batch_size, groups, skip_steps=skip))
    if t.eval_freq > 0:
        eval_cb = GeoSKEval(make_eval_env(cfg), n_eval_episodes=t.eval_episodes,
                               eval_freq=max(t.eval_freq // t.num_envs, 1), log_path=str(run.path),
                               best_model_save_path=str(run.path), deterministic=True, verbose=1,
                               callback_on_new_best=SaveVecNormalize(run.path / "best_vecnormalize.pkl"),
                               callback_after_eval=after_eval)
        if start:
            _restore_eval_history(eval_cb, run, start)
        callbacks.insert(0, eval_cb)

    # earlier sessions, cut at the checkpoint this one continues from (a killed session ran past it for nothing)
    segments = [dict(s, end_timesteps=min(s.get("end_timesteps", start), start))
                for s in previous.get("segments", []) if s.get("start_timesteps", 0) < start]
    covered = max((s["end_timesteps"] for s in segments), default=0)
    if start > covered:  # a session killed between its checkpoint and its metrics record: keep the span it
        # trained (its wall time is unknown: 0, "lost"), so that the segments still cover every step from 0
        segments.append({"start_timesteps": covered, "end_timesteps": start, "wall_time_s": 0.0, "lost": True})
    wall0 = time.time()

    def metrics(status: str) -> dict[str, Any]:
        wall = time.time() - wall0
        done = model.num_timesteps - start
        seg = {"start_timesteps": start, "end_timesteps": int(model.num_timesteps), "wall_time_s": round(wall, 3)}
        best = eval_cb.best_mean_reward if eval_cb is not None else None
        last = eval_cb.last_mean_reward if eval_cb is not None else None
        best_t = None
        if eval_cb is not None and eval_cb.evaluations_results:
            means = [float(np.mean(r)) for r in eval_cb.evaluations_results]
            best_t = int(eval_cb.evaluations_timesteps[int(np.argmax(means))])
        return {
            "status": status, "run": run.path.name, "algo": cfg.algo.name,
            "total_timesteps": t.total_timesteps, "num_timesteps": int(model.num_timesteps),
            "resumed_from_timesteps": start, "wall_time_s": round(wall, 3),
            "wall_time_total_s": round(sum(s["wall_time_s"] for s in segments) + wall, 3),
            "steps_per_s": round(done / wall, 1) if wall > 0 and done > 0 else None,
            "last_eval_reward": _finite_or_none(last), "best_eval_reward": _finite_or_none(best),
            "best_eval_timesteps": best_t, "num_envs": t.num_envs, "segments": segments + [seg],
        }

    checkpoints = RunCheckpoint(run, max(t.checkpoint_freq // t.num_envs, 1), t.keep_replay_buffers,
                                lambda n: run.write_metrics(metrics("running")), at_rollout_start=cfg.algo.name == "ppo")
    callbacks.append(checkpoints)
    remaining = t.total_timesteps - start
    if remaining <= 0:
        _log(f"nothing to do: the checkpoint has {start} >= total_timesteps {t.total_timesteps}")
    else:
        _log(f"training {cfg.algo.name} for {remaining} timesteps on {t.num_envs} envs -> {run.path}")
        try:
            model.learn(remaining, callback=callbacks, log_interval=t.log_interval,
                        reset_num_timesteps=start == 0, progress_bar=t.progress_bar)
        except KeyboardInterrupt:
            if cfg.algo.name == "ppo" and model.num_timesteps < checkpoints.rollout_start_timesteps + model.n_steps * t.num_envs:
                # stopped while collecting: the policy is the one the rollout started with and the steps collected
                # since are dropped, so that the checkpoint lies on a rollout boundary (RunCheckpoint)
                model.num_timesteps = checkpoints.rollout_start_timesteps
            _save_checkpoint(model, run, t.keep_replay_buffers)
            run.write_metrics(metrics("interrupted"))
            _log(f"interrupted at {model.num_timesteps} timesteps; checkpoint saved, continue with "
                 f"--resume {run.path}")
            raise
    model.save(str(run.path / "model.zip"))
    vn = model.get_vec_normalize_env()
    if vn is not None:
        vn.save(str(run.path / "vecnormalize.pkl"))
    latest = run.list_checkpoints()
    if not latest or latest[0].steps != model.num_timesteps:
        _save_checkpoint(model, run, t.keep_replay_buffers)
    out = metrics("complete")
    run.write_metrics(out)
    venv.close()
    _log(f"done: {out['num_timesteps']} timesteps, {out['wall_time_s']:.1f} s this session "
         f"({out['steps_per_s']} steps/s); eval reward last {out['last_eval_reward']}, best {out['best_eval_reward']}")
    return out
