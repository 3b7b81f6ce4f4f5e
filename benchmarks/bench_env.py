"""GeoSK-v0 environment speed, measured side by side in one run (prints figures, asserts nothing).

    python benchmarks/bench_env.py                  # ~1-2 minutes on 2 cores
    python benchmarks/bench_env.py --batch-days 1   # shorter batched runs

Full Ikenaga et al. (2017) Table 1 force model (EGM96 36×36, Sun, Moon, planets, SRP with conical shadow), Next-ETS, control
interval 1800 s, terminate_on_exit False (so every episode runs its full length), from two epochs:

* 2024-03-21 (the default; equinox eclipse season: ~3 of the 48 steps a day cross the Earth's shadow, and the
  integrator stops at the umbra/penumbra contacts and tightens inside the penumbra, so they cost 5-10× more);
* 2024-06-21 (solstice: no eclipses).

1. Single ``GeoSKEnv``, one 30-day episode (1440 steps) per epoch and action kind (zero; random small, |a_i| ≤ 0.1):
   steps/s, RHS calls per step (mean, median, max), µs per step split into the compiled step kernel
   (propagation + fix + observation + reward: ``engine._run_kernel``, timed around each call) and the Python
   around it (action checks, noise draws, info dict).
2. Batched ``GeoSKVectorEnv``, 16 / 64 / 256 satellites, serial and threaded (``parallel=True``: one thread
   per core), random small actions: env-steps/s over ``--batch-days`` days.
3. Batched and threaded with start epochs drawn over a year (``epoch_range_days=365``), as an RL run that
   trains over the whole year sees them.

Compilation and cache loading are excluded (a few warm-up steps first; numba's on-disk cache is on).
"""
from __future__ import annotations

import argparse
import os
import platform
import time

import numpy as np

from geosk_env.env import GeoSKEnv
from geosk_env.vector import GeoSKVectorEnv

EPOCHS = (("2024-03-21T12:00:00Z", "equinox (eclipses)"), ("2024-06-21T12:00:00Z", "solstice (no eclipses)"))
DT = 1800.0
SMALL = 0.1  # random small actions: each component uniform in [-0.1, 0.1]


def _actions(kind: str, n_steps: int, n_envs: int, seed: int = 0) -> np.ndarray:
    if kind == "zero":
        return np.zeros((n_steps, n_envs, 3), np.float32)
    return np.random.default_rng(seed).uniform(-SMALL, SMALL, (n_steps, n_envs, 3)).astype(np.float32)


def bench_single(epoch: str, kind: str, days: float, repeat: int) -> dict:
    """The fastest of ``repeat`` identical episodes (same seed and actions)."""
    env = GeoSKEnv(epoch=epoch, episode_days=days, terminate_on_exit=False)
    eng = env.engine
    env.reset(seed=0)
    for _ in range(5):  # warm-up: numba cache load, first-call costs
        env.step(np.zeros(3, np.float32))
    n = eng.max_steps
    acts = _actions(kind, n, 1)[:, 0]
    kernel_s = [0.0]
    orig = eng._run_kernel

    def timed(a, sl):
        t = time.perf_counter()
        orig(a, sl)
        kernel_s[0] += time.perf_counter() - t

    eng._run_kernel = timed
    best = None
    for _ in range(repeat):
        kernel_s[0] = 0.0
        env.reset(seed=1)
        rhs = np.zeros(n)
        t0 = time.perf_counter()
        for k in range(n):
            _, _, term, trunc, info = env.step(acts[k])
            rhs[k] = info["rhs_calls"]
        wall = time.perf_counter() - t0
        if best is None or wall < best[0]:
            best = (wall, kernel_s[0])
    wall, kernel = best
    eng._run_kernel = orig
    heavy = rhs > 3 * np.median(rhs)
    return dict(full=bool(trunc and not term), steps=n, wall=wall, kernel=kernel, rhs_mean=rhs.mean(),
                rhs_med=np.median(rhs), rhs_max=rhs.max(), heavy=heavy.mean() * 86400.0 / DT,
                heavy_x=rhs[heavy].mean() / np.median(rhs) if heavy.any() else float("nan"))


def bench_batch(epoch: str, num_envs: int, parallel: bool, days: float, repeat: int,
                epoch_range_days: float = 0.0) -> dict:
    venv = GeoSKVectorEnv(num_envs=num_envs, epoch=epoch, episode_days=days, terminate_on_exit=False,
                          parallel=parallel, epoch_range_days=epoch_range_days)
    venv.reset(seed=0)
    for _ in range(3):
        venv.step(np.zeros((num_envs, 3), np.float32))
    n = venv.engine.max_steps
    acts = _actions("small", n, num_envs)
    wall = np.inf
    for _ in range(repeat):
        venv.reset(seed=1)
        t0 = time.perf_counter()
        for k in range(n):
            venv.step(acts[k])
        wall = min(wall, time.perf_counter() - t0)
    return dict(env_steps=n * num_envs, wall=wall, threads=venv.engine.n_threads)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--days", type=float, default=30.0, help="single-env episode length (default %(default)s)")
    ap.add_argument("--batch-days", type=float, default=3.0, help="batched run length (default %(default)s)")
    ap.add_argument("--repeat", type=int, default=3, help="runs per figure, fastest kept (default %(default)s)")
    ap.add_argument("--sizes", default="16,64,256", help="batch sizes (default %(default)s)")
    args = ap.parse_args()
    sizes = [int(s) for s in args.sizes.split(",")]
    print(f"machine: {os.cpu_count()} cores, {platform.processor() or platform.machine()}, "
          f"python {platform.python_version()}; full Table 1 model, Δt = {DT:.0f} s; fastest of {args.repeat} runs")
    t_all = time.perf_counter()

    print(f"\n1. single GeoSKEnv, {args.days:g}-day episode ({int(round(args.days * 86400 / DT))} steps)")
    hdr = (f"{'epoch':<24} {'actions':<7} {'steps/s':>8} {'µs/step':>8} {'kernel':>8} {'python':>8} "
           f"{'RHS/step':>9} {'median':>7} {'max':>5} {'heavy/day':>9} {'heavy×':>6}")
    print(hdr)
    print("-" * len(hdr))
    for epoch, label in EPOCHS:
        for kind in ("zero", "small"):
            r = bench_single(epoch, kind, args.days, args.repeat)
            us = r["wall"] / r["steps"] * 1e6
            ku = r["kernel"] / r["steps"] * 1e6
            print(f"{epoch[:10] + ' ' + label.split()[0]:<24} {kind:<7} {r['steps'] / r['wall']:8.0f} {us:8.1f} "
                  f"{ku:8.1f} {us - ku:8.1f} {r['rhs_mean']:9.1f} {r['rhs_med']:7.0f} {r['rhs_max']:5.0f} "
                  f"{r['heavy']:9.2f} {r['heavy_x']:6.1f}" + ("" if r["full"] else "  (episode did not end by truncation!)"))
    print("  kernel = engine._run_kernel (propagation + fix + observation + reward, one compiled call);"
          " python = the rest of env.step;\n  heavy/day = steps per day with more than 3× the median RHS calls"
          " (shadow crossings; the first step after reset also counts);\n  heavy× = their mean RHS calls / the median")

    print(f"\n2. batched GeoSKVectorEnv, {args.batch_days:g} days ({int(round(args.batch_days * 86400 / DT))} steps),"
          f" random small actions: env-steps/s")
    hdr = f"{'epoch':<24} {'mode':<14} {'GeoSKEnv':>10}" + "".join(f" {f'N={n}':>10}" for n in sizes)
    print(hdr)
    print("-" * len(hdr))
    for epoch, label in EPOCHS:
        r1 = bench_single(epoch, "small", args.batch_days, args.repeat)  # the single env over the same days
        for parallel in (False, True):
            cells, threads = [r1["steps"] / r1["wall"] if not parallel else float("nan")], 1
            for n in sizes:
                r = bench_batch(epoch, n, parallel, args.batch_days, args.repeat)
                threads = max(threads, r["threads"])
                cells.append(r["env_steps"] / r["wall"])
            mode = f"threads ({threads})" if parallel else "serial"
            print(f"{epoch[:10] + ' ' + label.split()[0]:<24} {mode:<14}"
                  + "".join(f" {c:10.0f}" if c == c else f" {'–':>10}" for c in cells))
    print(f"\n3. batched, start epochs drawn over a year (epoch_range_days=365 from 2024-03-21, as when training over"
          f" the whole year; ~1/4 of them in an eclipse season), {args.batch_days:g} days, random small actions")
    for n in sizes:
        r = bench_batch(EPOCHS[0][0], n, True, args.batch_days, args.repeat, epoch_range_days=365.0)
        print(f"   N={n:<4} threads ({r['threads']}): {r['env_steps'] / r['wall']:8.0f} env-steps/s")
    print(f"\ntotal benchmark wall time {time.perf_counter() - t_all:.0f} s (CPU steal time on shared machines "
          "makes single figures noisy)")


if __name__ == "__main__":
    main()
