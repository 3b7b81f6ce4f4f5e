#!/usr/bin/env python
"""Per-step CPU time of the navigation filter: NavFilter.update + NavFilteredPolicy.filtered_observation.

    GEOSK_NUM_THREADS=1 OMP_NUM_THREADS=1 python benchmarks/bench_nav.py            # N = 1 and 16, both modes
    python benchmarks/bench_nav.py --steps 5000 --rows 1,4,16
    python benchmarks/bench_nav.py --policy lqr+nav,tpm-case2b+nav,ppo --days 20    # whole episodes, A/B

For each action mode the evaluated policies use (throttle/RSW: ``lqr+nav``, the RL agents' filter; pulse/EME2000:
``tpm-case2b+nav``, ``mpc``) and each batch size N, it runs the filter over ``--steps`` steps of recorded GPS-noisy
observations (a 40-step scripted-arc env run, cycled; each row its own filter state) and prints the CPU time per
step (``time.process_time``, best of ``--repeat``) of the compiled path (agents/policies/_nav_nb.py behind
nav.py) and of the NumPy reference — the pre-compiled implementation, imported from tests/test_nav_compiled.py
(``NumpyNav``, ``filtered_observation_numpy``) — and their ratio. Runs in this process after a warm-up that
loads or compiles the kernels.

``--policy``: whole episodes of the ``test-143e-2027`` scenario (``--days``, seed 0) of each registry policy, in
one process, alternating the compiled filter and the NumPy reference patched into the same policy object
(``NavFilter.update``, and ``filtered_observation`` of a ``+nav`` wrapper); CPU time per episode, best of
``--repeat`` after a warm-up pair, and the time saved per step. The machine's other load moves both alike.
"""
from __future__ import annotations

import argparse
import os
import sys
import time
import warnings
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
for p in (ROOT, ROOT / "tests"):
    if str(p) not in sys.path:
        sys.path.insert(0, str(p))
os.environ.setdefault("NUMBA_NUM_THREADS", "1")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--steps", type=int, default=3000)
    ap.add_argument("--rows", default="1,16", help="batch sizes N, comma-separated")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--policy", default="", help="registry policies for the whole-episode A/B (comma-separated)")
    ap.add_argument("--days", type=float, default=20.0)
    a = ap.parse_args(argv)
    warnings.simplefilter("ignore")
    if a.policy:
        return episodes_ab([x for x in a.policy.split(",") if x], a.days, a.repeat)
    import numpy as np

    from agents.policies.nav import NavFilter, NavFilteredPolicy
    from geosk_env.config import GeoSKConfig
    from test_nav_compiled import NumpyNav, _Hold, filtered_observation_numpy, real_observations

    rows = [int(x) for x in a.rows.split(",") if x]
    print(f"{'mode/frame':18s} {'N':>3s} {'compiled us/step':>17s} {'numpy us/step':>14s} {'ratio':>6s}")
    for mode, frame in (("throttle", "RSW"), ("pulse", "EME2000")):
        # a long episode: the EME2000 filter's frame table must cover the step count
        cfg = GeoSKConfig(episode_days=a.steps / 48.0 + 1.0, action_mode=mode, action_frame=frame,
                          terminate_on_exit=False)
        f = NavFilter(cfg)
        w = NavFilteredPolicy(_Hold(cfg), cfg)
        ref = NumpyNav(f)
        raw = real_observations(mode, frame)

        def run_compiled(n, steps):
            st = f.initial_state(n)
            for k in range(steps):
                obs = np.repeat(raw[k % raw.shape[0]][None], n, axis=0)
                z, st = f.update(obs, st)
                w.filtered_observation(obs, z)

        def run_numpy(n, steps):
            st = f.initial_state(n)
            for k in range(steps):
                obs = np.repeat(raw[k % raw.shape[0]][None], n, axis=0)
                z, st = ref.update(obs, st)
                filtered_observation_numpy(w, obs, z)

        for n in rows:
            per = {}
            for lab, fn in (("compiled", run_compiled), ("numpy", run_numpy)):
                fn(n, 300)  # warm-up (kernel load or compile, caches)
                best = float("inf")
                for _ in range(a.repeat):
                    t0 = time.process_time()
                    fn(n, a.steps)
                    best = min(best, time.process_time() - t0)
                per[lab] = best / a.steps * 1e6
            print(f"{mode + '/' + frame:18s} {n:3d} {per['compiled']:17.1f} {per['numpy']:14.1f} "
                  f"{per['numpy'] / per['compiled']:6.1f}")
    print("(each step also builds the (N, 19) observation batch with np.repeat, ~1 us, in both columns)")
    return 0


def episodes_ab(names: list[str], days: float, repeat: int) -> int:
    import types

    import torch

    from agents.benchmark.episodes import run_episode
    from agents.benchmark.registry import make_policy
    from agents.benchmark.suites import load_scenario
    from agents.policies.nav import NavFilteredPolicy
    from test_nav_compiled import NumpyNav, filtered_observation_numpy

    torch.set_num_threads(1)
    cfg = load_scenario("test-143e-2027").evaluation_config().with_overrides(episode_days=days)
    steps = days * 86400.0 / cfg.control_interval_s
    print(f"{'policy':16s} {'compiled s':>10s} {'numpy s':>8s} {'compiled ms/step':>16s} {'numpy ms/step':>13s} "
          f"{'saved ms/step':>13s}")
    for name in names:
        pol, c = make_policy(name, cfg)
        p = pol  # the NavFilteredPolicy or the RL policy holding the filter
        while not isinstance(p, NavFilteredPolicy) and not hasattr(p, "pipeline"):
            p = p.policy
        f = p.filter if isinstance(p, NavFilteredPolicy) else p.pipeline.filter
        compiled_update, ref = f.update, NumpyNav(f)

        def use(numpy: bool) -> None:
            f.update = ref.update if numpy else compiled_update
            if isinstance(p, NavFilteredPolicy):
                if numpy:
                    p.filtered_observation = types.MethodType(filtered_observation_numpy, p)
                else:
                    p.__dict__.pop("filtered_observation", None)

        best = {False: float("inf"), True: float("inf")}
        for r in range(repeat + 1):  # round 0: warm-up
            for numpy in (False, True):
                use(numpy)
                t0 = time.process_time()
                run_episode(pol, c, 0, name=name)
                if r:
                    best[numpy] = min(best[numpy], time.process_time() - t0)
        use(False)
        ms = {k: v / steps * 1e3 for k, v in best.items()}
        print(f"{name:16s} {best[False]:10.3f} {best[True]:8.3f} {ms[False]:16.3f} {ms[True]:13.3f} "
              f"{ms[True] - ms[False]:13.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
