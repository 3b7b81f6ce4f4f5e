"""Ray Tune sweeps and multi-seed training of train.py runs; the logic is in ``agents/rl/tune.py`` (docs/scaling.md).

    python tune.py --config configs/tune_ppo.yaml --out runs/sweep1
    python tune.py --resume runs/sweep1
    python tune.py --seeds 0-9 --config configs/ppo.yaml --out runs/seeds
    python tune.py --smoke
"""
import sys

from agents.extras import tune_main

if __name__ == "__main__":
    sys.exit(tune_main())
