"""One evaluation job, the unit every backend runs: a policy flies one noise seed of a scenario, giving one row.

The local process pool (:mod:`agents.benchmark.runner`) and Ray (:mod:`agents.benchmark.ray_backend`) call the same
:func:`run_job`, so the rows are the same whichever runs them. A row is :func:`agents.benchmark.metrics.episode_metrics`
plus what was flown: ``env_config`` (the scenario with the policy's ``policy_env`` on top), ``policy_env``,
``policy_source`` (``baseline``, an agent's path — a released agent's relative to the package, ``agents/released/ppo``
— or a user policy's ``module:Class`` / ``file.py:Class`` / object type) and, for an agent or a user policy from a
file, ``policy_sha256`` (of the files that define it).
"""
from __future__ import annotations

import hashlib
import numbers
import sys
from pathlib import Path
from typing import Any, Sequence

from geosk_env.config import GeoSKConfig

from .episodes import run_episode
from .metrics import episode_metrics
from .policyref import PolicyRef, policy_ref
from .registry import resolve_policy


def trace_file_name(name: str, seed: int) -> str:
    """The trace file of a (policy, seed) run in ``traces/`` (path separators and colons of a name become ``_``)."""
    safe = name.replace("/", "_").replace("\\", "_").replace(":", "_")
    return f"{safe}_seed{seed}.npz"


MAX_SEED = 2**32 - 1  # Gymnasium's and NumPy's seed range (SB3's too)
MAX_SEEDS = 10_000    # bounded: "0-4000000000" would allocate billions of jobs


def check_seeds(seeds: Sequence[Any]) -> list[int]:
    """The noise seeds as ints; ValueError naming one that is not an integer in [0, 2**32 - 1], or too many."""
    out = []
    for s in seeds:
        integral = isinstance(s, numbers.Integral) or (isinstance(s, float) and s.is_integer())
        if isinstance(s, bool) or not integral:
            raise ValueError(f"a seed must be an integer, got {s!r}")
        if not 0 <= int(s) <= MAX_SEED:
            raise ValueError(f"seed {int(s)} is outside [0, {MAX_SEED}] (Gymnasium's seed range)")
        out.append(int(s))
    if not out:
        raise ValueError("no seeds given")
    if len(out) > MAX_SEEDS:
        raise ValueError(f"{len(out)} seeds; at most {MAX_SEEDS}")
    return out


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


def display_source(source: str) -> str:
    """``source`` as a report records it: a path inside the installed package relative to its root (so that a
    committed report names ``agents/released/ppo``, not the machine's checkout), anything else as given."""
    if source == "baseline" or ":" in source or source.startswith("python object"):
        return source
    root = Path(__file__).resolve().parents[2]  # the folder holding the ``agents`` package
    try:
        return Path(source).resolve().relative_to(root).as_posix()
    except ValueError:
        return source


def agent_files_sha256(source: str | Path) -> dict[str, str]:
    """SHA-256 of every file a trained agent's ``source`` (run folder or ``.zip``) loads (``which="auto"``): the
    model, its observation normalizer and the run's ``config.yaml`` (which rebuilds the pipeline): what flew."""
    from ..rl.policy import find_model, normalizer_path  # torch and SB3: only for an agent

    model_path, run_dir = find_model(Path(source), "auto")
    files = [model_path, normalizer_path(model_path, run_dir), run_dir / "config.yaml"]
    return {f.name: hashlib.sha256(f.read_bytes()).hexdigest() for f in files if f is not None and f.is_file()}


def run_job(policy: PolicyRef | str, seed: int, base_dict: dict[str, Any], trace_dir: str | None,
            verbose: bool) -> dict[str, Any]:
    """One episode of ``policy`` on the scenario ``base_dict`` (``GeoSKConfig.to_dict()``) from env seed ``seed``:
    its row (module docstring); the trace into ``trace_dir`` when given."""
    ref = policy_ref(policy)
    base = GeoSKConfig.from_dict(base_dict)
    r = resolve_policy(ref, base)
    cfg = r.env_config

    def progress(day: float) -> None:
        if verbose:
            print(f"  [{ref.name} seed {seed}] day {day:.0f}/{cfg.episode_days:.0f}", file=sys.stderr, flush=True)

    trace = run_episode(r.policy, cfg, seed, name=ref.name, progress=progress)
    row = episode_metrics(trace)
    row["env_config"] = cfg.to_dict()
    row["policy_env"] = dict(r.policy_env)
    row["policy_source"] = display_source(r.source)
    if ref.kind == "name" and r.source != "baseline":  # which weights flew: checkable against the released files
        row["policy_sha256"] = agent_files_sha256(r.source)
    elif r.sha256:
        row["policy_sha256"] = dict(r.sha256)
    if trace_dir is not None:
        trace.save(Path(trace_dir) / trace_file_name(ref.name, seed))
    return row
