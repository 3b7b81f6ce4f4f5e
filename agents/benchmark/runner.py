"""Evaluate named policies on identical scenarios: one episode per (policy, noise seed), in worker processes.

>>> rows = evaluate_policies(["tpm-case2", "lqr"], [0, 1, 2], evaluation_config(days=365), workers=2)

Names: :mod:`agents.benchmark.registry`; the episode: :mod:`agents.benchmark.episodes`; the rows:
:func:`agents.benchmark.metrics.episode_metrics`, plus what was flown: ``env_config`` (the full env config of the
run: the scenario with the policy's ``policy_env`` on top), ``policy_env`` (the action settings the policy imposes,
:data:`agents.benchmark.registry.POLICY_ENV_KEYS`), ``policy_source`` (``baseline`` or the agent's path; a
released agent's relative to the package: ``agents/released/ppo``) and, for an agent, ``policy_sha256`` (of its
model, normalizer and config files).

Every name is resolved, and every (policy, seed) pair checked unique, before anything runs. Ctrl-C
(KeyboardInterrupt) in the parent stops at once: the worker processes ignore SIGINT and are terminated, the queued
jobs never start, and the KeyboardInterrupt propagates (``evaluate.py`` exits 130).
"""
from __future__ import annotations

import multiprocessing
import os
import signal
import sys
from pathlib import Path
from typing import Any, Sequence

from geosk_env.config import GeoSKConfig

from .episodes import DAY_S, run_episode
from .metrics import episode_metrics


def trace_file_name(name: str, seed: int) -> str:
    """The trace file of a (policy, seed) run in ``traces/`` (path separators of a path-like name become ``_``)."""
    safe = name.replace("/", "_").replace("\\", "_")
    return f"{safe}_seed{seed}.npz"


def check_unique(names: Sequence[str], seeds: Sequence[int]) -> None:
    """ValueError naming the duplicates: a policy or a seed given twice, or two names sharing a trace file."""
    dup_names = sorted({n for n in names if list(names).count(n) > 1})
    if dup_names:
        raise ValueError(f"policy name(s) given more than once: {dup_names} (each policy runs once per seed)")
    dup_seeds = sorted({int(s) for s in seeds if [int(x) for x in seeds].count(int(s)) > 1})
    if dup_seeds:
        raise ValueError(f"seed(s) given more than once: {dup_seeds}")
    files: dict[str, str] = {}
    for n in names:
        f = trace_file_name(n, 0)
        if f in files:
            raise ValueError(f"policy names {files[f]!r} and {n!r} would write the same trace file; rename one")
        files[f] = n


# -- jobs (one per policy and seed), run in worker processes --------------------------------------------------
def _job(name: str, seed: int, base_dict: dict[str, Any], trace_dir: str | None, verbose: bool) -> dict[str, Any]:
    from .registry import resolve_policy

    base = GeoSKConfig.from_dict(base_dict)
    r = resolve_policy(name, base)
    cfg = r.env_config

    def progress(day: float) -> None:
        if verbose:
            print(f"  [{name} seed {seed}] day {day:.0f}/{cfg.episode_days:.0f}", file=sys.stderr, flush=True)

    trace = run_episode(r.policy, cfg, seed, name=name, progress=progress)
    row = episode_metrics(trace)
    row["env_config"] = cfg.to_dict()
    row["policy_env"] = dict(r.policy_env)
    row["policy_source"] = display_source(r.source)
    if r.source != "baseline":  # which weights flew: a committed report can be checked against the released files
        row["policy_sha256"] = agent_files_sha256(r.source)
    if trace_dir is not None:
        trace.save(Path(trace_dir) / trace_file_name(name, seed))
    return row


def display_source(source: str) -> str:
    """``source`` as a report records it: a path inside the installed package relative to its root (so that a
    committed report names ``agents/released/ppo``, not the machine's checkout), any other path as given."""
    if source == "baseline":
        return source
    root = Path(__file__).resolve().parents[2]  # the folder holding the ``agents`` package
    try:
        return Path(source).resolve().relative_to(root).as_posix()
    except ValueError:
        return source


def agent_files_sha256(source: str | Path) -> dict[str, str]:
    """SHA-256 of every file a trained agent's ``source`` (run folder or ``.zip``) loads (``which="auto"``): the
    model, its observation normalizer and the run's ``config.yaml`` (which rebuilds the pipeline): what flew."""
    import hashlib

    from ..rl.policy import _find_model, normalizer_path

    model_path, run_dir = _find_model(Path(source), "auto")
    files = [model_path, normalizer_path(model_path, run_dir), run_dir / "config.yaml"]
    return {f.name: hashlib.sha256(f.read_bytes()).hexdigest() for f in files if f is not None and f.is_file()}


def progress_line(label: str, row: dict[str, Any]) -> str:
    """One finished episode, as the progress output prints it."""
    return (f"{label}: {row['dv_mps_per_year']:.2f} m/s/yr, max|lon| {row['max_abs_lon_err_deg']:.4f} deg, "
            f"max|lat| {row['max_abs_lat_err_deg']:.4f} deg, {row['violations']} violations ({row['wall_s']:.1f} s)")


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


def run_tasks(tasks: Sequence[tuple[Any, Any, tuple]], workers: int, on_result) -> None:
    """Run ``tasks`` (``(key, function, args)``, picklable) in ``workers`` processes, calling ``on_result(key, value)``
    in this process as each one finishes (in any order); in this process when ``workers`` <= 1 or one task.

    A failed task or Ctrl-C terminates the workers at once (the queued tasks never start) and re-raises here.
    """
    if workers <= 1 or len(tasks) <= 1:
        for key, fn, args in tasks:
            on_result(key, fn(*args))
        return
    # spawn, not fork: the parent may hold torch (an RL agent was loaded to check it), whose threads deadlock a
    # forked child. multiprocessing.Pool, not ProcessPoolExecutor: leaving the ``with`` block on an exception
    # (a failed job, Ctrl-C) calls Pool.terminate(), which kills the workers at once; the executor's shutdown
    # would wait for every queued job. chunksize 1: jobs last 2-30 s each, in the order given.
    ctx = multiprocessing.get_context("spawn")
    with ctx.Pool(processes=min(workers, len(tasks)), initializer=_worker_init) as pool:
        for key, value in pool.imap_unordered(_call, list(tasks), chunksize=1):
            on_result(key, value)


def evaluate_policies(names: list[str], seeds: list[int], base: GeoSKConfig, workers: int = 1,
                      trace_dir: str | Path | None = None, verbose: bool = True,
                      precheck: bool = True, backend: str = "process",
                      address: str | None = None) -> list[dict[str, Any]]:
    """Run every (policy, seed) pair on the scenario ``base``; returns metrics rows in (policy, seed) order.

    ``workers`` > 1 runs the pairs in that many processes (each single-threaded: the env is sequential);
    ``backend="ray"`` runs them as Ray tasks instead (:mod:`agents.benchmark.ray_backend`; ``address``: a cluster).
    ValueError before anything runs on an unknown name, a refused scenario or a duplicate (:func:`check_unique`);
    ``precheck=False`` skips resolving the names here (the caller did).
    """
    from .registry import resolve_policy

    check_unique(names, seeds)
    for name in names if precheck else ():  # fail early, in this process: unknown name, broken agent, refused scenario
        resolve_policy(name, base.with_overrides(episode_days=base.control_interval_s / DAY_S * 2))
    jobs = [(n, int(s)) for n in names for s in seeds]
    td = None if trace_dir is None else str(trace_dir)
    base_dict = base.to_dict()
    results: dict[tuple[str, int], dict[str, Any]] = {}

    def done(key, row):
        results[key] = row
        if verbose:
            print(progress_line(f"[{len(results)}/{len(jobs)}] {key[0]} seed {key[1]}", row), file=sys.stderr,
                  flush=True)

    if backend == "ray":
        from .ray_backend import run_jobs_ray

        for key, row in run_jobs_ray(jobs, base_dict, td, verbose, workers=workers, address=address):
            done(key, row)
    else:
        run_tasks([(key, _job, (key[0], key[1], base_dict, td, verbose)) for key in jobs], workers, done)
    return [results[k] for k in jobs]


def write_evaluation(folder: Path, scenario: GeoSKConfig, days: float, seeds: Sequence[int], policies: Sequence[str],
                     rows: list[dict[str, Any]], command: str, wall_s: float, *, ideal_dv: dict | None = None,
                     report: bool = True, plots: bool = True, title: str | None = None,
                     policy_order: Sequence[str] | None = None) -> dict[str, Any]:
    """Write one evaluation folder's ``metrics.json`` (the scenario flown, the yardstick, the runs, the summary) and,
    with ``report``, its report; returns the document. ``ideal_dv``: the scenario's yardstick if already computed
    (:func:`geosk_env.dynamics.ideal_dv.scenario_yardstick` of ``scenario`` and ``days``); ``title``,
    ``policy_order``: the report's (a suite run's: its page title and the suite's policy styles)."""
    import json

    from geosk_env.dynamics.ideal_dv import scenario_yardstick

    from .metrics import summarize

    doc = {
        "scenario": {"epoch": scenario.epoch, "days": days, "seeds": list(seeds), "policies": list(policies),
                     "command": command, "config": scenario.to_dict()},
        "ideal_dv": scenario_yardstick(scenario, days) if ideal_dv is None else ideal_dv,
        "runs": rows,
        "summary": summarize(rows),
        "wall_s": wall_s,
    }
    (Path(folder) / "metrics.json").write_text(json.dumps(doc, indent=1, default=str) + "\n")
    if report:
        from .report import write_report

        kw = {} if title is None else {"title": title}
        write_report(Path(folder), plots=plots, policy_order=None if policy_order is None else list(policy_order),
                     **kw)
    return doc
