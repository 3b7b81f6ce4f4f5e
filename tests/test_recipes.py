"""agents.benchmark.recipes: a recipe's statistics pool its members' runs by scenario; every seed's errors are shown;
an incomplete run is never a score."""
from __future__ import annotations

import numpy as np
import pytest

from agents.benchmark.recipes import improvement, recipe_stats
from agents.benchmark.results import BenchmarkResult, RunResult, ScenarioResult, Yardstick
from agents.benchmark.stats import iqm


def _run(policy, scenario, seed, ratio, lon=0.04, lat=0.03, violations=0, complete=True):
    return RunResult(policy, scenario, seed, 365.0 if complete else 100.0, complete, 50.0 * ratio, ratio,
                     ratio * 1.05, lon, lat, violations, 0.0, "baseline")


def _result(runs):
    scen = tuple(ScenarioResult(s, 365.0, (0, 1, 2), "cmd", Yardstick(365.0, 50.0, 48.0, 47.5),
                                tuple(r for r in runs if r.scenario == s), s)
                 for s in dict.fromkeys(r.scenario for r in runs))
    return BenchmarkResult("test", True, "", (0, 1, 2), scen, (), "folder")


# two training seeds (a, b) × three noise seeds × two scenarios; and an MPC
RUNS = ([_run("a", s, k, v) for s, vals in (("s1", (1.10, 1.12, 1.11)), ("s2", (1.08, 1.09, 1.07)))
         for k, v in enumerate(vals)]
        + [_run("b", s, k, v, lon=0.049) for s, vals in (("s1", (1.20, 1.22, 1.21)), ("s2", (1.15, 1.16, 1.14)))
           for k, v in enumerate(vals)]
        + [_run("mpc", s, k, v) for s, vals in (("s1", (1.0, 1.01, 1.0)), ("s2", (0.99, 0.98, 1.0)))
           for k, v in enumerate(vals)])


def test_a_recipe_pools_every_seed_and_noise_seed():
    st = recipe_stats(_result(RUNS), "ppo", ["a", "b"], reps=300)
    pooled = [r.dv_over_ideal for r in RUNS if r.policy in ("a", "b")]
    assert st.n_runs == 12 and st.n_scenarios == 2 and st.complete
    assert st.dv_over_ideal_iqm.point == pytest.approx(iqm(pooled))
    assert st.dv_over_ideal_mean.point == pytest.approx(sum(pooled) / 12)
    assert st.dv_over_ideal_iqm.low <= st.dv_over_ideal_iqm.point <= st.dv_over_ideal_iqm.high
    assert [s.policy for s in st.seeds] == ["a", "b"] and st.seeds[1].max_abs_lon_err_deg == 0.049
    assert st.worst_lon_err_deg == 0.049 and not st.any_seed_left_window


def test_a_seed_that_leaves_the_window_is_named_and_an_incomplete_run_is_no_score():
    runs = RUNS + [_run("c", "s1", 0, 0.5, violations=3, complete=False), _run("c", "s2", 0, 1.1)]
    st = recipe_stats(_result(runs), "ppo", ["a", "b", "c"], reps=100)
    assert not st.complete and st.any_seed_left_window and st.violations == 3
    assert st.seeds[2].complete is False and st.seeds[2].dv_over_ideal_mean == pytest.approx(1.1)
    assert st.n_runs == 14 and st.dv_over_ideal_iqm.point == pytest.approx(
        iqm([r.dv_over_ideal for r in RUNS if r.policy in ("a", "b")] + [1.1]))  # the 0.5 of the cut run is no score


def test_probability_of_improvement_over_the_mpc():
    res = _result(RUNS)
    assert improvement(res, ["mpc"], ["a", "b"]) == 1.0
    assert improvement(res, ["a", "b"], ["mpc"]) == 0.0
    assert improvement(res, ["a"], ["b"]) == 1.0


def test_unknown_members_are_named():
    with pytest.raises(ValueError, match=r"recipe members \['zz'\] have no runs"):
        recipe_stats(_result(RUNS), "x", ["a", "zz"])


def test_on_the_committed_test_report():
    """The classical policies and the released networks of docs/reports/test as one-member recipes: the IQM lies
    within the leaderboard's [min, max] of the same runs, and the MPC improves on the PPO in every pair."""
    from pathlib import Path

    res = BenchmarkResult.from_folder(Path(__file__).resolve().parents[1] / "docs" / "reports" / "test")
    for name in ("mpc", "ppo", "tpm-case2b+nav"):
        st = recipe_stats(res, name, [name], reps=200)
        row = res.row(name).dv_over_ideal
        assert st.n_runs == 18 and st.complete and row.min <= st.dv_over_ideal_iqm.point <= row.max
        assert st.dv_over_ideal_mean.point == pytest.approx(row.mean, rel=1e-12)
    assert improvement(res, ["mpc"], ["ppo"]) == 1.0


def test_recipes_page_of_a_suite_folder(tmp_path):
    """The page, its JSON and the profile figure from a copy of docs/reports/test (traces left out)."""
    import json
    import shutil
    from pathlib import Path

    from agents.benchmark.recipe_pages import write_recipe_page

    src = Path(__file__).resolve().parents[1] / "docs" / "reports" / "test"
    dst = tmp_path / "test"
    shutil.copytree(src, dst, ignore=shutil.ignore_patterns("traces", "*.png", "*.html"))
    paths = write_recipe_page(dst, {"learned": ["ppo", "sac"]}, reps=200)
    doc = json.loads(paths["json"].read_text())
    assert doc["mpc"] == "mpc" and doc["best_classical"] == "tpm-case2b+nav"
    (learned,) = doc["recipes"]
    assert learned["members"] == ["ppo", "sac"] and learned["n_runs"] == 36 and learned["p_better_than_mpc"] == 0.0
    assert learned["p_better_than_best_classical"] == 1.0 and not learned["any_seed_left_window"]
    md = paths["md"].read_text()
    assert "| **learned** | 2 | 36 |" in md and "## learned: each training seed" in md
    assert paths["png"].read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and paths["png"].stat().st_size > 20000


@pytest.mark.parametrize("args, msg", [
    (["--recipe", "ppo=ppo"], "--recipe scores networks of a suite run: give it with --suite, --merge or --report"),
    (["--report", "docs/reports/test", "--recipe", "ppo"], "--recipe 'ppo': not a shipped recipe (ppo-recipe, sac-recipe; "
                                                           "configs/recipes.yaml)"),
    (["--report", "docs/reports/test", "--recipe", "x=nope"], "recipe 'x': member 'nope' is not a train.py network"),
    (["--report", "docs/reports/test", "--recipe", "x=ppo,agents/released/recipes/sac-recipe/seed-0"],
     "recipe 'x': member 'agents/released/recipes/sac-recipe/seed-0' was trained with another config than 'ppo', not "
     "only another seed: "),
    (["--report", "docs/reports/test", "--recipe", "x=ppo,sac"], "recipe 'x': training seed(s) [2] appear in more "
                                                                 "than one member: ppo (seed 2), sac (seed 2)"),
    (["--suite", "test", "--policy", "mpc", "--recipe", "mpc=ppo"], "recipe 'mpc' has the name of a policy of the "
                                                                    "run: give it another"),
    (["--report", "docs/reports/year", "--recipe", "x=ppo"], "--recipe scores networks of a suite run: "
                                                             "docs/reports/year has no suite.json"),
])
def test_recipe_cli_errors_exit_2(args, msg, capsys, monkeypatch):
    """Each refused before any episode runs (the suite run is replaced by a stub that would pass)."""
    from pathlib import Path

    import agents.benchmark.cli as cli

    monkeypatch.chdir(Path(__file__).resolve().parents[1])
    monkeypatch.setattr(cli, "suite_main", lambda *a: 0)  # no episodes: the checks come before
    assert cli.main(args) == 2
    assert msg in capsys.readouterr().err


def test_recipe_messages_and_runs_without_a_yardstick():
    res = _result(RUNS)
    with pytest.raises(ValueError) as exc:
        recipe_stats(res, "x", ["a", "zz"])
    assert str(exc.value) == "recipe members ['zz'] have no runs in folder (policies there: ['a', 'b', 'mpc'])"
    with pytest.raises(ValueError) as exc:
        recipe_stats(res, "x", [])
    assert str(exc.value).startswith("recipe members [] have no runs in folder")
    no_ideal = [RunResult("n", "s1", 0, 365.0, True, 50.0, None, None, 0.01, 0.02, 0, 0.0, "baseline")]
    with pytest.raises(ValueError) as exc:
        recipe_stats(_result(no_ideal), "n", ["n"])
    assert str(exc.value) == "recipe 'n': no complete run with an ideal ΔV"
    no_bound = [RunResult("n", s, k, 365.0, True, 50.0, 1.0 + 0.01 * k, None, 0.01, 0.02, 0, 0.0, "baseline")
                for s in ("s1", "s2") for k in range(3)]
    st = recipe_stats(_result(no_bound), "n", ["n"], reps=50)
    assert st.dv_over_bound_iqm is None and st.dv_over_ideal_median.point == pytest.approx(1.01)
    assert st.n_scenarios == 2 and st.n_runs == 6 and st.seeds[0].n_runs == 6
    assert st.seeds[0].dv_over_ideal_mean == pytest.approx(1.01) and st.worst_lat_err_deg == 0.02


def test_recipe_intervals_are_the_stratified_bootstrap_of_its_scores():
    from agents.benchmark.stats import stratified_bootstrap

    st = recipe_stats(_result(RUNS), "ppo", ["a", "b"], reps=300, seed=4)
    scores = {s: [r.dv_over_ideal for r in RUNS if r.policy in ("a", "b") and r.scenario == s] for s in ("s1", "s2")}
    bound = {s: [r.dv_over_bound for r in RUNS if r.policy in ("a", "b") and r.scenario == s] for s in ("s1", "s2")}
    for got, stat in ((st.dv_over_ideal_iqm, "iqm"), (st.dv_over_ideal_mean, "mean"), (st.dv_over_ideal_median, "median")):
        assert (got.point, got.low, got.high) == stratified_bootstrap(scores, stat, reps=300, seed=4)
    b = st.dv_over_bound_iqm
    assert (b.point, b.low, b.high) == stratified_bootstrap(bound, "iqm", reps=300, seed=4)
    assert st.violations == 0 and st.worst_lat_err_deg == 0.03


def test_recipe_record_names_its_members_and_a_seed_with_no_complete_run():
    runs = RUNS + [_run("c", "s1", 0, 1.3, lat=0.06, complete=False)]
    st = recipe_stats(_result(runs), "ppo", ["a", "c"], reps=50)
    assert st.name == "ppo" and st.members == ("a", "c")
    c = st.seeds[1]
    assert c.complete is False and c.n_runs == 1 and np.isnan(c.dv_over_ideal_mean) and c.max_abs_lat_err_deg == 0.06
    default = recipe_stats(_result(RUNS), "ppo", ["a", "b"])
    assert default == recipe_stats(_result(RUNS), "ppo", ["a", "b"], reps=2000, seed=0)
    assert default.dv_over_ideal_iqm != recipe_stats(_result(RUNS), "ppo", ["a", "b"], reps=2001).dv_over_ideal_iqm


def test_a_suite_run_with_a_recipe_flies_its_members_after_the_policies_asked_for(monkeypatch):
    from pathlib import Path

    import agents.benchmark.cli as cli

    monkeypatch.chdir(Path(__file__).resolve().parents[1])
    seen = {}
    monkeypatch.setattr(cli, "suite_main", lambda a, argv: seen.setdefault("policies", list(a.policies)) and 2)
    assert cli.main(["--suite", "test", "--policy", "mpc,ppo", "--recipe", "one=ppo"]) == 2
    assert seen["policies"] == ["mpc", "ppo"]
    seen.clear()
    assert cli.main(["--suite", "test", "--policy", "mpc", "--recipe", "one=ppo"]) == 2
    assert seen["policies"] == ["mpc", "ppo"]
