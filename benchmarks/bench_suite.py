"""CPU cost of ``evaluate.py --suite``: process CPU time of one policy-year per default policy on one scenario,
the per-scenario overhead (ideal ΔV, report), and the extrapolated wall time of a whole suite on N cores.

    python benchmarks/bench_suite.py                                  # test-143e-2027, the suite's policy set, seed 0
    python benchmarks/bench_suite.py --scenario test-75e-2029 --policy lqr,mpc --days 60

CPU time (time.process_time, one thread: OMP/MKL threads set to 1 as in the evaluation workers) does not depend on
what else the machine runs, so the extrapolation holds on a quiet machine: suite wall ≈ Σ_scenarios (seeds ×
Σ_policies CPU) / cores + per-scenario overhead (serial in the parent: ideal ΔV, report figures, worker start-up).
"""
from __future__ import annotations

import argparse
import os
import sys
import time
import warnings

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("MKL_NUM_THREADS", "1")


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--scenario", default="test-143e-2027")
    p.add_argument("--suite", default="test", help="the suite to extrapolate to")
    p.add_argument("--policy", default=None, help="comma-separated (default: what evaluate.py --suite runs)")
    p.add_argument("--days", type=float, default=None, help="episode length (default: the scenario's)")
    p.add_argument("--seeds", type=int, default=3, help="seeds per policy in the extrapolation")
    p.add_argument("--cores", type=int, default=2)
    a = p.parse_args()
    warnings.simplefilter("ignore")
    import torch

    torch.set_num_threads(1)
    from agents.benchmark.cli import default_suite_policies
    from agents.benchmark.episodes import run_episode
    from agents.benchmark.registry import make_policy
    from agents.benchmark.suites import load_scenario, load_suite
    from geosk_env.dynamics.ideal_dv import ideal_delta_v

    scn = load_scenario(a.scenario)
    cfg = scn.evaluation_config()
    if a.days:
        cfg = cfg.with_overrides(episode_days=a.days)
    years = cfg.episode_days / 365.0
    names = a.policy.split(",") if a.policy else default_suite_policies()
    cpu = {}
    for n in names:
        pol, c = make_policy(n, cfg)
        t0 = time.process_time()
        run_episode(pol, c, 0, name=n)
        cpu[n] = (time.process_time() - t0) / years
        print(f"{n:>15}: {cpu[n]:7.1f} s CPU per policy-year", flush=True)
    t0 = time.process_time()
    ideal_delta_v(cfg, cfg.episode_days)
    t_ideal = time.process_time() - t0
    total = sum(cpu.values())
    n_scn = len(load_suite(a.suite).scenarios)
    print(f"{'sum':>15}: {total:7.1f} s CPU per scenario-year and seed; ideal ΔV {t_ideal:.1f} s CPU")
    wall = n_scn * a.seeds * total / a.cores
    print(f"suite {a.suite}: {n_scn} scenarios x {a.seeds} seeds x {len(names)} policies: "
          f"{n_scn * a.seeds * total:.0f} s CPU = {wall / 60:.1f} min on {a.cores} cores, plus the per-scenario "
          "overhead (ideal ΔV, reports, worker start-up)")
    for n, v in sorted(cpu.items(), key=lambda kv: -kv[1]):
        print(f"  {n:>15}: {100 * v / total:5.1f} %")
    return 0


if __name__ == "__main__":
    sys.exit(main())
