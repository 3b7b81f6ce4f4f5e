"""What counts as a benchmark result (agents/benchmark/protocol.py): the label of a suite record and of a
single-scenario evaluation, each reason on its own and together, with the exact wording every report carries."""
from __future__ import annotations

import pytest

from agents.benchmark.protocol import NOT_BENCHMARK, PROTOCOL_SEEDS, scenario_label, suite_label


def _rec(**kw):
    rec = {"suite": "test", "source": "suites.yaml", "shipped": True, "seeds": [0, 1, 2],
           "scenarios": [{"name": "a", "days": 365.0}, {"name": "b", "days": 365.0}]}
    rec.update(kw)
    return rec


def test_the_benchmark_itself():
    assert PROTOCOL_SEEDS == (0, 1, 2) and NOT_BENCHMARK == "not a benchmark result"
    assert suite_label(_rec()) == (True, "")
    assert suite_label(_rec(seeds=[3, 2, 1, 0])) == (True, "")          # more seeds are fine
    assert suite_label(_rec(days=365.0)) == (True, "")                    # at every scenario's own length
    assert suite_label(_rec(days=30.0, scenarios=[{"name": "a", "days": 30.0, "own_days": 30.0}])) == (True, "")


@pytest.mark.parametrize("kw, why", [
    (dict(source="my/suite.yaml"), "a user suite (my/suite.yaml)"),
    (dict(shipped=False), "scenario files that are not the benchmark's"),
    (dict(suite="scenarios", source=""), "named scenarios, not a suite"),
    (dict(suite="scenarios"), "named scenarios, not a suite"),
    (dict(source=""), "named scenarios, not a suite"),
    (dict(days=2.0), "2 days"),
    (dict(days=1.0), "1 day"),
    (dict(days=0.5), "0.5 days"),
    (dict(seeds=[0]), "seed 0"),
    (dict(seeds=[0, 1]), "seeds 0,1"),
    (dict(seeds=[]), "no seeds"),
])
def test_each_reason(kw, why):
    ok, label = suite_label(_rec(**kw))
    assert not ok and label == f"not a benchmark result: {why}"


def test_reasons_together_and_records_without_a_source():
    ok, label = suite_label(_rec(source="u.yaml", days=2.0, seeds=[5]))
    assert not ok and label == "not a benchmark result: a user suite (u.yaml), 2 days, seed 5"
    # the scenarios' own lengths (own_days, else days) must all equal the run's
    mixed = [{"name": "a", "days": 2.0, "own_days": 365.0}, {"name": "b", "days": 2.0, "own_days": 30.0}]
    assert suite_label(_rec(days=365.0, scenarios=mixed)) == (False, "not a benchmark result: 365 days")
    assert suite_label(_rec(days=2.0, scenarios=[{"name": "a"}])) == (False, "not a benchmark result: 2 days")
    # own_days is the scenario's own length (days: the length flown); a scenario without either counts as 0 days
    flown_short = [{"name": "a", "days": 2.0, "own_days": 365.0}]
    assert suite_label(_rec(days=365.0, scenarios=flown_short)) == (True, "")
    assert suite_label(_rec(days=1.0, scenarios=[{"name": "a"}])) == (False, "not a benchmark result: 1 day")
    rec = _rec(days=365.0)
    del rec["scenarios"]
    assert suite_label(rec) == (False, "not a benchmark result: 365 days")
    # records written before the source was recorded: by the suite's name
    old = {"seeds": [0, 1, 2], "scenarios": []}
    for name in ("train", "validation", "test"):
        assert suite_label({**old, "suite": name}) == (True, "")
    assert suite_label({**old, "suite": "scenarios"}) == (False, "not a benchmark result: named scenarios, not a suite")
    assert suite_label({**old, "suite": "mine"}) == (False, "not a benchmark result: a user suite (a suite file)")
    assert suite_label({"suite": "test"}) == (False, "not a benchmark result: no seeds")


def test_single_scenario_label():
    one = "one scenario, not a suite (the benchmark: evaluate.py --suite test)"
    assert scenario_label(365.0, [0, 1, 2]) == f"not a benchmark result: {one}"
    assert scenario_label(2.0, [0]) == f"not a benchmark result: {one}, 2 days, seed 0"
    assert scenario_label(1.0, [2, 1, 0]) == f"not a benchmark result: {one}, 1 day"
    assert scenario_label(30.0, [0, 1, 2], full_days=30.0) == f"not a benchmark result: {one}"
    assert scenario_label(365.0, [0, 1]) == f"not a benchmark result: {one}, seeds 0,1"
