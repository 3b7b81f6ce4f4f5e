"""A learned result as a recipe over training seeds: the statistics of :mod:`agents.benchmark.stats` over every run
of every network trained by one recipe, with each seed's window errors beside them.

A *recipe* is a training config and its training seeds; each seed's network is evaluated as one policy of a suite
run (``evaluate.py --suite test --policy runs/ppo-s0,runs/ppo-s1,...``), and :func:`recipe_stats` pools them: the
tasks are the scenarios, the runs of a task are seeds × noise seeds. A classical policy is a recipe of one member
(its runs: the noise seeds). The scores are ΔV / ideal and ΔV / episode bound (lower is better); only complete runs
(the whole span flown) are scores, and a recipe with an incomplete run says so (``complete`` false).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

from .results import BenchmarkResult, RunResult
from .stats import probability_of_improvement, stratified_bootstrap


@dataclass(frozen=True)
class Interval:
    """A point estimate and its 95 % stratified-bootstrap percentile interval."""

    point: float
    low: float
    high: float


@dataclass(frozen=True)
class SeedSummary:
    """One member (a training seed's network) over the suite: its worst errors and its violations."""

    policy: str
    n_runs: int
    complete: bool
    dv_over_ideal_mean: float
    max_abs_lon_err_deg: float
    max_abs_lat_err_deg: float
    violations: int


@dataclass(frozen=True)
class RecipeStats:
    name: str
    members: tuple[str, ...]
    n_scenarios: int
    n_runs: int
    complete: bool                      # every run of every member flew its whole span
    dv_over_ideal_iqm: Interval
    dv_over_ideal_mean: Interval
    dv_over_ideal_median: Interval
    dv_over_bound_iqm: Interval | None  # None without an episode bound
    seeds: tuple[SeedSummary, ...]
    violations: int                     # over every run of every member
    worst_lon_err_deg: float
    worst_lat_err_deg: float

    @property
    def any_seed_left_window(self) -> bool:
        return any(s.violations > 0 for s in self.seeds)


def _runs(result: BenchmarkResult, members: Sequence[str]) -> list[RunResult]:
    have = {r.policy for r in result.runs()}
    missing = [m for m in members if m not in have]
    if not members or missing:
        raise ValueError(f"recipe members {missing or list(members)} have no runs in {result.folder} "
                         f"(policies there: {sorted(have)})")
    return [r for r in result.runs() if r.policy in members]


def _scores(runs: Sequence[RunResult], key: str) -> dict[str, list[float]]:
    out: dict[str, list[float]] = {}
    for r in runs:
        v = getattr(r, key)
        if r.complete and v is not None:
            out.setdefault(r.scenario, []).append(float(v))
    return out


def _interval(scores: dict[str, list[float]], statistic: str, reps: int, seed: int) -> Interval:
    return Interval(*stratified_bootstrap(scores, statistic, reps=reps, seed=seed))


def recipe_stats(result: BenchmarkResult, name: str, members: Sequence[str], reps: int = 2000,
                 seed: int = 0) -> RecipeStats:
    """The recipe ``name`` made of the policies ``members`` of ``result`` (module docstring)."""
    runs = _runs(result, members)
    ideal = _scores(runs, "dv_over_ideal")
    if not ideal:
        raise ValueError(f"recipe {name!r}: no complete run with an ideal ΔV")
    bound = _scores(runs, "dv_over_bound")
    seeds = []
    for m in members:
        mine = [r for r in runs if r.policy == m]
        done = [r.dv_over_ideal for r in mine if r.complete and r.dv_over_ideal is not None]
        seeds.append(SeedSummary(m, len(mine), all(r.complete for r in mine),
                                 sum(done) / len(done) if done else float("nan"),
                                 max(r.max_abs_lon_err_deg for r in mine), max(r.max_abs_lat_err_deg for r in mine),
                                 sum(r.violations for r in mine)))
    return RecipeStats(
        name, tuple(members), len({r.scenario for r in runs}), len(runs), all(r.complete for r in runs),
        _interval(ideal, "iqm", reps, seed), _interval(ideal, "mean", reps, seed),
        _interval(ideal, "median", reps, seed), _interval(bound, "iqm", reps, seed) if bound else None,
        tuple(seeds), sum(r.violations for r in runs), max(r.max_abs_lon_err_deg for r in runs),
        max(r.max_abs_lat_err_deg for r in runs))


def improvement(result: BenchmarkResult, x: Sequence[str], y: Sequence[str]) -> float:
    """P(a run of recipe ``x`` spends less ΔV / ideal than a run of ``y``), averaged over the scenarios both flew."""
    return probability_of_improvement(_scores(_runs(result, x), "dv_over_ideal"),
                                      _scores(_runs(result, y), "dv_over_ideal"))

