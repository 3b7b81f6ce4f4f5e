"""The Ray backend of ``evaluate.py --backend ray [--address ...]``: the (policy, seed) jobs as Ray tasks.

The contract is that of the local process pool in :mod:`agents.benchmark.runner`: the same job function
(:func:`agents.benchmark.jobs.run_job`: one episode on the same scenario, the same env seed), so the same metrics rows; only where the
episodes run differs. Each task reserves one CPU and runs single-threaded (``OMP_NUM_THREADS=1``, as the pool's
worker initializer: the env is sequential and several multi-threaded torch processes oversubscribe the cores).

Locally (no ``address``) Ray starts on ``workers`` CPUs without its dashboard. On a cluster (``--address auto`` or
``ray://HOST:10001``) every node needs geosk installed (``pip install "geosk[ray]"``) and ``--out`` should be on
storage the nodes share if traces are written (each task writes its own trace file).
"""
from __future__ import annotations

import os
import sys
from typing import Any, Iterator

from ..rl.tune import check_address
from .jobs import run_job
from .policyref import PolicyRef


def run_jobs_ray(jobs: list[tuple[PolicyRef, int]], base_dict: dict[str, Any], trace_dir: str | None, verbose: bool,
                 workers: int = 1, address: str | None = None
                 ) -> Iterator[tuple[tuple[PolicyRef, int], dict[str, Any]]]:
    """Yield ``((policy, seed), row)`` as the jobs finish on Ray (any order; the caller orders them).

    ConnectionError (naming the address) if ``address`` does not answer; a job's exception is re-raised here."""
    import ray  # the ray extra: only when this backend is asked for

    if not ray.is_initialized():
        check_address(address)
        env = {"env_vars": {"OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}}
        if address is None:
            ray.init(num_cpus=max(1, workers), include_dashboard=False, configure_logging=False,
                     runtime_env=env, log_to_driver=verbose)
        else:
            ray.init(address=address, runtime_env=env, log_to_driver=verbose)
    task = ray.remote(num_cpus=1, max_retries=0)(_single_threaded_job)
    pending = {task.remote(n, s, base_dict, trace_dir, verbose): (n, s) for n, s in jobs}
    while pending:
        ready, _ = ray.wait(list(pending), num_returns=1)
        for ref in ready:
            key = pending.pop(ref)
            yield key, ray.get(ref)


def _single_threaded_job(ref: PolicyRef, seed: int, base_dict: dict[str, Any], trace_dir: str | None,
                         verbose: bool) -> dict[str, Any]:
    # as runner._worker_init, without its SIGINT handler (Ray stops its own workers on Ctrl-C)
    for var in ("OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ[var] = "1"
    if "torch" in sys.modules:
        sys.modules["torch"].set_num_threads(1)
    return run_job(ref, seed, base_dict, trace_dir, verbose)
