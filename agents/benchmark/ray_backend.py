"""The Ray backend of ``evaluate.py --backend ray [--address ...]``: the evaluation's tasks as Ray tasks.

The contract is that of the local process pool in :mod:`agents.benchmark.runner`: the same tasks ``(key, function,
args)`` — one episode is :func:`agents.benchmark.jobs.run_job` on the same scenario and env seed, a scenario's
yardstick :func:`geosk_env.ops.limit.track_yardstick` — so the same rows; only where they run differs.
Each task reserves one CPU and runs single-threaded (``OMP_NUM_THREADS=1``, as the pool's worker initializer: the env
is sequential and several multi-threaded torch processes oversubscribe the cores).

Locally (no ``address``) Ray starts on ``workers`` CPUs without its dashboard. On a cluster (``--address auto`` or
``ray://HOST:10001``) every node needs geosk installed (``pip install "geosk[ray]"``), a user policy given as
``module:Class`` must import on every node, and ``--out`` should be on storage the nodes share if traces are written
(each task writes its own trace file).
"""
from __future__ import annotations

import os
import sys
from typing import Any, Callable, Iterator, Sequence

from ..rl.tune import check_address


def run_tasks_ray(tasks: Sequence[tuple[Any, Callable[..., Any], tuple]], workers: int = 1,
                  address: str | None = None, verbose: bool = False) -> Iterator[tuple[Any, Any]]:
    """Yield ``(key, function(*args))`` as the tasks finish on Ray (any order).

    ConnectionError (naming the address) if ``address`` does not answer; a task's exception is re-raised here."""
    import ray  # the ray extra: only when this backend is asked for

    if not ray.is_initialized():
        check_address(address)
        env = {"env_vars": {"OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}}
        if address is None:
            ray.init(num_cpus=max(1, workers), include_dashboard=False, configure_logging=False,
                     runtime_env=env, log_to_driver=verbose)
        else:
            ray.init(address=address, runtime_env=env, log_to_driver=verbose)
    remote = ray.remote(num_cpus=1, max_retries=0)(_single_threaded_call)
    pending = {remote.remote(fn, args): key for key, fn, args in tasks}
    while pending:
        ready, _ = ray.wait(list(pending), num_returns=1)
        for ref in ready:
            key = pending.pop(ref)
            try:
                value = ray.get(ref)
            except ray.exceptions.RayTaskError as exc:  # the task's own exception, as the process pool raises it
                cause = exc.as_instanceof_cause()
                raise (cause.cause if getattr(cause, "cause", None) is not None else cause) from None
            yield key, value


def _single_threaded_call(fn: Callable[..., Any], args: tuple) -> Any:
    # as runner._worker_init, without its SIGINT handler (Ray stops its own workers on Ctrl-C)
    for var in ("OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ[var] = "1"
    if "torch" in sys.modules:
        sys.modules["torch"].set_num_threads(1)
    return fn(*args)
