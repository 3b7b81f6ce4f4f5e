"""Scenario suites (configs/scenarios, configs/suites.yaml), the held-out rule, the leaderboard ranking rule, and
bad input of evaluate.py --suite / --scenario (agents/benchmark/suites.py, leaderboard.py; docs/benchmark.md)."""
from __future__ import annotations

import json

import pytest
import yaml

from agents.benchmark import leaderboard as lb
from agents.benchmark.cli import main as evaluate_main
from agents.benchmark.suites import (SUITE_NAMES, differences, held_out_from, load_scenario, load_suite, load_suites,
                                     off_scenario, scenario_names, scenarios_dir, suite_names)
from geosk_env.resources import packaged_config

pytestmark = pytest.mark.filterwarnings("ignore::UserWarning")  # epochs past the leap-second / EOP tables


# -- the suite definitions ----------------------------------------------------------------------------------------
def test_every_scenario_loads_and_names_are_unique():
    names = scenario_names()
    assert len(names) == len(set(names)) >= 9
    for n in names:
        s = load_scenario(n)
        assert s.name == n and s.path.stem == n and s.days > 0
        raw = yaml.safe_load(s.path.read_text())
        assert set(raw) <= set(s.config.to_dict())  # GeoSK config keys only: a training config can start from it
    assert {p.stem for p in scenarios_dir().glob("*.yaml")} == set(names)


def test_suites_list_existing_scenarios_once_each():
    suites = load_suites()
    assert set(SUITE_NAMES) <= set(suites)
    listed = [n for s in suites.values() for n in s.names]
    assert len(listed) == len(set(listed)), "a scenario belongs to one suite only"
    assert set(listed) == set(scenario_names()), "every shipped scenario is in a suite"


def test_test_suite_is_held_out_from_train_and_validation():
    test, train, val = load_suite("test"), load_suite("train"), load_suite("validation")
    assert held_out_from(test, [train, val]) == []
    assert len(test.scenarios) >= 6
    assert all(s.days == 365.0 and s.config.epoch_range_days == 0.0 for s in test.scenarios)  # one-year scenarios
    # the documented way: every test scenario is disjoint in time from every train and validation scenario
    for t in test.scenarios:
        for s in train.scenarios + val.scenarios:
            assert "time" in differences(t, s), (t.name, s.name)
    lons = {round(s.config.station_lon_deg, 6) for s in test.scenarios}
    years = {s.config.epoch[:4] for s in test.scenarios}
    craft = {repr(s.config.spacecraft_model) for s in test.scenarios}
    assert len(lons) >= 3 and len(years) == len(test.scenarios) and len(craft) >= 3
    train_lons = {round(s.config.station_lon_deg, 6) for s in train.scenarios}
    train_craft = {repr(s.config.spacecraft_model) for s in train.scenarios}
    assert lons - train_lons and craft - train_craft
    # at least one spacecraft and one longitude in no train or validation scenario at all
    seen = train.scenarios + val.scenarios
    assert craft - {repr(s.config.spacecraft_model) for s in seen}
    assert lons - {round(s.config.station_lon_deg, 6) for s in seen}


def test_held_out_rule_catches_an_overlap():
    train = load_suite("train")
    fake = type(train)("test", "", (train.scenarios[0],))
    problems = held_out_from(fake, [train])
    assert any("overlaps" in p for p in problems) and any("longitude" in p for p in problems)


def test_ephemeris_covers_every_scenario():
    from geosk_env.dynamics.ephemeris import DE405_JD_END_TDB, DE405_JD_START_TDB

    for n in scenario_names():
        jd0, jd1 = load_scenario(n).span_jd()
        # UTC vs TDB differ by ~70 s; the margin is a day either side
        assert DE405_JD_START_TDB + 1.0 < jd0 < jd1 < DE405_JD_END_TDB - 1.0, n


def test_train_scenario_is_the_training_distribution():
    """configs/ppo.yaml samples exactly the train scenario; pointing its env at the file changes nothing."""
    from agents.rl.config import load_run_config

    train = load_suite("train").scenarios[0]
    for cfg_name in ("ppo.yaml", "sac.yaml"):
        env = yaml.safe_load(packaged_config(cfg_name).read_text())["env"]
        assert env["epoch"] == train.config.epoch and env["epoch_range_days"] == train.config.epoch_range_days
        today = load_run_config(cfg_name)
        pointed = load_run_config(cfg_name, sets=[f"env.config={train.path}"])
        assert pointed.env == today.env
    assert today.env.station_lon_deg == train.config.station_lon_deg
    assert today.env.spacecraft_model == train.config.spacecraft_model


def test_validation_starts_where_the_training_runs_evaluate():
    ppo = yaml.safe_load(packaged_config("ppo.yaml").read_text())
    val = load_scenario("val-143e-2025").config
    assert ppo["train"]["eval_env"]["epoch"] == val.epoch
    assert ppo["train"]["eval_env"]["epoch_range_days"] == val.epoch_range_days


def test_every_policy_flies_the_scenario_or_is_refused_with_the_reason():
    cfg = load_scenario("test-75e-2029").evaluation_config()
    assert off_scenario("tpm-case2b", cfg) is None and off_scenario("lqr+nav", cfg) is None
    assert off_scenario("ppo", cfg) is None  # a trained agent is rebuilt for the scenario's station and spacecraft
    why = off_scenario("ppo", cfg.with_overrides(control_interval_s=900.0))  # what its actions mean changes: refused
    assert why is not None and "control_interval_s" in why


# -- bad input ------------------------------------------------------------------------------------------------------
def test_unknown_suite_and_scenario_name_the_valid_ones(capsys, tmp_path):
    with pytest.raises(ValueError, match="unknown suite 'nope'; valid: train, validation, test, ops-train, ops-validation, ops-test \\(or a suite file"):
        load_suite("nope")
    with pytest.raises(ValueError, match=r"unknown scenario 'nope'; valid: .*test-143e-2027"):
        load_scenario("nope")
    with pytest.raises(FileNotFoundError, match="scenario file not found: ../ppo"):
        load_scenario("../ppo")  # a path: a user's scenario file, and there is none
    assert evaluate_main(["--suite", "nope", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "unknown suite 'nope'" in err and ", ".join(suite_names()) in err
    assert evaluate_main(["--scenario", "test-143e-2027,nope", "--out", str(tmp_path)]) == 2
    assert "unknown scenario 'nope'; valid:" in capsys.readouterr().err
    assert evaluate_main(["--suite", "test", "--config", "eutelsat_115wb.yaml", "--out", str(tmp_path)]) == 2
    assert "--config and --epoch do not go with --suite" in capsys.readouterr().err
    assert evaluate_main(["--scenario", "test-143e-2027,test-143e-2027", "--out", str(tmp_path)]) == 2
    assert "given twice" in capsys.readouterr().err
    assert evaluate_main(["--suite", "test", "--policy", "lqr,nope", "--out", str(tmp_path)]) == 2
    assert "unknown policy 'nope'" in capsys.readouterr().err
    assert evaluate_main(["--suite", "test", "--policy", "lqr,lqr", "--out", str(tmp_path)]) == 2
    assert "more than once" in capsys.readouterr().err
    assert not any(tmp_path.iterdir())  # nothing run


def test_suite_file_errors(monkeypatch, tmp_path):
    import agents.benchmark.suites as suites

    (tmp_path / "scenarios").mkdir()
    (tmp_path / "scenarios" / "a.yaml").write_text("station_lon_deg: 10.0\n")
    (tmp_path / "suites.yaml").write_text("s1: {scenarios: [a, a]}\ns2: {scenarios: [a, b]}\ns3: [a]\n")
    monkeypatch.setattr(suites, "configs_dir", lambda: tmp_path)
    with pytest.raises(ValueError, match="listed twice"):
        suites.load_suite("s1")
    with pytest.raises(ValueError, match="suite 's2': unknown scenario 'b'; valid: a"):
        suites.load_suite("s2")
    with pytest.raises(ValueError, match="must be a mapping with keys 'scenarios'"):
        suites.load_suite("s3")


# -- the ranking rule ---------------------------------------------------------------------------------------------
def _entry(policy, dv, violations=0, complete=True, err=0.05):
    s = {"mean": dv, "min": dv * 0.98, "max": dv * 1.02}
    return {"policy": policy, "complete": complete, "n_runs": 3, "seeds": [0, 1, 2], "dv_over_ideal": s,
            "dv_mps_per_year": s, "max_window_err_deg": {"mean": err, "min": err, "max": err},
            "violations": {"total": violations, "max": violations},
            "not_run": None if complete else "not run on 1 of 6 scenarios: x"}


def test_ranking_zero_violations_by_dv_then_the_rest_unranked():
    board = lb.rank([_entry("a", 1.5), _entry("cheap-but-leaves", 1.1, violations=2), _entry("b", 1.3),
                     _entry("partial", 1.0, complete=False), _entry("worse-leaver", 1.05, violations=9)])
    assert [e["policy"] for e in board] == ["b", "a", "cheap-but-leaves", "worse-leaver", "partial"]
    assert [e["rank"] for e in board] == [1, 2, None, None, None]
    assert board[2]["status"] == "2 violations" and board[4]["status"].startswith("not run on 1 of 6")


def test_ranking_ties_break_on_the_window_error():
    board = lb.rank([_entry("loose", 1.2, err=0.08), _entry("tight", 1.2, err=0.02)])
    assert [e["policy"] for e in board] == ["tight", "loose"]


def test_ranking_rule_property():
    """Whatever the numbers, no policy with violations or missing runs is ranked, and ranks follow ΔV / ideal."""
    hypothesis = pytest.importorskip("hypothesis")
    st = hypothesis.strategies

    @hypothesis.given(st.lists(st.tuples(st.floats(0.5, 10.0), st.integers(0, 3), st.booleans()), min_size=1,
                               max_size=12))
    @hypothesis.settings(max_examples=200, deadline=None)
    def check(items):
        board = lb.rank([_entry(f"p{i}", dv, v, c) for i, (dv, v, c) in enumerate(items)])
        ranked = [e for e in board if e["rank"]]
        assert all(e["violations"]["total"] == 0 and e["complete"] for e in ranked)
        assert [e["rank"] for e in ranked] == list(range(1, len(ranked) + 1))
        assert board[:len(ranked)] == ranked  # ranked first
        dvs = [e["dv_over_ideal"]["mean"] for e in ranked]
        assert dvs == sorted(dvs)
        n_ok = sum(1 for dv, v, c in items if v == 0 and c)
        assert len(ranked) == n_ok

    check()


def _doc(policies, ideal=50.0, limit=None, seeds=(0, 1)):
    runs = []
    for p, (dv, viol) in policies.items():
        for k in seeds:
            runs.append({"policy": p, "seed": k, "dv_mps_per_year": dv + k, "max_abs_lon_err_deg": 0.03 + 0.01 * k,
                         "max_abs_lat_err_deg": 0.05, "time_outside_window_frac": 0.01 * viol, "violations": viol})
    ideal_dv = {"total_mps_per_year": ideal}
    if limit:
        ideal_dv["physical_limit"] = {"total_mps_per_year": limit + 1.0, "episode_bound_mps_per_year": limit}
    for r in runs:
        r["days"] = 365.0
    return {"scenario": {"seeds": list(seeds), "days": 365.0, "config": {"control_interval_s": 1800.0}},
            "ideal_dv": ideal_dv, "runs": runs}


def test_scenario_entries_and_suite_aggregate():
    e = {x["policy"]: x for x in lb.scenario_entries(_doc({"a": (60.0, 0), "b": (55.0, 1)}), {"agent": "it fixes x"})}
    assert e["a"]["dv_over_ideal"] == pytest.approx({"mean": 60.5 / 50, "min": 60 / 50, "max": 61 / 50})
    assert e["a"]["max_window_err_deg"]["max"] == pytest.approx(0.05) and e["a"]["dv_over_bound"] is None
    assert e["b"]["violations"] == {"total": 2, "max": 1}
    assert e["agent"]["n_runs"] == 0 and not e["agent"]["complete"]
    per = {"s1": lb.scenario_entries(_doc({"a": (60.0, 0), "b": (55.0, 0)})),
           "s2": lb.scenario_entries(_doc({"a": (40.0, 0)}, ideal=40.0))}
    agg = {x["policy"]: x for x in lb.aggregate(per, ["a", "b"])}
    assert agg["a"]["complete"] and agg["a"]["n_runs"] == 4
    assert agg["a"]["dv_over_ideal"]["mean"] == pytest.approx((60.5 / 50 + 40.5 / 40) / 2)
    assert agg["a"]["dv_over_ideal"]["min"] == pytest.approx(1.0)
    assert not agg["b"]["complete"] and "s2" in agg["b"]["not_run"]
    assert [x["policy"] for x in lb.rank(list(agg.values())) if x["rank"]] == ["a"]


def test_episode_bound_shown_when_the_ideal_provides_it(tmp_path):
    """Runs are scored against the least their episode allows (the episode bound), not the steady-state limit."""
    from agents.benchmark.tables import table_rows

    assert lb.physical_limit_mps_per_year({"total_mps_per_year": 1.0}) is None
    assert lb.physical_limit_mps_per_year({"physical_limit": {"total_mps_per_year": 7.0}}) == 7.0
    assert lb.episode_bound_mps_per_year({"physical_limit": {"total_mps_per_year": 7.0}}) is None
    assert lb.episode_bound_mps_per_year({"physical_limit": {"episode_bound_mps_per_year": 6.5}}) == 6.5
    e = lb.scenario_entries(_doc({"a": (60.0, 0)}, limit=55.0))[0]
    assert e["dv_over_bound"]["min"] == pytest.approx(60 / 55)  # the bound (55), not the limit (56)
    assert "ΔV / episode bound" in table_rows([{**e, "rank": 1, "status": "ranked"}], True)[0]
    assert "ΔV / episode bound" not in table_rows([{**e, "rank": 1, "status": "ranked"}], False)[0]


def test_a_run_that_ended_early_is_never_ranked():
    """Propellant spent at day 100 of 365: the entry is incomplete ("ended early"), ranked below every full run."""
    doc = _doc({"short": (20.0, 0), "full": (60.0, 0)})
    doc["runs"][0]["days"] = 100.0
    e = {x["policy"]: x for x in lb.scenario_entries(doc)}
    assert not e["short"]["complete"] and e["short"]["not_run"] == "ended early: seed 0 at day 100.0 of 365"
    assert e["full"]["complete"]
    board = lb.rank(list(e.values()))
    assert [(x["policy"], x["rank"]) for x in board] == [("full", 1), ("short", None)]
    assert board[1]["status"].startswith("ended early")


def test_write_leaderboard_from_a_suite_folder(tmp_path):
    rec = {"suite": "t", "description": "d", "seeds": [0, 1], "policies": ["a", "b", "agent"], "command": "c",
           "scenarios": [{"name": "s1", "summary": "x"}, {"name": "s2", "summary": "y"}],
           "not_run": {"s1": {}, "s2": {"agent": "it fixes station_lon_deg=143"}}}
    (tmp_path / "suite.json").write_text(json.dumps(rec))
    for name, doc in (("s1", _doc({"a": (60.0, 0), "b": (52.0, 3), "agent": (58.0, 0)})),
                      ("s2", _doc({"a": (45.0, 0), "b": (41.0, 0)}, ideal=40.0))):
        (tmp_path / name).mkdir()
        (tmp_path / name / "metrics.json").write_text(json.dumps(doc))
    from agents.benchmark.pages import write_suite_page

    paths = write_suite_page(tmp_path, scenarios=False)
    board = json.loads(paths["leaderboard_json"].read_text())
    suite = {e["policy"]: e for e in board["suite_board"]}
    assert suite["a"]["rank"] == 1 and suite["b"]["rank"] is None and suite["agent"]["rank"] is None
    assert board["scenario_boards"]["s1"][0]["policy"] == "agent"  # ranked first where it ran
    rows = paths["leaderboard_csv"].read_text().splitlines()
    assert rows[0].startswith("scope,rank,policy") and rows[1].startswith("suite,1,a,")
    md = paths["report_md"].read_text()
    assert "6 violations" in md and "it fixes station_lon_deg=143" in md
    assert paths["leaderboard_png"].stat().st_size > 5000


def test_suite_run_end_to_end(tmp_path, monkeypatch):
    """Two scenarios, a few control steps, a baseline and a released agent, the agent refused on one scenario (as
    the registry refuses one trained with another control interval): the folders, the record, the board."""
    import agents.benchmark.api as api

    real = api.off_scenario
    monkeypatch.setattr(api, "off_scenario", lambda ref, cfg: "refused for the test" if (
        ref.name == "ppo" and cfg.station_lon_deg == 75.0) else real(ref, cfg))
    out = tmp_path / "run"
    rc = evaluate_main(["--scenario", "test-143e-2034,test-75e-2029", "--days", "0.125", "--seeds", "0",
                        "--policy", "lqr,ppo", "--workers", "1", "--quiet", "--out", str(out)])
    assert rc == 0
    rec = json.loads((out / "suite.json").read_text())
    assert [s["name"] for s in rec["scenarios"]] == ["test-143e-2034", "test-75e-2029"]
    assert rec["not_run"]["test-75e-2029"].keys() == {"ppo"} and not rec["not_run"]["test-143e-2034"]
    m = json.loads((out / "test-143e-2034" / "metrics.json").read_text())
    assert m["scenario"]["epoch"] == "2034-03-21T12:00:00Z" and {r["policy"] for r in m["runs"]} == {"lqr", "ppo"}
    assert {r["policy"] for r in json.loads((out / "test-75e-2029" / "metrics.json").read_text())["runs"]} == {"lqr"}
    for f in ("report.md", "leaderboard.json", "leaderboard.csv", "leaderboard.png", "pareto.png", "report.html",
              "test-143e-2034/report.html", "test-143e-2034/pareto.png"):
        assert (out / f).is_file(), f
    assert not (out / "leaderboard.md").exists()
    board = json.loads((out / "leaderboard.json").read_text())
    assert {e["policy"]: e["complete"] for e in board["suite_board"]} == {"lqr": True, "ppo": False}

    # --report rewrites the pages from the files, all or nothing
    (out / "test-143e-2034" / "report.md").write_text("stale")
    (out / "leaderboard.json").write_text("{}")
    second = out / "test-75e-2029" / "metrics.json"
    good = second.read_text()
    doc = json.loads(good)
    del doc["scenario"]["config"]  # the board reads it whole; the second scenario's report fails on it
    second.write_text(json.dumps(doc))
    before = {f: f.read_bytes() for f in out.rglob("*") if f.is_file()}
    assert evaluate_main(["--report", str(out)]) == 2
    assert {f: f.read_bytes() for f in out.rglob("*") if f.is_file()} == before  # nothing changed, nothing left
    second.write_text(good)
    assert evaluate_main(["--report", str(out)]) == 0
    assert (out / "test-143e-2034" / "report.md").read_text().startswith("#")
    assert json.loads((out / "leaderboard.json").read_text()) == board
    assert not [f for f in out.rglob(".staging-*")]


def test_the_oracle_is_listed_as_a_reference_never_ranked():
    """The oracle reads the true state but is no bound (the MPC spends less): listed last, named a reference."""
    from agents.benchmark.leaderboard import REFERENCES, rank

    def entry(policy, ratio):
        return {"policy": policy, "complete": True, "violations": {"total": 0}, "dv_over_ideal": {"mean": ratio},
                "max_window_err_deg": {"max": 0.04}}

    out = rank([entry("mpc", 0.97), entry("oracle", 0.95), entry("ppo", 1.25)])
    assert [(e["policy"], e["rank"]) for e in out] == [("mpc", 1), ("ppo", 2), ("oracle", None)]
    assert out[-1]["status"] == REFERENCES["oracle"] and "not a bound" in out[-1]["status"]


def test_suite_default_policy_set():
    """--suite without --policy: every default policy but the five left out (recorded with the reason)."""
    from agents.benchmark.cli import default_policies, default_suite_policies, parse_args
    from agents.benchmark.suites import left_out_by_default

    skipped = left_out_by_default()  # data in configs/suites.yaml, with the reasons
    assert len(skipped) == 5 and all(len(why) > 20 for why in skipped.values())
    assert set(skipped) <= set(default_policies())
    assert not set(skipped) & set(default_suite_policies())
    assert {"mpc", "oracle", "tpm-case1", "tpm-case2b+nav", "lqr"} <= set(default_suite_policies())
    a = parse_args(["--suite", "test"])
    assert a.policies == default_suite_policies() and not a.policy_given
    a = parse_args(["--suite", "test", "--policy", "tpm-case2,lqr"])
    assert a.policies == ["tpm-case2", "lqr"] and a.policy_given
    assert parse_args([]).policies == default_policies()  # the single-scenario default is unchanged


def test_suite_scenario_folder_is_what_its_recorded_command_writes(tmp_path):
    """One pool runs every scenario's episodes; each scenario's metrics.json must still be exactly what the
    single-scenario command it records (scenario.command) produces: same runs, same yardstick."""
    import shlex

    out = tmp_path / "suite"
    rc = evaluate_main(["--scenario", "test-143e-2034,test-13e-2031-eutelsat", "--days", "0.125", "--seeds", "0,1",
                        "--policy", "lqr,tpm-case2b", "--workers", "2", "--quiet", "--no-traces", "--no-report",
                        "--out", str(out)])
    assert rc == 0
    rec = json.loads((out / "suite.json").read_text())
    assert rec["done"] == ["test-143e-2034", "test-13e-2031-eutelsat"] and rec["left_out_of_default"] == {}
    for name in rec["done"]:
        doc = json.loads((out / name / "metrics.json").read_text())
        argv = shlex.split(doc["scenario"]["command"])[2:]
        assert argv[argv.index("--out") + 1] == str(out / name)
        argv[argv.index("--out") + 1] = str(tmp_path / f"alone-{name}")
        assert evaluate_main(argv + ["--quiet", "--workers", "1"]) == 0
        alone = json.loads((tmp_path / f"alone-{name}" / "metrics.json").read_text())
        assert alone["scenario"]["config"] == doc["scenario"]["config"]
        assert alone["ideal_dv"] == doc["ideal_dv"]
        strip = ("wall_s",)
        assert ([{k: v for k, v in r.items() if k not in strip} for r in alone["runs"]]
                == [{k: v for k, v in r.items() if k not in strip} for r in doc["runs"]])


def test_suite_failure_keeps_finished_scenarios_and_no_staging(tmp_path, monkeypatch):
    """An episode failing on the second scenario: exit 2, the first scenario's folder written and listed in
    suite.json's done, nothing of the second, no staging folder left behind; the leaderboard reads only what
    this run wrote (an older folder beside it is ignored)."""
    import agents.benchmark.api as api

    out = tmp_path / "run"
    stale = out / "test-75e-2029"
    stale.mkdir(parents=True)
    (stale / "metrics.json").write_text('{"stale": true}')
    real = api.run_job

    def job(name, seed, base_dict, trace_dir, verbose):
        if base_dict["station_lon_deg"] == 75.0:
            raise ValueError("boom on the second scenario")
        return real(name, seed, base_dict, trace_dir, verbose)

    monkeypatch.setattr(api, "run_job", job)
    rc = evaluate_main(["--scenario", "test-143e-2034,test-75e-2029", "--days", "0.125", "--seeds", "0",
                        "--policy", "lqr", "--workers", "1", "--quiet", "--out", str(out)])
    assert rc == 2
    rec = json.loads((out / "suite.json").read_text())
    assert rec["done"] == ["test-143e-2034"]
    assert (out / "test-143e-2034" / "metrics.json").is_file()
    assert json.loads((stale / "metrics.json").read_text()) == {"stale": True}  # untouched
    assert not list(out.rglob(".staging-*"))
    board = lb.build_leaderboard(out)
    assert board["partial"] == ["test-75e-2029"]
    assert "**Partial run**: no results for test-75e-2029" in (out / "report.md").read_text()  # the page says so
    assert [e["policy"] for e in board["scenario_boards"]["test-75e-2029"]] == ["lqr"]
    assert board["scenario_boards"]["test-75e-2029"][0]["n_runs"] == 0


def test_leaderboard_lists_the_policies_left_out_of_the_default(tmp_path):
    out = tmp_path / "run"
    rc = evaluate_main(["--scenario", "test-143e-2034", "--days", "0.125", "--seeds", "0", "--policy", "lqr",
                        "--workers", "1", "--quiet", "--no-traces", "--out", str(out)])
    assert rc == 0
    rec = json.loads((out / "suite.json").read_text())
    rec["left_out_of_default"] = {"tpm-case3": "leaves the window"}
    (out / "suite.json").write_text(json.dumps(rec))
    from agents.benchmark.pages import write_suite_page

    write_suite_page(out, scenarios=False, plot=False)
    assert "`tpm-case3`: leaves the window." in (out / "report.md").read_text()
