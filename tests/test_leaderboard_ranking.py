"""The leaderboard (agents/benchmark/leaderboard.py) on synthetic metrics documents: per-scenario statistics, the
suite aggregation (violations on several scenarios, an interrupted suite), and the ranking rule with its ties.

Every expected number is computed by hand from the documents below (means of two or three values with exact binary
fractions where it matters), so the comparisons are exact or to 1e-12 relative.
"""
from __future__ import annotations

import json

import pytest

from agents.benchmark import leaderboard
from agents.benchmark.leaderboard import (REFERENCES, aggregate, build_leaderboard, episode_bound_mps_per_year,
                                          ideal_mps_per_year, physical_limit_mps_per_year, rank, scenario_entries)


def _run(policy, seed, dv, lon=0.02, lat=0.03, out=0.0, viol=0, days=10.0):
    return {"policy": policy, "seed": seed, "dv_mps_per_year": dv, "max_abs_lon_err_deg": lon,
            "max_abs_lat_err_deg": lat, "time_outside_window_frac": out, "violations": viol, "days": days}


def _doc(runs, ideal=50.0, bound=40.0, seeds=(0, 1), days=10.0, dt=1800.0):
    ideal_dv = None if ideal is None else {"total_mps_per_year": ideal,
                                           "physical_limit": {"total_mps_per_year": 45.0,
                                                              "episode_bound_mps_per_year": bound}}
    return {"runs": runs, "ideal_dv": ideal_dv,
            "scenario": {"seeds": list(seeds), "days": days, "config": {"control_interval_s": dt}}}


def test_record_readers():
    assert ideal_mps_per_year(None) is None and ideal_mps_per_year({}) is None
    assert ideal_mps_per_year({"total_mps_per_year": None}) is None
    assert ideal_mps_per_year({"total_mps_per_year": 52}) == 52.0
    assert episode_bound_mps_per_year(None) is None
    assert episode_bound_mps_per_year({"physical_limit": {"episode_bound_mps_per_year": 0.0}}) is None
    assert episode_bound_mps_per_year({"physical_limit": 3.0}) is None
    assert episode_bound_mps_per_year({"physical_limit": {"episode_bound_mps_per_year": 41}}) == 41.0
    assert physical_limit_mps_per_year(None) is None and physical_limit_mps_per_year({"x": 1}) is None
    assert physical_limit_mps_per_year({"physical_limit_mps_per_year": 44, "physical_limit": 1.0}) == 44.0
    assert physical_limit_mps_per_year({"physical_limit_total_mps_per_year": 43}) == 43.0
    assert physical_limit_mps_per_year({"physical_limit": {"total_mps_per_year": 42}}) == 42.0
    assert physical_limit_mps_per_year({"physical_limit": {"total_mps_per_year": None}}) is None
    assert physical_limit_mps_per_year({"physical_limit": 41}) == 41.0


def test_scenario_entry_statistics():
    doc = _doc([_run("a", 1, 60.0, lon=0.05, lat=0.01, out=0.25, viol=2),
                _run("a", 0, 40.0, lon=0.02, lat=0.04, out=0.0, viol=1),
                _run("b", 0, 45.0), _run("b", 1, 55.0)])
    ents = scenario_entries(doc)
    assert [e["policy"] for e in ents] == ["a", "b"]     # first-appearance order
    a = ents[0]
    assert a["seeds"] == [0, 1] and a["n_runs"] == 2 and a["complete"] and a["not_run"] is None
    assert a["dv_mps_per_year"] == {"mean": 50.0, "min": 40.0, "max": 60.0}
    assert a["dv_over_ideal"] == {"mean": 1.0, "min": 0.8, "max": 1.2}
    assert a["dv_over_bound"] == {"mean": 1.25, "min": 1.0, "max": 1.5}
    assert a["max_abs_lon_err_deg"] == {"mean": 0.035, "min": 0.02, "max": 0.05}
    assert a["max_abs_lat_err_deg"] == {"mean": 0.025, "min": 0.01, "max": 0.04}
    # the window error of a run is the larger of its two maxima: 0.05 and 0.04
    assert a["max_window_err_deg"] == {"mean": pytest.approx(0.045, rel=1e-12), "min": 0.04, "max": 0.05}
    assert a["time_outside_window_frac"] == {"mean": 0.125, "min": 0.0, "max": 0.25}
    assert a["violations"] == {"total": 3, "max": 2}
    # no ideal / no bound: the ratios are None
    e = scenario_entries(_doc([_run("a", 0, 40.0)], ideal=None, seeds=(0,)))[0]
    assert e["dv_over_ideal"] is None and e["dv_over_bound"] is None
    e = scenario_entries(_doc([_run("a", 0, 40.0)], bound=0.0, seeds=(0,)))[0]
    assert e["dv_over_ideal"] == {"mean": 0.8, "min": 0.8, "max": 0.8} and e["dv_over_bound"] is None


def test_missing_seeds_short_runs_and_not_run_policies():
    dt_days = 1800.0 / 86400.0
    doc = _doc([_run("a", 0, 40.0), _run("b", 0, 40.0, days=10.0 - dt_days), _run("b", 1, 40.0),
                _run("c", 0, 40.0, days=10.0 - dt_days - 1e-6), _run("c", 1, 40.0, days=3.25)],
               seeds=(0, 1))
    ents = {e["policy"]: e for e in scenario_entries(doc, {"zz": "refused: it fixes x"})}
    assert not ents["a"]["complete"] and ents["a"]["not_run"] == "seeds [1] missing"
    # one control interval short is the whole span (the last step ends at the span)
    assert ents["b"]["complete"] and ents["b"]["not_run"] is None
    assert not ents["c"]["complete"]
    assert ents["c"]["not_run"] == "ended early: seed 0 at day 10.0 of 10, seed 1 at day 3.2 of 10"
    assert ents["zz"] == {"policy": "zz", "seeds": [], "n_runs": 0, "complete": False,
                          "not_run": "refused: it fixes x", "violations": {"total": 0, "max": 0}}
    # the seeds asked for override the document's
    e = scenario_entries(_doc([_run("a", 0, 40.0), _run("a", 1, 40.0)], seeds=(0, 1)), seeds=[0, 1, 2])[0]
    assert e["not_run"] == "seeds [2] missing" and not e["complete"]


def test_documents_without_scenario_fields_and_the_span_edge():
    """No ``scenario`` section: no seeds are required and no run is short. The span edge: a run that ends
    exactly one control interval (and 1e-9 d) before the span is complete; without a control interval in the
    document, half a second short is short."""
    bare = {"runs": [_run("a", 3, 40.0, days=1.0)], "ideal_dv": {"total_mps_per_year": 50.0}}
    e = scenario_entries(bare)[0]
    assert e["complete"] and e["not_run"] is None and e["dv_over_ideal"]["mean"] == 0.8
    no_seeds = {"runs": [_run("a", 3, 40.0, days=1.0)], "ideal_dv": None, "scenario": {"days": 1.0}}
    assert scenario_entries(no_seeds)[0]["complete"]
    dt_days = 1800.0 / 86400.0
    edge = float(10.0) - dt_days - 1e-9
    assert scenario_entries(_doc([_run("a", 0, 40.0, days=edge)], seeds=(0,)))[0]["complete"]
    no_dt = {"runs": [_run("a", 0, 40.0, days=10.0 - 0.5 / 86400.0)], "ideal_dv": None,
             "scenario": {"seeds": [0], "days": 10.0}}
    assert scenario_entries(no_dt)[0]["not_run"] == "ended early: seed 0 at day 10.0 of 10"


def test_suite_violations_over_several_scenarios():
    """Violations on two scenarios add up (total) and the most in one run is the max over all scenarios."""
    per = {"s1": scenario_entries(_doc([_run("a", 0, 40.0, viol=2), _run("a", 1, 60.0, viol=1)])),
           "s2": scenario_entries(_doc([_run("a", 0, 50.0, viol=0), _run("a", 1, 50.0, viol=4)], ideal=25.0)),
           "s3": scenario_entries(_doc([_run("a", 0, 50.0), _run("a", 1, 50.0)]))}
    e = aggregate(per, ["a"])[0]
    assert e["violations"] == {"total": 7, "max": 4}
    assert e["n_scenarios"] == 3 and e["n_runs"] == 6 and e["complete"] and e["not_run"] is None
    assert e["seeds"] == [0, 1]
    # mean over scenarios of the per-scenario means; min, max over every run
    assert e["dv_over_ideal"] == {"mean": pytest.approx((1.0 + 2.0 + 1.0) / 3, rel=1e-12), "min": 0.8, "max": 2.0}
    assert e["dv_mps_per_year"] == {"mean": 50.0, "min": 40.0, "max": 60.0}
    assert rank([e])[0]["status"] == "7 violations" and rank([e])[0]["rank"] is None


def test_suite_aggregation_weights_time_outside_by_runs_and_lists_what_is_missing():
    per = {"s1": scenario_entries(_doc([_run("a", 0, 40.0, out=0.5, lon=0.06)], seeds=(0,))),
           "s2": scenario_entries(_doc([_run("a", 0, 40.0, out=0.0), _run("a", 1, 40.0, out=0.25)], seeds=(0, 1))),
           "s3": scenario_entries(_doc([_run("b", 0, 40.0)], seeds=(0,))),
           "s4": scenario_entries(_doc([_run("a", 0, 40.0, days=2.0)], seeds=(0,)))}
    a, b, c = aggregate(per, ["a", "b", "c"])
    # time outside: the mean over every run (0.5, 0, 0.25 and the early run's 0), not over the scenario means
    assert a["time_outside_window_frac"] == {"mean": 0.1875, "min": 0.0, "max": 0.5}
    assert a["max_abs_lon_err_deg"] == {"mean": pytest.approx((0.06 + 0.02 + 0.02) / 3, rel=1e-12),
                                        "min": 0.02, "max": 0.06}
    assert a["max_window_err_deg"]["max"] == 0.06 and a["max_abs_lat_err_deg"]["mean"] == pytest.approx(0.03)
    assert a["n_scenarios"] == 3 and a["n_runs"] == 4 and not a["complete"]
    assert a["not_run"] == "not run on 1 of 4 scenarios: s3; ended early on 1 of 4 scenarios: s4"
    assert b["not_run"] == "not run on 3 of 4 scenarios: s1, s2, s4" and b["n_scenarios"] == 1
    assert c == {"policy": "c", "n_scenarios": 0, "n_runs": 0, "seeds": [], "complete": False,
                 "not_run": "not run on 4 of 4 scenarios: s1, s2, s3, s4", "violations": {"total": 0, "max": 0}}
    early = {"e1": scenario_entries(_doc([_run("a", 0, 40.0, days=2.0)], seeds=(0,))),
             "e2": scenario_entries(_doc([_run("a", 0, 40.0, days=3.0)], seeds=(0,)))}
    assert aggregate(early, ["a"])[0]["not_run"] == "ended early on 2 of 2 scenarios: e1, e2"
    # a scenario without an ideal makes the suite ratio None (it cannot be averaged)
    per2 = {"s1": scenario_entries(_doc([_run("a", 0, 40.0)], seeds=(0,))),
            "s2": scenario_entries(_doc([_run("a", 0, 40.0)], ideal=None, seeds=(0,)))}
    e = aggregate(per2, ["a"])[0]
    assert e["dv_over_ideal"] is None and e["dv_mps_per_year"]["mean"] == 40.0


def _entry(policy, ratio, win, viol=0, complete=True, not_run=None):
    return {"policy": policy, "dv_over_ideal": None if ratio is None else {"mean": ratio},
            "max_window_err_deg": {"max": win}, "violations": {"total": viol}, "complete": complete,
            "not_run": not_run}


def test_ranking_ties_violations_and_references():
    ents = [_entry("d", 1.1, 0.04), _entry("c", 1.0, 0.05), _entry("b", 1.0, 0.04), _entry("a", 1.0, 0.04),
            _entry("v3", 0.5, 0.01, viol=3), _entry("v1b", 0.9, 0.01, viol=1), _entry("v1a", 0.95, 0.01, viol=1),
            _entry("noideal", None, 0.01), _entry("zinc", 0.1, 0.0, complete=False, not_run="seeds [1] missing"),
            _entry("ainc", 0.1, 0.0, complete=False), _entry("oracle", 0.7, 0.01)]
    out = rank(ents)
    names = [e["policy"] for e in out]
    # ranked by the ratio; ties by the smaller max window error, then by name
    assert names[:4] == ["a", "b", "c", "d"]
    assert [e["rank"] for e in out[:4]] == [1, 2, 3, 4] and all(e["status"] == "ranked" for e in out[:4])
    # violations: fewest first (ties by the ranking key), whatever the ΔV; then the complete one with no ideal
    assert names[4:8] == ["noideal", "v1b", "v1a", "v3"]
    assert [e["status"] for e in out[4:8]] == ["no ideal ΔV", "1 violations", "1 violations", "3 violations"]
    # not run everywhere: by name, with the reason (or "incomplete")
    assert names[8:10] == ["ainc", "zinc"]
    assert out[8]["status"] == "incomplete" and out[9]["status"] == "seeds [1] missing"
    assert names[10] == "oracle" and out[10]["status"] == REFERENCES["oracle"] and out[10]["rank"] is None
    assert all(e["rank"] is None for e in out[4:])


def test_entries_missing_a_ratio_or_a_window_error_sort_last_among_equals(monkeypatch):
    out = rank([{**e, "max_window_err_deg": None} if e["policy"] == "p" else e
                for e in [_entry("p", 1.0, 0.0), _entry("q", 1.0, 0.04)]])
    assert [e["policy"] for e in out] == ["q", "p"]            # no window error: as if infinite
    bad = rank([_entry("x", None, 0.01, viol=2), _entry("y", 0.9, 0.01, viol=2)])
    assert [e["policy"] for e in bad] == ["y", "x"]           # no ratio: as if infinite
    # references are ordered by the same key (with a second reference declared)
    monkeypatch.setitem(leaderboard.REFERENCES, "truth", "reference: truth")
    refs = rank([_entry("truth", 0.5, 0.01), _entry("oracle", 0.7, 0.01), _entry("a", 1.0, 0.01)])
    assert [(e["policy"], e["status"]) for e in refs] == [("a", "ranked"), ("truth", "reference: truth"),
                                                         ("oracle", REFERENCES["oracle"])]


def test_ranking_tie_on_ratio_and_window_error_goes_by_name():
    out = rank([_entry("m2", 1.0, 0.04), _entry("m1", 1.0, 0.04)])
    assert [(e["policy"], e["rank"]) for e in out] == [("m1", 1), ("m2", 2)]
    out = rank([_entry("m1", 1.0, 0.05), _entry("m2", 1.0, 0.04)])
    assert [e["policy"] for e in out] == ["m2", "m1"]


def _suite(tmp_path, done, docs, not_run=None, seeds=(0,), suite="test", extra=None):
    scen = [{"name": n, "days": 10.0} for n in docs]
    rec = {"suite": suite, "description": "d", "seeds": list(seeds), "policies": ["a", "b"], "scenarios": scen,
           "source": "suites.yaml", "command": "evaluate.py --suite test", **(extra or {})}
    if done is not None:
        rec["done"] = list(done)
    if not_run:
        rec["not_run"] = not_run
    for n, doc in docs.items():
        if doc is not None:
            (tmp_path / n).mkdir()
            (tmp_path / n / "metrics.json").write_text(json.dumps(doc))
    (tmp_path / "suite.json").write_text(json.dumps(rec))
    return build_leaderboard(tmp_path)


def test_interrupted_suite_board_is_over_the_finished_scenarios(tmp_path):
    """The run stopped after s1: s2 has an old folder (not in ``done``), s3 none. The suite board aggregates s1
    only; the scenario boards of s2, s3 list every policy as not run, with the reason."""
    s1 = _doc([_run("a", 0, 40.0), _run("b", 0, 60.0)], seeds=(0,))
    old = _doc([_run("a", 0, 1.0), _run("b", 0, 1.0)], seeds=(0,))
    board = _suite(tmp_path, ["s1"], {"s1": s1, "s2": old, "s3": None})
    assert board["partial"] == ["s2", "s3"]
    assert [(e["policy"], e["rank"]) for e in board["suite_board"]] == [("a", 1), ("b", 2)]
    assert board["suite_board"][0]["n_scenarios"] == 1 and board["suite_board"][0]["dv_over_ideal"]["mean"] == 0.8
    for name in ("s2", "s3"):
        sb = board["scenario_boards"][name]
        assert [e["status"] for e in sb] == ["not run: the suite run stopped before this scenario"] * 2
    info = {s["name"]: s for s in board["scenarios"]}
    assert info["s1"]["ideal_mps_per_year"] == 50.0 and info["s2"]["ideal_mps_per_year"] is None
    assert info["s1"]["physical_limit_mps_per_year"] == 45.0 and info["s1"]["episode_bound_mps_per_year"] == 40.0
    assert info["s1"]["ideal_dv"] == s1["ideal_dv"] and info["s3"]["ideal_dv"] is None
    assert info["s2"]["physical_limit_mps_per_year"] is None and info["s1"]["days"] == 10.0
    assert board["has_limit"] is False and board["limit_ratio"] is None
    assert board["policies"] == ["a", "b"] and board["seeds"] == [0]
    assert board["suite"] == "test" and board["description"] == "d"


def test_suite_seeds_are_required_of_every_scenario(tmp_path):
    """The suite's seeds, not the scenario document's, decide whether a policy flew everywhere."""
    s1 = _doc([_run("a", 0, 40.0)], seeds=(0,))
    board = _suite(tmp_path, None, {"s1": s1}, seeds=(0, 1))
    assert board["scenario_boards"]["s1"][0]["status"] == "seeds [1] missing"


def test_a_record_without_optional_fields(tmp_path):
    (tmp_path / "s1").mkdir()
    doc = _doc([_run("a", 0, 40.0)], seeds=(0,))
    doc["ideal_dv"] = {"physical_limit": {"episode_bound_mps_per_year": 40.0}}
    (tmp_path / "s1" / "metrics.json").write_text(json.dumps(doc))
    rec = {"suite": "x", "seeds": [0], "policies": ["a"], "scenarios": [{"name": "s1"}]}
    (tmp_path / "suite.json").write_text(json.dumps(rec))
    board = build_leaderboard(tmp_path)
    assert board["description"] == "" and board["command"] == "" and board["left_out_of_default"] == {}
    # an episode bound without an ideal: no limit ratio (it is bound / ideal)
    assert board["has_limit"] is False and board["limit_ratio"] is None


def test_complete_suite_has_the_limit_ratio_and_the_label(tmp_path):
    s1 = _doc([_run("a", 0, 40.0)], seeds=(0,), ideal=50.0, bound=40.0)
    s2 = _doc([_run("a", 0, 40.0), _run("c", 0, 30.0)], seeds=(0,), ideal=40.0, bound=20.0)
    board = _suite(tmp_path, None, {"s1": s1, "s2": s2}, not_run={"s1": {"b": "it fixes x"}},
                   extra={"left_out_of_default": {"ppo": "slow"}})
    assert board["partial"] == [] and board["has_limit"] is True
    assert board["limit_ratio"] == pytest.approx((0.8 + 0.5) / 2, rel=1e-12)
    assert board["label"] == "not a benchmark result: seed 0" and board["benchmark_result"] is False
    assert board["policies"] == ["a", "b", "c"]   # the record's, then those found in the documents
    assert board["left_out_of_default"] == {"ppo": "slow"} and board["command"] == "evaluate.py --suite test"
    s1_board = {e["policy"]: e for e in board["scenario_boards"]["s1"]}
    assert s1_board["b"]["status"] == "it fixes x"
    suite = {e["policy"]: e for e in board["suite_board"]}
    assert suite["a"]["rank"] == 1 and suite["a"]["dv_over_ideal"]["mean"] == pytest.approx(0.9, rel=1e-12)
    assert suite["c"]["not_run"] == "not run on 1 of 2 scenarios: s1"
    assert suite["b"]["not_run"] == "not run on 2 of 2 scenarios: s1, s2"
