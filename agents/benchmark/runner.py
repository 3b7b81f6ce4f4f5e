"""Run evaluation jobs: one episode per (policy, noise seed), in worker processes (or Ray), rows in order.

>>> rows = evaluate_policies(["tpm-case2", "lqr"], [0, 1, 2], evaluation_config(days=365), workers=2)

The job and its row: :mod:`agents.benchmark.jobs`; the policies: :mod:`agents.benchmark.registry` and
:mod:`agents.benchmark.policyref`. Every policy is resolved, and every (policy, seed) pair checked unique, before
anything runs. Ctrl-C (KeyboardInterrupt) in the parent stops at once: the worker processes ignore SIGINT and are
terminated, the queued jobs never start, and the KeyboardInterrupt propagates (``evaluate.py`` exits 130).
"""
from __future__ import annotations

import multiprocessing
import os
import signal
import sys
import threading
from pathlib import Path
from typing import Any, Sequence

from geosk_env.config import GeoSKConfig
from geosk_env.vector import positive_int_from_env

from .episodes import DAY_S
from .jobs import check_unique, run_job
from .policyref import PolicyRef, check_picklable, policy_ref
from .registry import resolve_policy


def progress_line(label: str, row: dict[str, Any]) -> str:
    """One finished episode, as the progress output prints it."""
    return (f"{label}: {row['dv_mps_per_year']:.2f} m/s/yr, max|lon| {row['max_abs_lon_err_deg']:.4f} deg, "
            f"max|lat| {row['max_abs_lat_err_deg']:.4f} deg, {row['violations']} violations ({row['wall_s']:.1f} s)")


def default_workers() -> int:
    """Worker processes of ``evaluate.py`` without ``--workers``: ``GEOSK_WORKERS`` if set (a positive integer;
    the test suite sets 1, since each spawned worker imports the stack anew), else min(2, cores)."""
    n = positive_int_from_env("GEOSK_WORKERS")
    return min(2, os.cpu_count() or 1) if n is None else n


def _call(task: tuple) -> tuple[Any, Any]:
    """A pool task ``(key, function, args)`` → ``(key, function(*args))`` (top-level, so it pickles)."""
    key, fn, args = task
    return key, fn(*args)


def _worker_init() -> None:
    """One thread per worker process: torch's default (one per core) in each of several workers oversubscribes the
    cores (measured: a one-year SAC run took 101-115 s with two SAC workers side by side, 32 s alone)."""
    # Ctrl-C at a terminal reaches the whole process group: the parent alone handles it (and terminates us)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    for var in ("OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ[var] = "1"
    if "torch" in sys.modules:
        sys.modules["torch"].set_num_threads(1)


def run_tasks(tasks: Sequence[tuple[Any, Any, tuple]], workers: int, on_result, backend: str = "process",
              address: str | None = None, verbose: bool = False) -> None:
    """Run ``tasks`` (``(key, function, args)``, picklable) in ``workers`` processes, calling ``on_result(key, value)``
    in this process as each one finishes (in any order); in this process when ``workers`` <= 1 or one task.
    ``backend="ray"``: as Ray tasks instead (:mod:`agents.benchmark.ray_backend`; ``address``: a cluster).

    A failed task or Ctrl-C terminates the workers at once (the queued tasks never start) and re-raises here.
    """
    if backend == "ray":
        from .ray_backend import run_tasks_ray  # ray: only when asked for

        for key, value in run_tasks_ray(tasks, workers, address, verbose):
            on_result(key, value)
        return
    if backend != "process":
        raise ValueError(f"unknown backend {backend!r}; valid: process, ray")
    if workers <= 1 or len(tasks) <= 1:
        for key, fn, args in tasks:
            on_result(key, fn(*args))
        return
    # spawn, not fork: the parent may hold torch (an RL agent was loaded to check it), whose threads deadlock a
    # forked child. multiprocessing.Pool, not ProcessPoolExecutor: leaving the ``with`` block on an exception
    # (a failed job, Ctrl-C) calls Pool.terminate(), which kills the workers at once; the executor's shutdown
    # would wait for every queued job. chunksize 1: jobs last 2-30 s each, in the order given.
    ctx = multiprocessing.get_context("spawn")
    # the pool starts with SIGINT blocked: the workers inherit the mask, so a Ctrl-C while they still import is never
    # theirs, and the parent's is held until the pool exists, then raised in the ``with`` block, which terminates it
    block = hasattr(signal, "pthread_sigmask") and threading.current_thread() is threading.main_thread()
    old = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT}) if block else None
    try:
        pool = ctx.Pool(processes=min(workers, len(tasks)), initializer=_worker_init)
    finally:
        if old is not None:
            signal.pthread_sigmask(signal.SIG_SETMASK, old)
    with pool:
        for key, value in pool.imap_unordered(_call, list(tasks), chunksize=1):
            on_result(key, value)


def evaluate_policies(policies: Sequence[PolicyRef | str], seeds: Sequence[int], base: GeoSKConfig,
                      workers: int = 1, trace_dir: str | Path | None = None, verbose: bool = True,
                      precheck: bool = True, backend: str = "process",
                      address: str | None = None) -> list[dict[str, Any]]:
    """Run every (policy, seed) pair on the scenario ``base``; returns metrics rows in (policy, seed) order.

    ``policies``: names or :class:`~agents.benchmark.policyref.PolicyRef` s. ``workers`` > 1 runs the pairs in that
    many processes (each single-threaded: the env is sequential); ``backend="ray"`` runs them as Ray tasks instead
    (:mod:`agents.benchmark.ray_backend`; ``address``: a cluster). ValueError before anything runs on an unknown
    name, a refused scenario, a duplicate (:func:`check_unique`) or a policy object that cannot reach the workers;
    ``precheck=False`` skips resolving the policies here (the caller did).
    """
    refs = [policy_ref(p) for p in policies]
    check_unique([r.name for r in refs], seeds)
    for ref in refs if precheck else ():  # fail early, in this process: unknown name, broken agent, refused scenario
        resolve_policy(ref, base.with_overrides(episode_days=base.control_interval_s / DAY_S * 2))
    if workers > 1 or backend == "ray":
        for ref in refs:
            check_picklable(ref)
    jobs = [(r, int(s)) for r in refs for s in seeds]
    td = None if trace_dir is None else str(trace_dir)
    base_dict = base.to_dict()
    results: dict[tuple[str, int], dict[str, Any]] = {}

    def done(key, row):
        results[key] = row
        if verbose:
            print(progress_line(f"[{len(results)}/{len(jobs)}] {key[0]} seed {key[1]}", row), file=sys.stderr,
                  flush=True)

    run_tasks([((ref.name, sd), run_job, (ref, sd, base_dict, td, verbose)) for ref, sd in jobs], workers, done,
              backend=backend, address=address, verbose=verbose)
    return [results[(r.name, s)] for r, s in jobs]


