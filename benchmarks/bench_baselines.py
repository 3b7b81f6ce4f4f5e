#!/usr/bin/env python
"""Speed of the classical baselines: one simulated year in GeoSK-v0 (full model, GPS noise), one core.

    python benchmarks/bench_baselines.py            # tpm-case2, lqr and mpc, 365 days
    python benchmarks/bench_baselines.py --policy mpc,tpm-case2b+nav
    python benchmarks/bench_baselines.py --days 60 --policy tpm-case1,tpm-case2,tpm-case3,lqr

Prints, per policy, the wall time of the run and its split between the policy (planning: the target point
method's free-drift + STM propagations; the MPC's free-motion propagation and conic solves) and the env steps, and
the ratio to the criterion (≤ 30 s for a one-year target-point run; ≤ 60 s for the MPC). Runs in this process, one after the other, after a warm-up that compiles or loads
the numba kernels. This machine shares its cores: repeat and quote ranges; the ``cpu s/yr`` column (this process's CPU
time, single-threaded) is the one-core figure that other processes on the machine disturb least.
"""
from __future__ import annotations

import argparse
import os
import time
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

os.environ.setdefault("NUMBA_NUM_THREADS", "1")


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--days", type=float, default=365.0)
    p.add_argument("--policy", default="tpm-case2,lqr,mpc")
    p.add_argument("--seed", type=int, default=0)
    a = p.parse_args(argv)
    from agents.benchmark.episodes import evaluation_config, run_episode
    from agents.benchmark.metrics import episode_metrics
    from agents.benchmark.registry import make_policy

    names = [n for n in a.policy.split(",") if n]
    warm = evaluation_config(None, 0.5)
    for n in names:
        pol, cfg = make_policy(n, warm)
        run_episode(pol, cfg, a.seed)
    base = evaluation_config(None, a.days)
    print(f"one core, {a.days:g} simulated days, full Table 1 model, GPS noise, seed {a.seed}")
    print(f"{'policy':>10} {'wall s':>8} {'s/yr':>7} {'policy s':>9} {'env s':>7} {'env steps/s':>12} "
          f"{'dV m/s/yr':>10} {'cpu s/yr':>9}  vs criterion")
    for n in names:
        pol, cfg = make_policy(n, base)
        c0 = time.process_time()
        tr = run_episode(pol, cfg, a.seed, name=n)
        cpu_per_year = (time.process_time() - c0) * 365.25 / a.days
        m = episode_metrics(tr)
        per_year = tr.wall_s * 365.25 / a.days
        crit = 60.0 if n.split("+")[0] == "mpc" else 30.0
        steps = len(tr.t_s) - 1
        print(f"{n:>10} {tr.wall_s:8.1f} {per_year:7.1f} {tr.extra['policy_s']:9.1f} {tr.extra['env_s']:7.1f} "
              f"{steps / tr.extra['env_s']:12.0f} {m['dv_mps_per_year']:10.2f} {cpu_per_year:9.1f}  {per_year / crit:.2f}× of {crit:g} s/yr")
    return 0


if __name__ == "__main__":
    sys.exit(main())
