"""Train a small PPO agent with the project's training loop, then score it beside a baseline.

    python examples/train_small_agent.py                      # 100 000 steps (a few minutes on 2 cores), 30-day score
    python examples/train_small_agent.py --steps 4096 --days 1
"""
from __future__ import annotations

import argparse
from pathlib import Path

from agents.benchmark import evaluate
from agents.rl.cli import main as train_main


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--steps", type=int, default=100_000, help="training env steps")
    p.add_argument("--days", type=float, default=30.0, help="evaluation length [days]; the benchmark flies a year")
    p.add_argument("--runs-dir", default="runs")
    p.add_argument("--out", default="reports/example-agent")
    a = p.parse_args()

    name = f"example-ppo-{a.steps}"
    # the train.py command line: the shipped PPO config, small, with 2-day training episodes
    rc = train_main(["--config", "ppo.yaml", "--runs-dir", a.runs_dir, "--name", name,
                     "--set", f"train.total_timesteps={a.steps}", "--set", "train.num_envs=8",
                     "--set", f"train.eval_freq={max(a.steps // 2, 8)}", "--set", "train.eval_episodes=2",
                     "--set", f"train.checkpoint_freq={a.steps}", "--set", "train.progress_bar=false",
                     "--set", "train.env_mix=null", "--set", "env.episode_days=2",
                     "--set", "algo.n_steps=64", "--set", "algo.batch_size=256"])
    if rc != 0:
        raise SystemExit(rc)
    run = Path(a.runs_dir) / name
    result = evaluate([str(run), "tpm-case2b+nav"], scenarios=["val-143e-2025"], days=a.days, seeds=[0], out=a.out)
    print(result.label)
    for row in result.leaderboard:
        print(f"{row.rank or '-'} {row.policy}: dv/ideal {row.dv_over_ideal.mean:.2f}, violations {row.violations}"
              f" {row.status}")


if __name__ == "__main__":
    main()
