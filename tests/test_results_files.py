"""The results model (agents/benchmark/results.py) read from synthetic suite and single-scenario folders: yardsticks,
per-run ratios and completeness, the leaderboard rows, filters, and the JSON round trip. Expected values are
computed by hand from the documents (exact binary fractions)."""
from __future__ import annotations

import json

import pytest

from agents.benchmark.results import (BenchmarkResult, LeaderboardRow, RunResult, Stat, Yardstick, scenario_result)


def _run(policy, seed, dv, days=10.0, viol=0, **kw):
    return {"policy": policy, "seed": seed, "dv_mps_per_year": dv, "max_abs_lon_err_deg": 0.02,
            "max_abs_lat_err_deg": 0.03, "time_outside_window_frac": 0.0, "violations": viol, "days": days, **kw}


def _doc(runs, ideal=50.0, bound=40.0, seeds=(0,), days=10.0, **sc):
    ideal_dv = {"total_mps_per_year": ideal, "physical_limit": {"total_mps_per_year": 45.0,
                                                                "episode_bound_mps_per_year": bound}}
    return {"runs": runs, "ideal_dv": ideal_dv,
            "scenario": {"seeds": list(seeds), "days": days, "config": {"control_interval_s": 1800.0}, **sc}}


def test_yardstick_from_records():
    y = Yardstick.from_record(_doc([])["ideal_dv"], 10)
    assert y == Yardstick(10.0, 50.0, 45.0, 40.0) and isinstance(y.days, float)
    assert Yardstick.from_record(None, 3) == Yardstick(3.0, None, None, None)
    assert Yardstick.from_record({"physical_limit": {"episode_bound_mps_per_year": 0.0}}, 1).episode_bound_mps_per_year is None
    assert Yardstick.from_record({"total_mps_per_year": 7, "physical_limit": None}, 1) == Yardstick(1.0, 7.0, None, None)


def test_runs_of_a_scenario():
    dt_days = 1800.0 / 86400.0
    doc = _doc([_run("a", 0, 40.0, policy_source="baseline"), _run("a", 1, 60.0, days=10.0 - dt_days - 1e-9),
                _run("b", 0, 20.0, days=10.0 - dt_days - 1e-6, viol=3)], seeds=(0, 1), command="evaluate.py x")
    s = scenario_result("sc", doc, "/f")
    assert (s.name, s.days, s.seeds, s.command, s.folder) == ("sc", 10.0, (0, 1), "evaluate.py x", "/f")
    a0, a1, b0 = s.runs
    assert a0 == RunResult("a", "sc", 0, 10.0, True, 40.0, 0.8, 1.0, 0.02, 0.03, 0, 0.0, "baseline")
    assert a0.metrics["policy_source"] == "baseline" and a0.metrics["dv_mps_per_year"] == 40.0
    assert a1.complete and a1.dv_over_ideal == 1.2 and a1.dv_over_bound == 1.5 and a1.policy_source == ""
    assert not b0.complete and b0.violations == 3 and b0.dv_over_bound == 0.5
    none = scenario_result("sc", {**doc, "ideal_dv": None}, "/f")
    assert none.runs[0].dv_over_ideal is None and none.runs[0].dv_over_bound is None
    assert scenario_result("sc", {"runs": [], "scenario": {"seeds": [0], "days": 2}}, "").command == ""


def test_stats_and_rows():
    assert Stat.of(None) is None and Stat.of({}) is None
    assert Stat.of({"mean": 1, "min": 0, "max": 2}) == Stat(1.0, 0.0, 2.0)
    e = {"rank": 2, "policy": "p", "status": "ranked", "dv_over_ideal": {"mean": 1, "min": 1, "max": 1},
         "dv_over_bound": {"mean": 1.5, "min": 1.25, "max": 2}, "dv_mps_per_year": {"mean": 3, "min": 2, "max": 4},
         "max_window_err_deg": {"mean": 0.1, "min": 0.1, "max": 0.1}, "violations": {"total": 5, "max": 4}}
    r = LeaderboardRow.from_entry(e)
    assert r == LeaderboardRow(2, "p", "ranked", Stat(1, 1, 1), Stat(1.5, 1.25, 2), Stat(3, 2, 4), Stat(0.1, 0.1, 0.1),
                               5)
    assert LeaderboardRow.from_entry({"policy": "q", "status": "x", "violations": {"total": 0}}).rank is None


def _suite_folder(tmp_path):
    rec = {"suite": "test", "seeds": [0], "policies": ["a", "b"], "source": "suites.yaml",
           "scenarios": [{"name": "s1", "days": 10.0}, {"name": "s2", "days": 10.0}], "done": ["s1"],
           "command": "evaluate.py --suite test --seeds 0"}
    (tmp_path / "suite.json").write_text(json.dumps(rec))
    for name, dv in (("s1", 40.0), ("s2", 1.0)):     # s2 is an older run's folder (not in done)
        (tmp_path / name).mkdir()
        (tmp_path / name / "metrics.json").write_text(json.dumps(_doc([_run("a", 0, dv), _run("b", 0, 2 * dv)])))
    return tmp_path


def test_a_suite_folder(tmp_path):
    res = BenchmarkResult.from_folder(_suite_folder(tmp_path))
    assert res.suite == "test" and not res.benchmark_result and res.label == "not a benchmark result: seed 0"
    assert res.seeds == (0,) and res.folder == str(tmp_path) and res.command == "evaluate.py --suite test --seeds 0"
    assert [s.name for s in res.scenarios] == ["s1"]           # the unfinished scenario's folder is not read
    assert res.scenarios[0].folder == str(tmp_path / "s1")
    assert [(r.policy, r.rank, r.status) for r in res.leaderboard] == [("a", 1, "ranked"), ("b", 2, "ranked")]
    assert res.row("b").dv_over_ideal == Stat(1.6, 1.6, 1.6)
    assert [r.seed for r in res.runs()] == [0, 0] and [r.policy for r in res.runs("b")] == ["b"]
    assert res.runs(scenario="s2") == [] and res.runs("a", "s1")[0].dv_mps_per_year == 40.0
    with pytest.raises(KeyError, match=r"no policy 'c' on the leaderboard; it has \['a', 'b'\]"):
        res.row("c")
    again = BenchmarkResult.from_json(res.to_json())
    assert again == res and again.scenarios[0].runs[0].metrics == res.scenarios[0].runs[0].metrics
    assert json.loads(res.to_json(indent=None)) == json.loads(json.dumps(res.to_dict()))
    assert "\n" in res.to_json() and "\n" not in res.to_json(indent=None)


def test_a_single_scenario_folder(tmp_path):
    (tmp_path / "metrics.json").write_text(json.dumps(_doc([_run("a", 0, 40.0), _run("a", 1, 50.0)], seeds=(0, 1),
                                                           days=2.0, command="evaluate.py --days 2")))
    res = BenchmarkResult.from_folder(tmp_path)
    assert res.suite is None and res.benchmark_result is False
    assert res.label == ("not a benchmark result: one scenario, not a suite (the benchmark: evaluate.py --suite "
                         "test), 2 days, seeds 0,1")
    assert res.command == "evaluate.py --days 2" and res.seeds == (0, 1)
    assert [s.name for s in res.scenarios] == ["scenario"] and res.scenarios[0].folder == str(tmp_path)
    assert res.row("a").dv_over_ideal == Stat(0.9, 0.8, 1.0) and res.row("a").rank == 1
    # a label recorded in the document is kept; no ideal: no leaderboard
    doc = _doc([_run("a", 0, 40.0)], days=2.0, label="mine")
    doc["ideal_dv"] = None
    (tmp_path / "metrics.json").write_text(json.dumps(doc))
    res = BenchmarkResult.from_folder(str(tmp_path))
    assert res.label == "mine" and res.leaderboard == () and res.command == ""
    assert res.runs()[0].dv_over_ideal is None
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(FileNotFoundError, match=r"^no metrics.json nor suite.json in .*empty$"):
        BenchmarkResult.from_folder(empty)


def test_from_dict_without_a_command():
    d = {"suite": None, "benchmark_result": 0, "label": "x", "seeds": [1], "scenarios": [], "leaderboard": [
        {"rank": None, "policy": "p", "status": "s", "dv_over_ideal": None, "dv_over_bound": {"mean": 1, "min": 1,
         "max": 1}, "dv_mps_per_year": None, "max_window_err_deg": None, "violations": "2"}], "folder": "f"}
    r = BenchmarkResult.from_dict(d)
    assert r.command == "" and r.benchmark_result is False and r.seeds == (1,)
    assert r.leaderboard[0] == LeaderboardRow(None, "p", "s", None, Stat(1, 1, 1), None, None, 2)
