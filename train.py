"""Train a PPO or SAC agent on GeoSK-v0 (stable-baselines3); the same as ``geosk-train``. Logic: ``agents/rl/``.

    python train.py                                   # PPO, configs/ppo.yaml, into runs/ppo-<timestamp>/
    python train.py --config configs/sac.yaml         # SAC
    python train.py --set algo.learning_rate=1e-4 --set env.episode_days=10 --name my-run
    python train.py --resume runs/my-run              # continue from the latest checkpoint
    python train.py --smoke                           # a quick check (seconds)

See docs/training.md for the config keys and the run folder.
"""
import sys

from agents.extras import train_main

if __name__ == "__main__":
    sys.exit(train_main())
