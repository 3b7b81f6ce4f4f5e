"""The ``train.py`` / ``geosk-train`` command line: resolve the run (new or resumed), write its config, train."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Sequence

import yaml

from .config import RunConfig, load_run_config
from .runs import RunFolder, claim_new_run, default_run_name
from .train import check_training_setup, find_resumable_checkpoint, no_checkpoint_message, train


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="train.py", description="Train a PPO or SAC agent on GeoSK-v0 (stable-baselines3); see docs/training.md.")
    p.add_argument("--config", default=None,
                   help="training config YAML, or the name of a shipped one (sac.yaml; default: configs/ppo.yaml)")
    p.add_argument("--set", dest="sets", action="append", default=[], metavar="KEY=VALUE",
                   help="override a config key, dotted (e.g. algo.learning_rate=1e-4, env.episode_days=10); "
                        "values are YAML scalars; repeatable")
    p.add_argument("--name", default=None, help="run folder name (default: <algo>-<timestamp>)")
    p.add_argument("--runs-dir", default="runs", help="parent folder of the run folders (default: runs)")
    p.add_argument("--resume", nargs="?", const="", default=None, metavar="RUN_DIR",
                   help="continue a run from its latest checkpoint: a run folder, or with no value the run --name "
                        "in --runs-dir (only train.* keys may be changed with --set)")
    p.add_argument("--smoke", action="store_true",
                   help="quick check: tiny budget, 4 envs, 1-day episodes, small nets (seconds, not minutes)")
    p.add_argument("--print-config", action="store_true", help="print the resolved config and exit")
    return p


def _resolve_run(args: argparse.Namespace) -> tuple[RunFolder, RunConfig, bool]:
    """(run folder, config, resuming?) from the command line; ValueError / FileNotFoundError on bad input."""
    if args.resume is not None:
        if args.config is not None or args.smoke:
            raise ValueError("--resume uses the run's own config.yaml: drop --config/--smoke")
        if args.resume:
            path = Path(args.resume)
        elif args.name:
            path = Path(args.runs_dir) / args.name
        else:
            raise ValueError("--resume needs a run folder (--resume runs/<name>) or --name")
        run = RunFolder(path)
        if not run.config.is_file():
            raise FileNotFoundError(f"--resume: no run to resume at {path} (no config.yaml)")
        return run, run.read_config(args.sets), True
    cfg = load_run_config(args.config, args.sets, smoke=args.smoke)
    name = args.name or default_run_name(cfg.algo.name, args.smoke)
    if not name or Path(name).name != name or name in (".", ".."):
        raise ValueError(f"--name must be a plain folder name, got {name!r}")
    run = RunFolder(Path(args.runs_dir) / name)
    if args.name and run.path.exists() and any(run.path.iterdir()):
        raise ValueError(f"run folder {run.path} already exists: pass --resume to continue it, or another --name")
    return run, cfg, False


def main(argv: Sequence[str] | None = None) -> int:
    """``train.py``: returns the exit status (2 on bad input, with a message naming it; nothing written then).

    A resume refuses (exit 2, every file left as it was) a folder without a loadable checkpoint — a released agent,
    deleted or damaged checkpoints — and changes nothing when the checkpoint already has the total timesteps.
    A new run claims its folder atomically (:func:`agents.rl.runs.claim_new_run`).
    """
    args = build_parser().parse_args(argv)
    try:
        run, cfg, resume = _resolve_run(args)
    except (ValueError, FileNotFoundError) as exc:
        print(f"train.py: error: {exc}", file=sys.stderr)
        return 2
    if args.print_config:
        print(yaml.safe_dump(cfg.to_dict(), sort_keys=False), end="")
        return 0
    checkpoint = None
    try:
        check_training_setup(cfg)  # what SB3 or this machine would refuse, before anything is written
        if resume:
            checkpoint, reasons = find_resumable_checkpoint(cfg, run)
            if checkpoint is None:
                raise ValueError(no_checkpoint_message(run, reasons))
            if checkpoint.steps >= cfg.train.total_timesteps:
                print(f"[train] nothing to do: the checkpoint {checkpoint.model.name} has {checkpoint.steps} >= "
                      f"total_timesteps {cfg.train.total_timesteps} (nothing was changed; train further with "
                      "--set train.total_timesteps=N)", flush=True)
                return 0
            if args.sets:
                run.write_config(cfg)  # the train.* changes (e.g. a larger total_timesteps) are part of the run now
        else:
            run = claim_new_run(run.path.parent, run.path.name, cfg, unique=not args.name)
    except (ValueError, OSError) as exc:
        print(f"train.py: error: {exc}", file=sys.stderr)
        return 2
    try:
        train(cfg, run, resume=resume, checkpoint=checkpoint)
    except KeyboardInterrupt:
        return 130
    return 0
