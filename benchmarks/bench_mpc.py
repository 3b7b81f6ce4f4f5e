#!/usr/bin/env python
"""Per-solve cost of the MPC's conic program: the original settings against the current ones, on the same problems.

    python benchmarks/bench_mpc.py                                   # default scenario, 10 days (80 plannings)
    python benchmarks/bench_mpc.py --scenario val-115w-2026-eutelsat --days 30
    python benchmarks/bench_mpc.py --days 30 --closed-loop    # also: the whole run with each, ΔV and max errors

The planning problems are those of a closed-loop run of the ``mpc`` policy (behind the navigation filter, seed 0):
every call of the planner is recorded (free longitude/latitude errors and the thrust bound). Each recorded problem
is then solved by two ConvexPlanner objects side by side, interleaved, ``--repeat`` times (the minimum CPU time of
the whole set is kept; this machine shares its cores):

* ``old``: the formulation and settings before the program was scaled — positions in metres, the full state δ_k
  (positions and velocities) in the dynamics rows, Clarabel's default iterative refinement (10 steps),
  ``solver_tol`` from configs/mpc.yaml (``ConvexPlanner(..., pos_unit=1, position_only=False, refine_max_iter=10)``);
* ``new``: as the policy builds it now (positions in km, velocities eliminated, ``solver_refine_max_iter`` from
  configs/mpc.yaml).

Printed: CPU ms per solve (this process, single-threaded), interior-point iterations (mean, max), the ratio, the
statuses, and how far the two plans are apart (max |Δv_k| difference [m/s], objective difference [mm/s]).
``--closed-loop`` then runs the episode again with each planner in the policy and prints the ΔV, the max
longitude/latitude errors and the solver failures of both runs and their differences.
"""
from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

os.environ.setdefault("NUMBA_NUM_THREADS", "1")


def scenario_config(scenario: str, days: float):
    from agents.benchmark.episodes import evaluation_config

    if scenario == "default":
        return evaluation_config(None, days)
    from agents.benchmark.suites import load_scenario
    return load_scenario(scenario).evaluation_config().with_overrides(episode_days=days)


def closed_loop(scenario: str, days: float, planner_kwargs=None):
    """(ΔV [m/s], max |lon err| [deg], max |lat err| [deg], solver failures, CPU s) of one mpc run, seed 0, with
    the policy's planner rebuilt with ``planner_kwargs`` (None: as configured)."""
    import warnings

    from agents.benchmark.episodes import run_episode
    from agents.benchmark.metrics import episode_metrics
    from agents.benchmark.registry import make_policy
    from agents.policies.mpc import ConvexPlanner

    pol, c = make_policy("mpc", scenario_config(scenario, days))
    inner = pol.policy
    if planner_kwargs is not None:
        cur, cfg = inner.planner, inner.cfg
        inner.planner = ConvexPlanner(cur.n, cur.dt_s, cur.lon_max_m, cur.lat_max_m, cur.rad_max_m, cfg.slack_weight,
                                      cfg.solver_max_iter, cfg.solver_tol, **planner_kwargs)
    t0 = time.process_time()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        tr = run_episode(pol, c, 0, name="mpc")
    cpu = time.process_time() - t0
    m = episode_metrics(tr)
    return m["dv_mps"], m["max_abs_lon_err_deg"], m["max_abs_lat_err_deg"], inner.solver_failures, cpu


def record_problems(scenario: str, days: float):
    """(policy, [(lon_free_m, lat_free_m, rad_free_m or None, dv_max_mps)]) of a closed-loop run."""
    import warnings

    import numpy as np

    from agents.benchmark.episodes import run_episode
    from agents.benchmark.registry import make_policy

    pol, c = make_policy("mpc", scenario_config(scenario, days))
    inner = pol.policy
    planner = inner.planner
    problems = []
    solve = planner.solve

    def recording_solve(lon, lat, rad, dv_max):
        problems.append((np.array(lon), np.array(lat), None if rad is None else np.array(rad), float(dv_max)))
        return solve(lon, lat, rad, dv_max)

    planner.solve = recording_solve
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        run_episode(pol, c, 0, name="mpc")
    return inner, problems


def solve_all(planner, problems):
    import numpy as np

    t0 = time.process_time()
    out = [planner.solve(*p) for p in problems]
    t = time.process_time() - t0
    res = []
    for dv, info in out:
        obj = np.nan if dv is None else float(np.linalg.norm(dv, axis=1).sum() / 1e-3 + planner.q[planner.i_s] /
                                               planner.pos_unit * info.get("slack_m", 0.0))
        res.append((dv, info, obj))
    return t, res


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--scenario", default="default", help="'default' (GeoSK-v0) or a suite scenario name")
    p.add_argument("--days", type=float, default=10.0)
    p.add_argument("--repeat", type=int, default=3)
    p.add_argument("--closed-loop", action="store_true", help="also run the episode with each planner")
    a = p.parse_args(argv)
    import numpy as np

    from agents.policies.mpc import ConvexPlanner

    pol, problems = record_problems(a.scenario, a.days)
    cur = pol.planner
    cfg = pol.cfg
    args = (cur.n, cur.dt_s, cur.lon_max_m, cur.lat_max_m, cur.rad_max_m, cfg.slack_weight, cfg.solver_max_iter,
            cfg.solver_tol)
    planners = {"old": ConvexPlanner(*args, refine_max_iter=10, pos_unit=1.0, position_only=False),
                "new": ConvexPlanner(*args, refine_max_iter=cfg.solver_refine_max_iter)}
    times = {k: [] for k in planners}
    res = {}
    for _ in range(max(1, a.repeat)):
        for k, pl in planners.items():
            t, res[k] = solve_all(pl, problems)
            times[k].append(t)
    print(f"{len(problems)} plannings of a {a.days:g}-day closed-loop mpc run, scenario {a.scenario}, seed 0; "
          f"N = {cur.n} intervals; min CPU of {a.repeat} passes, one core")
    print(f"{'':>4} {'ms/solve':>9} {'iter mean':>10} {'iter max':>9} {'retries':>8}  statuses")
    for k, pl in planners.items():
        its = [r[1].get("iterations", 0) for r in res[k]]
        stat = sorted({r[1]["status"] for r in res[k]})
        print(f"{k:>4} {1e3 * min(times[k]) / len(problems):9.3f} {np.mean(its):10.2f} {max(its):9d} "
              f"{pl.retries:8d}  {stat}")
    print(f"ratio old/new per solve: {min(times['old']) / min(times['new']):.2f}x")
    ok = [i for i in range(len(problems)) if res["old"][i][0] is not None and res["new"][i][0] is not None]
    ddv = max(float(np.abs(res["old"][i][0] - res["new"][i][0]).max()) for i in ok)
    ddv_first = max(float(np.abs(res["old"][i][0][:pol.replan_steps] - res["new"][i][0][:pol.replan_steps]).max())
                    for i in ok)
    dobj = max(abs(res["old"][i][2] - res["new"][i][2]) for i in ok)
    print(f"old vs new plans: max |Δv_k| difference {ddv:.2e} m/s over the horizon, {ddv_first:.2e} m/s over the "
          f"{pol.replan_steps} intervals executed; max objective difference {dobj:.2e} mm/s")
    if a.closed_loop:
        runs = {"old": closed_loop(a.scenario, a.days, dict(refine_max_iter=10, pos_unit=1.0, position_only=False)),
                "new": closed_loop(a.scenario, a.days)}
        print(f"closed loop, {a.days:g} days, seed 0 (CPU s of the whole run: policy, filter and env):")
        for k, (dv, lon, lat, fails, cpu) in runs.items():
            print(f"{k:>4} ΔV {dv:.9f} m/s  max|lon| {lon:.9f}°  max|lat| {lat:.9f}°  solver failures {fails}  "
                  f"CPU {cpu:.2f} s")
        o, n_ = runs["old"], runs["new"]
        print(f"new − old: ΔV {n_[0] - o[0]:+.3e} m/s ({100 * (n_[0] - o[0]) / o[0]:+.5f} %), max|lon| "
              f"{n_[1] - o[1]:+.2e}°, max|lat| {n_[2] - o[2]:+.2e}°")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
