"""agents.benchmark.stats against hand-computed values on tiny fixed samples."""
from __future__ import annotations

import numpy as np
import pytest

from agents.benchmark.stats import (aggregate, iqm, performance_profile, probability_of_improvement,
                                    stratified_bootstrap)


@pytest.mark.parametrize("x, expected", [
    ([1, 2, 3, 4, 5, 6, 7, 8], 4.5),   # the middle half: 3, 4, 5, 6
    ([4, 1, 3, 2], 2.5),               # 2, 3 (order does not matter)
    ([1, 2, 3, 4, 100], 3.0),          # floor(0.25·5) = 1 cut at each end: 2, 3, 4 — the outlier is gone
    ([7.0], 7.0),
])
def test_iqm_by_hand(x, expected):
    assert iqm(x) == pytest.approx(expected, abs=1e-15)


def test_aggregate_pools_every_run_of_every_task():
    scores = {"a": [1, 2, 3, 4], "b": [5, 6, 7, 8]}
    assert aggregate(scores, "iqm") == pytest.approx(4.5)
    assert aggregate(scores, "mean") == pytest.approx(4.5)
    assert aggregate(scores, "median") == pytest.approx(4.5)
    assert aggregate({"a": [1, 1, 1, 9]}, "mean") == pytest.approx(3.0)


def test_bootstrap_of_a_constant_is_that_constant():
    assert stratified_bootstrap({"a": [1.2, 1.2, 1.2], "b": [1.2]}, "iqm", reps=50) == (1.2, 1.2, 1.2)


def test_bootstrap_is_stratified_by_task():
    """Tasks A = [0, 0], B = [1, 1]: every stratified resample keeps two runs of each, so its mean is exactly 0.5 (a
    pooled resample of the four runs would range over 0 … 1)."""
    point, lo, hi = stratified_bootstrap({"A": [0.0, 0.0], "B": [1.0, 1.0]}, "mean", reps=500)
    assert point == lo == hi == 0.5


def test_bootstrap_percentiles_by_hand():
    """One task [0, 1], the mean: a resample's mean is 0, 0.5 or 1 with probability 1/4, 1/2, 1/4, so the 95 %
    percentile interval is [0, 1] and the 40 % interval (30th–70th percentile) is [0.5, 0.5]."""
    assert stratified_bootstrap({"t": [0.0, 1.0]}, "mean", reps=4000, seed=1) == (0.5, 0.0, 1.0)
    assert stratified_bootstrap({"t": [0.0, 1.0]}, "mean", reps=4000, confidence=0.4, seed=1)[1:] == (0.5, 0.5)


def test_bootstrap_is_reproducible_and_covers_the_point():
    rng = np.random.default_rng(3)
    scores = {f"s{i}": rng.normal(1.1, 0.02, 15) for i in range(6)}
    a, b = stratified_bootstrap(scores, reps=300, seed=7), stratified_bootstrap(scores, reps=300, seed=7)
    assert a == b and a[1] < a[0] < a[2]


def test_probability_of_improvement_by_hand():
    """X = [1, 2], Y = [2, 3]: of the four pairs X is lower in three and ties in one, P = 3.5 / 4; averaged over a
    second task where X always loses (P = 0)."""
    assert probability_of_improvement({"t": [1, 2]}, {"t": [2, 3]}) == pytest.approx(0.875)
    assert probability_of_improvement({"t": [1, 2], "u": [5, 6]}, {"t": [2, 3], "u": [1, 2]}) == pytest.approx(0.4375)
    assert probability_of_improvement({"t": [1.0]}, {"t": [1.0]}) == pytest.approx(0.5)


def test_performance_profile_by_hand():
    prof = performance_profile({"a": [1.0, 1.1], "b": [1.2, 1.5]}, [0.9, 1.0, 1.15, 2.0])
    assert prof.tolist() == [0.0, 0.25, 0.5, 1.0]


@pytest.mark.parametrize("call, msg", [
    (lambda: aggregate({}), "no tasks: scores must map at least one task to its runs"),
    (lambda: aggregate({"a": [1.0, float("nan")]}), "task 'a': scores must be finite and at least one, got [1.0, nan]"),
    (lambda: aggregate({"a": []}), "task 'a': scores must be finite and at least one, got []"),
    (lambda: aggregate({"a": [1.0]}, "mode"), "unknown statistic 'mode'; valid: ['iqm', 'mean', 'median']"),
    (lambda: stratified_bootstrap({"a": [1.0]}, "mode"), "unknown statistic 'mode'; valid: ['iqm', 'mean', 'median']"),
    (lambda: stratified_bootstrap({"a": [1.0]}, confidence=1.0), "confidence must be in (0, 1), got 1.0"),
    (lambda: stratified_bootstrap({"a": [1.0]}, confidence=0.0), "confidence must be in (0, 1), got 0.0"),
    (lambda: stratified_bootstrap({"a": [1.0]}, reps=0), "reps must be at least 1, got 0"),
    (lambda: probability_of_improvement({"a": [1.0]}, {"b": [1.0]}), "X and Y share no task"),
])
def test_bad_input_is_named(call, msg):
    with pytest.raises(ValueError) as exc:
        call()
    assert str(exc.value) == msg


def test_bootstrap_is_the_percentile_interval_of_per_task_resamples():
    """Against the definition written out, one resample at a time: resample i draws every task's runs with
    replacement from that task (row i of numpy's integers(0, n, (reps, n)) drawn task by task), the statistic of the
    pooled draw; the interval is the 2.5th and 97.5th percentile of the resampled statistics. Ten distinct runs make
    those percentiles differ from any nearby ones."""
    from scipy import stats as sps

    scores = {"a": np.arange(10.0), "b": np.arange(10.0, 16.0) ** 1.5}
    for statistic, f in (("iqm", lambda x: sps.trim_mean(x, 0.25)), ("mean", np.mean), ("median", np.median)):
        rng = np.random.default_rng(5)
        idx = [rng.integers(0, t.size, (500, t.size)) for t in scores.values()]
        draws = [f(np.concatenate([t[ix[i]] for t, ix in zip(scores.values(), idx)])) for i in range(500)]
        point, lo, hi = stratified_bootstrap(scores, statistic, reps=500, seed=5)
        assert point == pytest.approx(f(np.concatenate(list(scores.values()))), abs=1e-12)
        assert (lo, hi) == pytest.approx(tuple(np.percentile(draws, [2.5, 97.5])), abs=1e-12), statistic
        assert stratified_bootstrap(scores, statistic, reps=500, seed=5, confidence=0.9)[1:] == pytest.approx(
            tuple(np.percentile(draws, [5.0, 95.0])), abs=1e-12)


def test_against_brute_force_definitions():
    """The IQM as the mean of the sorted middle half (n divisible by 4) and the probability of improvement as a count
    over every pair, on random samples with ties."""
    rng = np.random.default_rng(11)
    for _ in range(20):
        x = rng.integers(0, 6, size=4 * rng.integers(1, 6)).astype(float)
        n = x.size
        assert iqm(x) == pytest.approx(np.sort(x)[n // 4: n - n // 4].mean(), abs=1e-12)
        a, b = rng.integers(0, 5, size=rng.integers(1, 7)), rng.integers(0, 5, size=rng.integers(1, 7))
        pairs = np.mean([(ai < bj) + 0.5 * (ai == bj) for ai in a for bj in b])
        assert probability_of_improvement({"t": a}, {"t": b}) == pytest.approx(pairs, abs=1e-12)


def test_bootstrap_defaults_and_the_smallest_resample_count():
    scores = {"a": np.linspace(1.0, 2.0, 11) ** 1.3, "b": np.linspace(3.0, 4.0, 7) ** 0.7}  # distinct values
    default = stratified_bootstrap(scores)
    assert default == stratified_bootstrap(scores, "iqm", reps=2000, confidence=0.95, seed=0)
    assert default != stratified_bootstrap(scores, "iqm", reps=2001) != stratified_bootstrap(scores, "iqm", seed=1)
    scores = {"a": [1.0, 2.0, 4.0], "b": [3.0, 5.0]}
    point, lo, hi = stratified_bootstrap(scores, "mean", reps=1)  # one resample: the interval is that resample
    assert lo == hi and point == pytest.approx(3.0)


def test_profile_grid_spans_every_run():
    """The figure's τ grid starts below the smallest ratio and ends beyond the largest, so every profile runs from 0
    to 1 on it (a policy at 3× the ideal is not cut off)."""
    from agents.benchmark.recipe_pages import TAU_STEP, profile_taus

    runs = {"a": [0.97, 1.02], "b": [1.4, 3.01]}
    taus = profile_taus([x for v in runs.values() for x in v])
    assert taus[0] == pytest.approx(0.95 - TAU_STEP) and taus[-1] == pytest.approx(3.05 + TAU_STEP)
    prof = performance_profile(runs, taus)
    assert prof[0] == 0.0 and prof[-1] == 1.0
    assert profile_taus([float("nan")])[0] == pytest.approx(0.9)  # no finite run: a default span
