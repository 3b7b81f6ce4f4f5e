"""The engine's Python part (geosk_env/engine.py: Engine, real_array): messages naming the bad value, the info keys,
the random start epoch on whole control intervals, and the thread partition of a batch (docs/reliability.md,
"Mutation testing"). Two-body, a few steps: a second or two."""
from __future__ import annotations

import numpy as np
import pytest

from geosk_env.config import GeoSKConfig
from geosk_env.engine import Engine, real_array

CFG = dict(episode_days=0.5, force_model="two-body", terminate_on_exit=False)


def test_engine_messages_name_the_value():
    cfg = GeoSKConfig(**CFG)
    with pytest.raises(ValueError, match=r"^number of satellites must be >= 1, got 0$"):
        Engine(cfg, 0)
    eng = Engine(cfg, 2)
    with pytest.raises(ValueError, match=r"^actions must have shape \(2, 3\) for 2 satellite\(s\), got \(3,\)$"):
        eng.check_actions(np.zeros(3))
    with pytest.raises(ValueError, match=r"^actions must hold real numbers, got dtype <U1"):
        eng.check_actions(np.array([["a"] * 3] * 2))
    with pytest.raises(ValueError, match=r"^action must hold real numbers"):
        real_array("x")
    assert real_array([True, 2]).dtype == np.float64


def test_reset_and_step_info_times_and_counts():
    """Start epochs with ``epoch_range_days`` are whole control intervals in [0, range]; the info's ``t_s`` is the
    propagator time (start + k·Δt) and ``rhs_calls`` counts the equations-of-motion evaluations of the step."""
    cfg = GeoSKConfig(**CFG, epoch_range_days=2.0)
    eng = Engine(cfg, 3)
    rng = np.random.default_rng(5)
    for i in range(3):
        eng.reset_one(i, rng)
    obs, info = eng.observe(np.arange(3))
    starts = info["t_s"]
    assert np.array_equal(starts, info["epoch_offset_s"])
    assert np.all(starts % cfg.control_interval_s == 0.0) and np.all((0.0 <= starts) & (starts <= 2.0 * 86400.0))
    assert len(set(starts.tolist())) > 1  # drawn, not fixed
    res = eng.step(np.zeros((3, 3)), [rng] * 3)
    info = res.info if hasattr(res, "info") else res[4]
    assert np.allclose(info["t_s"], starts + cfg.control_interval_s)
    assert np.all(info["rhs_calls"] >= 12)


def test_threads_partition_the_batch():
    """n_threads = 2 and 3 over a batch of 5: every satellite stepped exactly once, as with one thread."""
    cfg = GeoSKConfig(**CFG)
    acts = np.array([[0.3, -0.2, 0.1], [0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.5, 0.5], [-0.4, 0.0, 0.9]])
    states = {}
    for nt in (1, 2, 3):
        eng = Engine(cfg, 5, n_threads=nt)
        assert eng.n_threads == nt
        for i in range(5):
            eng.reset_one(i, np.random.default_rng(i))
        for _ in range(2):
            eng.step(acts, [np.random.default_rng(9)] * 5)
        states[nt] = eng.state.copy()
    assert np.array_equal(states[2], states[1]) and np.array_equal(states[3], states[1])
