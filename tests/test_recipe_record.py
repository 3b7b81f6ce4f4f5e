"""Recipes on the leaderboard (agents/benchmark/recipe_record.py, leaderboard.py): a recipe is checked to be one
training config over several seeds, it records every member's seed and command, and the board scores it as one row
pooled over its members' runs — the numbers below by hand."""
from __future__ import annotations

import json
from pathlib import Path

import pytest
import yaml

from agents.benchmark.leaderboard import build_leaderboard
from agents.benchmark.recipe_record import (RELEASE_MAX_ERR_DEG, RELEASE_RULE, Recipe, parse_recipe_args, release_choice,
                                            resolve_recipe, shipped_recipes)
from agents.benchmark.stats import stratified_bootstrap
from agents.rl.config import load_run_config

ROOT = Path(__file__).resolve().parents[1]


def _member(tmp_path: Path, name: str, seed: int, sets=(), config="ppo.yaml") -> str:
    d = tmp_path / name
    d.mkdir()
    cfg = load_run_config(config, sets=[f"train.seed={seed}", *sets]).to_dict()
    (d / "config.yaml").write_text(yaml.safe_dump(cfg, sort_keys=False))
    return str(d)


def test_a_recipe_records_each_member_seed_command_and_the_released_one(tmp_path):
    a, b = _member(tmp_path, "s0", 0), _member(tmp_path, "s1", 1)
    r = resolve_recipe("ppo-x", [a, "ppo", b], config="ppo.yaml")  # "ppo": the released agent, seed 2
    assert r.seeds == [0, 2, 1] and r.policies == [a, "ppo", b] and r.released == "ppo"
    assert [m.command for m in r.members] == [f"python train.py --config configs/ppo.yaml --set train.seed={k}"
                                              for k in (0, 2, 1)]
    import hashlib
    assert r.members[0].config_sha256 == hashlib.sha256((Path(a) / "config.yaml").read_bytes()).hexdigest()
    d = r.to_dict()
    assert d["released"] == "ppo" and d["release_rule"] == RELEASE_RULE and d["config"] == "ppo.yaml"
    assert Recipe.from_dict("ppo-x", json.loads(json.dumps(d))) == r
    # a user's recipe without a shipped config: the command trains from the member's own config
    u = resolve_recipe("mine", [a, b])
    assert u.config is None and u.released is None
    assert u.members[1].command == f"python train.py --config {b}/config.yaml"


def test_a_member_trained_otherwise_than_the_recipe_is_refused_naming_the_keys(tmp_path):
    a = _member(tmp_path, "s0", 0)
    b = _member(tmp_path, "s1", 1, sets=["algo.learning_rate=0.001", "train.total_timesteps=1000"])
    with pytest.raises(ValueError) as exc:
        resolve_recipe("r", [a, b])
    assert str(exc.value) == (f"recipe 'r': member {b!r} was trained with another config than {a!r}, not only "
                              "another seed: algo.learning_rate, train.total_timesteps differ")
    quiet = _member(tmp_path, "s3", 3, sets=["train.progress_bar=false", "train.log_interval=7"])
    assert resolve_recipe("r", [a, quiet], config="ppo.yaml").seeds == [0, 3]  # output settings are not training
    with pytest.raises(ValueError) as exc:  # both agree with each other, not with the shipped config named
        resolve_recipe("r", [a, _member(tmp_path, "s2", 2)], config="sac.yaml")
    assert str(exc.value).startswith(f"recipe 'r': member {a!r} (seed 0) is not configs/sac.yaml with "
                                     "train.seed=0: ")


def test_duplicate_seeds_non_networks_and_empty_recipes_are_refused(tmp_path):
    a, b = _member(tmp_path, "s0", 3), _member(tmp_path, "s1", 3)
    with pytest.raises(ValueError, match=r"training seed\(s\) \[3\] appear in more than one member: .*s0 \(seed 3\)"):
        resolve_recipe("r", [a, b])
    with pytest.raises(ValueError) as exc:
        resolve_recipe("r", ["mpc"])
    assert str(exc.value) == ("recipe 'r': member 'mpc' is not a train.py network (no config.yaml): a recipe's "
                              "members are trained networks, one per training seed")
    with pytest.raises(ValueError, match="members must be distinct and at least one"):
        resolve_recipe("r", [a, a])
    with pytest.raises(ValueError, match="members must be distinct and at least one"):
        resolve_recipe("r", [])


def test_a_recipe_has_at_most_one_released_network(tmp_path, monkeypatch):
    import agents.benchmark.recipe_record as rr

    a, b, c = _member(tmp_path, "s0", 0), _member(tmp_path, "s1", 1), _member(tmp_path, "s2", 2)
    monkeypatch.setattr(rr, "released_agents", lambda: [a, b])  # two members shipped as released agents
    with pytest.raises(ValueError, match=r"recipe 'r': more than one member is a released agent: \[.*s0.*s1.*\]"):
        resolve_recipe("r", [a, b, c])
    monkeypatch.setattr(rr, "released_agents", lambda: [b])
    assert resolve_recipe("r", [a, b, c]).released == b


def test_recipe_arguments_name_a_shipped_recipe_or_list_members(tmp_path):
    a, b = _member(tmp_path, "s0", 0), _member(tmp_path, "s1", 1)
    f = tmp_path / "recipes.yaml"
    f.write_text(yaml.safe_dump({"two": {"config": "ppo.yaml", "members": [a, b], "description": "d"}}))
    (r,) = parse_recipe_args(["two"], path=f)
    assert r.name == "two" and r.seeds == [0, 1] and r.config == "ppo.yaml"
    (u,) = parse_recipe_args([f"own={a},{b}"], path=f)
    assert u.config is None and u.policies == [a, b]
    for items, policies, msg in (
            (["nope"], None, "--recipe 'nope': not a shipped recipe (two; configs/recipes.yaml) and not "
                                     "NAME=POLICY,POLICY,..."),
            (["two", "two"], None, "--recipe 'two' given twice"),
            (["x="], None, "--recipe takes NAME or NAME=POLICY,POLICY,... got 'x='"),
            ([f"x={a}"], ["mpc"], f"recipe 'x': members [{a!r}] are not policies of the run (policies: ['mpc'])"),
            ([f"mpc={a}"], ["mpc", a], "recipe 'mpc' has the name of a policy of the run: give it another")):
        with pytest.raises(ValueError) as exc:
            parse_recipe_args(items, policies, path=f)
        assert str(exc.value) == msg
    f.write_text(yaml.safe_dump({"bad": {"members": [a], "seeds": [0]}}))
    with pytest.raises(ValueError, match="recipe 'bad' takes config, members"):
        shipped_recipes(f)


def test_the_shipped_recipes_are_five_seeds_of_the_shipped_configs():
    rec = shipped_recipes()
    assert set(rec) == {"ppo-recipe", "sac-recipe"}
    assert rec["ppo-recipe"]["config"] == "ppo.yaml" and rec["sac-recipe"]["config"] == "sac.yaml"
    for name, released in (("ppo-recipe", "ppo"), ("sac-recipe", "sac")):
        members = rec[name]["members"]
        assert len(members) == 5 and released in members
        if all((ROOT / m).is_dir() for m in members if "/" in m):  # shipped: each member is the config, its seed
            (r,) = parse_recipe_args([name])
            assert sorted(r.seeds) == [0, 1, 2, 3, 4] and r.released == released


# -- the board ---------------------------------------------------------------------------------------------------
def _run(policy, seed, dv, viol=0, days=10.0, lon=0.02, lat=0.03):
    return {"policy": policy, "seed": seed, "dv_mps_per_year": dv, "max_abs_lon_err_deg": lon,
            "max_abs_lat_err_deg": lat, "time_outside_window_frac": 0.0, "violations": viol, "days": days}


def _board(tmp_path, docs, policies, recipes):
    scen = [{"name": n, "days": 10.0} for n in docs]
    rec = {"suite": "validation", "description": "d", "seeds": [0, 1], "policies": policies, "scenarios": scen,
           "recipes": {name: {"config": None, "released": released, "release_rule": RELEASE_RULE,
                              "members": [{"policy": m, "seed": k, "command": "c", "config_sha256": "x",
                                           "released": m == released} for k, m in enumerate(ms)]}
                       for name, (ms, released) in recipes.items()}}
    for n, runs in docs.items():
        (tmp_path / n).mkdir()
        (tmp_path / n / "metrics.json").write_text(json.dumps({
            "runs": runs, "ideal_dv": {"total_mps_per_year": 50.0, "physical_limit": {
                "total_mps_per_year": 45.0, "episode_bound_mps_per_year": 40.0}},
            "scenario": {"seeds": [0, 1], "days": 10.0, "config": {"control_interval_s": 1800.0}}}))
    (tmp_path / "suite.json").write_text(json.dumps(rec))
    return build_leaderboard(tmp_path)


def test_the_board_scores_a_recipe_as_one_row_over_its_members(tmp_path):
    """Members n0, n1, n2 (n1 released) × seeds 0, 1 on two scenarios, beside a baseline m. ΔV / ideal (ideal 50):
    s1: n0 1.0, 1.2; n1 0.9, 1.1; n2 1.4, 1.6;  s2: n0 1.1, 1.1; n1 1.0, 1.0; n2 1.2, 1.2; m 1.05 everywhere."""
    dv = {"s1": {"n0": (50, 60), "n1": (45, 55), "n2": (70, 80)}, "s2": {"n0": (55, 55), "n1": (50, 50),
                                                                        "n2": (60, 60)}}
    docs = {s: [_run(p, k, v) for p, vs in d.items() for k, v in enumerate(vs)] + [_run("m", k, 52.5)
                                                                                   for k in (0, 1)]
            for s, d in dv.items()}
    board = _board(tmp_path, docs, ["m", "n0", "n1", "n2"], {"r": (["n0", "n1", "n2"], "n1")})
    rows = {e["policy"]: e for e in board["suite_board"]}
    assert set(rows) == {"m", "n1", "r"}                    # n0, n2 on the recipe's own board only
    r = rows["r"]
    # mean over scenarios of the pooled per-scenario mean: s1 (1.0+1.2+0.9+1.1+1.4+1.6)/6 = 7.2/6, s2 6.6/6
    assert r["dv_over_ideal"]["mean"] == pytest.approx((7.2 / 6 + 6.6 / 6) / 2, rel=1e-12)
    assert (r["dv_over_ideal"]["min"], r["dv_over_ideal"]["max"]) == pytest.approx((0.9, 1.6), rel=1e-12)
    assert r["n_runs"] == 12 and r["complete"] and r["recipe_members"] == ["n0", "n1", "n2"]
    pooled = {"s1": [1.0, 1.2, 0.9, 1.1, 1.4, 1.6], "s2": [1.1, 1.1, 1.0, 1.0, 1.2, 1.2]}
    want = stratified_bootstrap(pooled, "iqm", reps=2000, seed=0)
    got = r["dv_over_ideal_iqm"]
    assert (got["point"], got["low"], got["high"]) == pytest.approx(want, rel=1e-12)
    assert rows["n1"]["released_of"] == "r" and "recipe_members" not in rows["m"]
    assert [e["policy"] for e in board["suite_board"] if e["rank"]] == ["n1", "m", "r"]  # 1.0, 1.05, 1.15
    mb = board["recipes"]["r"]["member_board"]
    assert [(e["policy"], e["rank"]) for e in mb] == [("n1", 1), ("n0", 2), ("n2", 3)]
    assert release_choice(board, "r") == "n1"
    assert {e["policy"] for e in board["scenario_boards"]["s1"]} == {"m", "n1", "r"}
    with pytest.raises(ValueError, match="no recipe 'zz' on the board of 'validation'"):
        release_choice(board, "zz")


def test_the_release_rule_passes_over_a_cheaper_member_with_a_wider_error(tmp_path):
    """A member that spends less but holds an axis only to 0.06° (inside the ±0.1° window, no violation) is ranked
    first by ΔV, and the rule picks the next one: both axes within ±0.05° in every run."""
    docs = {"s1": [_run("n0", 0, 40, lat=0.03), _run("n0", 1, 40, lat=0.06), _run("n1", 0, 45, lon=0.05),
                   _run("n1", 1, 45), _run("n2", 0, 44, lon=0.0501), _run("n2", 1, 44)]}
    board = _board(tmp_path, docs, ["n0", "n1", "n2"], {"r": (["n0", "n1", "n2"], None)})
    mb = board["recipes"]["r"]["member_board"]
    assert [(e["policy"], e["rank"]) for e in mb] == [("n0", 1), ("n2", 2), ("n1", 3)]
    assert release_choice(board, "r") == "n1"  # 0.05° is within the target, 0.0501° and 0.06° are not
    assert f"±{RELEASE_MAX_ERR_DEG}°" in RELEASE_RULE and RELEASE_MAX_ERR_DEG == 0.05


def test_a_recipe_with_a_seed_that_left_the_window_or_ended_early_is_not_ranked(tmp_path):
    docs = {"s1": [_run("n0", 0, 50), _run("n0", 1, 50), _run("n1", 0, 40, viol=3, lon=0.12), _run("n1", 1, 40),
                   _run("m", 0, 55), _run("m", 1, 55)]}
    board = _board(tmp_path, docs, ["m", "n0", "n1"], {"r": (["n0", "n1"], None)})
    r = next(e for e in board["suite_board"] if e["policy"] == "r")
    assert r["rank"] is None and r["status"] == "3 violations" and r["violations"] == {"total": 3, "max": 3}
    assert release_choice(board, "r") == "n0"      # the rule passes over the seed that left the window
    docs["s1"][0] = _run("n0", 0, 50, days=3.0)    # and a member that ended early makes the recipe incomplete
    for f in tmp_path.iterdir():
        (f / "metrics.json").unlink() if f.is_dir() else f.unlink()
        f.rmdir() if f.is_dir() else None
    board = _board(tmp_path, docs, ["m", "n0", "n1"], {"r": (["n0", "n1"], None)})
    r = next(e for e in board["suite_board"] if e["policy"] == "r")
    assert r["rank"] is None and not r["complete"] and r["dv_over_ideal_iqm"] is None
    assert r["status"] == "ended early on 1 of 1 scenarios: s1"
    s1 = next(e for e in board["scenario_boards"]["s1"] if e["policy"] == "r")
    assert s1["status"] == "ended early: n0 seed 0 at day 3.0 of 10"
    assert release_choice(board, "r") is None


def test_report_records_a_recipe_on_a_copy_of_the_test_report(tmp_path, monkeypatch):
    """evaluate.py --report DIR --recipe NAME=ppo on a copy of docs/reports/test: suite.json records the recipe, the
    leaderboard scores it, recipes.md lists its member's seed and command."""
    import shutil

    import agents.benchmark.cli as cli

    dst = tmp_path / "test"
    shutil.copytree(ROOT / "docs" / "reports" / "test", dst, ignore=shutil.ignore_patterns("traces", "*.png"))
    monkeypatch.chdir(ROOT)
    monkeypatch.setattr(cli, "write_suite_page", lambda f: __import__(
        "agents.benchmark.pages", fromlist=["x"]).write_suite_page(f, scenarios=False, plot=False))
    assert cli.main(["--report", str(dst), "--recipe", "one=ppo"]) == 0
    rec = json.loads((dst / "suite.json").read_text())
    assert [m["seed"] for m in rec["recipes"]["one"]["members"]] == [2] and rec["recipes"]["one"]["released"] == "ppo"
    board = json.loads((dst / "leaderboard.json").read_text())
    row = next(e for e in board["suite_board"] if e["policy"] == "one")
    ppo = next(e for e in board["suite_board"] if e["policy"] == "ppo")
    assert row["dv_over_ideal"] == ppo["dv_over_ideal"] and ppo["released_of"] == "one"
    md = (dst / "recipes.md").read_text()
    assert "| ppo (released) | 2 | 18 | yes |" in md and "agents/released/ppo/config.yaml" in md
    assert "one (recipe: 1 training seed)" in (dst / "report.md").read_text()
