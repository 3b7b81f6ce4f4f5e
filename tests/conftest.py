"""Test-run order: the long tests first, so that the two xdist workers do not end on a tail of them (the order of
collection puts the trainings, the Ray sweeps and the wheel build last). Only the order changes."""
from __future__ import annotations

import os

# evaluate.py's worker pool by default 1 process in the tests (agents/benchmark/runner.py default_workers): each
# spawned worker imports the stack anew (a few seconds of CPU), which doubled a short evaluation's CPU time beside the
# other xdist worker; the tests of the pool itself pass --workers 2
os.environ.setdefault("GEOSK_WORKERS", "1")

# files whose tests train agents, start Ray or build a wheel (tens of seconds to minutes each)
HEAVY_FILES = ("test_tune.py", "test_wheel.py", "test_train.py", "test_ray_eval.py", "test_rl_smooth_sac.py",
               "test_rl_age.py", "test_rl_act.py", "test_rl_smooth.py", "test_rl_ivec.py", "test_examples.py",
               "test_rllib.py", "test_integrity.py", "test_suites.py", "test_benchmark_api.py", "test_evaluate.py",
               "test_docs.py")


def pytest_collection_modifyitems(session, config, items):
    rank = {name: i for i, name in enumerate(HEAVY_FILES)}
    items.sort(key=lambda it: rank.get(it.path.name, len(HEAVY_FILES)))  # stable: the rest keep their order
