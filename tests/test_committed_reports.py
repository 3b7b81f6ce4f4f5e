"""The committed reports (docs/reports/year, docs/reports/test) are what today's commands produce on today's files.

What the README and docs/benchmark.md quote comes from these folders, so they must not go stale silently: each
must be a complete run of its documented command (suite, seeds, policy set, full length) on the scenario files as
they are now, with the released agents' current weights (sha256), and its summary and leaderboard must be what the
code computes from its own runs. Re-running the episodes is what the command does (~20 min); these checks read the
committed files only.
"""
from __future__ import annotations

import hashlib
import json
from pathlib import Path

import pytest

from agents.benchmark.cli import default_policies, default_suite_policies
from agents.benchmark.episodes import evaluation_config
from agents.benchmark.leaderboard import build_leaderboard
from agents.benchmark.metrics import summarize
from agents.benchmark.recipe_record import release_choice, shipped_recipes
from agents.benchmark.registry import released_agents, resolve_rl_path, with_policy_env
from agents.benchmark.suites import load_suite
from geosk_env.config import GeoSKConfig
from geosk_env.ops.limit import track_yardstick

ROOT = Path(__file__).resolve().parents[1]
YEAR = ROOT / "docs" / "reports" / "year"
TEST = ROOT / "docs" / "reports" / "test"

pytestmark = pytest.mark.filterwarnings("ignore::UserWarning")  # epochs past the leap-second / EOP tables


def _json(path: Path):
    return json.loads(path.read_text())


def _roundtrip(x):
    return json.loads(json.dumps(x, default=str))


def _released_sha256() -> dict[str, dict[str, str]]:
    """The weights shipped now: every released agent and every member of a shipped recipe."""
    from agents.benchmark.jobs import agent_files_sha256, display_source

    paths = [resolve_rl_path(n) for n in released_agents()] + [
        resolve_rl_path(m) for d in shipped_recipes().values() for m in d["members"]]
    return {display_source(str(p)): agent_files_sha256(p) for p in dict.fromkeys(paths)}


def _shipped_recipe(name: str) -> dict:
    from agents.benchmark.recipe_record import parse_recipe_args

    return _roundtrip(parse_recipe_args([name])[0].to_dict())


def check_evaluation_folder(folder: Path, scenario: GeoSKConfig, days: float, policies: list[str]) -> dict:
    """One evaluation folder: the scenario flown, every (policy, seed), the weights, the summary."""
    doc = _json(folder / "metrics.json")
    sc = doc["scenario"]
    # compared as scenarios, read by today's reader: a key added after the run reads as its default (a key with
    # another value, a changed scenario file or a setting the run did not fly all fail)
    assert GeoSKConfig.from_dict(sc["config"]) == scenario, f"{folder}: flown on another scenario than the file's"
    assert float(sc["days"]) == days and sc["seeds"] == [0, 1, 2], folder
    assert sc["policies"] == policies, f"{folder}: policy set {sc['policies']} is not the command's {policies}"
    assert [(r["policy"], r["seed"]) for r in doc["runs"]] == [(p, s) for p in policies for s in (0, 1, 2)]
    sha = _released_sha256()
    for r in doc["runs"]:
        assert GeoSKConfig.from_dict(r["env_config"]) == with_policy_env(scenario, r["policy_env"], r["policy"])
        if r["policy_source"] != "baseline":  # a released agent: the weights that flew are the ones shipped now
            assert r["policy_sha256"] == sha[r["policy_source"]], (
                f"{folder}: {r['policy']} flew other weights than {r['policy_source']} has now: re-run the report")
    assert doc["summary"] == _roundtrip(summarize(doc["runs"])), f"{folder}: summary is not that of its runs"
    assert doc["ideal_dv"]["total_mps_per_year"] > 0 and doc["ideal_dv"]["physical_limit"]["total_mps_per_year"] > 0
    return doc


def test_year_report_is_the_default_command_on_todays_files():
    """docs/reports/year = `python evaluate.py --out docs/reports/year` (the default scenario, every policy)."""
    check_evaluation_folder(YEAR, evaluation_config(GeoSKConfig(), 365.0), 365.0, default_policies())


RECIPES = ("ppo-recipe", "sac-recipe")  # the shipped recipes, in the order the committed reports were merged
ALGO = {"ppo-recipe": "PPO", "sac-recipe": "SAC"}


def _with_members(policies: list[str], *recipes: str) -> list[str]:
    out = list(policies)
    for recipe in recipes:
        out += [m["policy"] for m in _shipped_recipe(recipe)["members"] if m["policy"] not in out]
    return out


def test_test_suite_report_is_the_release_command_on_todays_files():
    """docs/reports/test = `python evaluate.py --suite test --recipe ppo-recipe --recipe sac-recipe --out
    docs/reports/test`: every test scenario at full length, seeds 0-2, the suite's default policy set and the
    recipes' members, the recipes as today's files give them (each member's config and weights), and a leaderboard
    that is the one its runs give."""
    rec = _json(TEST / "suite.json")
    suite = load_suite("test")
    assert rec["suite"] == "test" and rec["days"] is None and rec["seeds"] == [0, 1, 2]
    assert [s["name"] for s in rec["scenarios"]] == suite.names and rec["done"] == suite.names
    # the set the release command flies (a merge with --replace lists a re-flown policy where its folder came)
    assert sorted(rec["policies"]) == sorted(_with_members(default_suite_policies(), *RECIPES))
    assert len(set(rec["policies"])) == len(rec["policies"])
    assert rec["recipes"] == {r: _shipped_recipe(r) for r in RECIPES}
    assert all(not why for why in rec["not_run"].values()), rec["not_run"]
    for scn in suite.scenarios:
        check_evaluation_folder(TEST / scn.name, scn.evaluation_config(), scn.days, rec["policies"])
    board = _json(TEST / "leaderboard.json")
    assert board == _roundtrip(build_leaderboard(TEST))
    assert board["benchmark_result"] is True and board["label"] == ""  # the protocol's run: no label
    for f in ("leaderboard.json", "leaderboard.csv", "leaderboard.png", "report.html", "report.md", "pareto.png",
              "recipes.md", "recipes.json", "recipes.png", "recipes_training.png"):
        assert (TEST / f).is_file(), f
    assert not (TEST / "leaderboard.md").exists()  # one suite page
    # no run reads below its episode's bound: the bound bounds
    for scn in suite.scenarios:
        doc = _json(TEST / scn.name / "metrics.json")
        bound = doc["ideal_dv"]["physical_limit"]["episode_bound_mps_per_year"]
        assert min(r["dv_mps_per_year"] for r in doc["runs"]) >= bound, scn.name


TEST_MPC_LAT = ROOT / "docs" / "reports" / "test-mpc-lat022"


def test_mpc_lat022_test_report_is_its_command_on_todays_files():
    """docs/reports/test-mpc-lat022 = `python evaluate.py --suite test --policy mpc-lat022 --out
    docs/reports/test-mpc-lat022`: the MPC held to the released PPO's latitude (the yardstick at the agent's own error
    bounds, left out of the suite's default set for time), on every test scenario at full length."""
    rec = _json(TEST_MPC_LAT / "suite.json")
    suite = load_suite("test")
    assert rec["suite"] == "test" and rec["days"] is None and rec["seeds"] == [0, 1, 2]
    assert rec["done"] == suite.names and rec["policies"] == ["mpc-lat022"]
    for scn in suite.scenarios:
        check_evaluation_folder(TEST_MPC_LAT / scn.name, scn.evaluation_config(), scn.days, ["mpc-lat022"])
    assert _json(TEST_MPC_LAT / "leaderboard.json") == _roundtrip(build_leaderboard(TEST_MPC_LAT))


VALIDATION = ROOT / "docs" / "reports" / "validation"


def test_validation_report_applies_the_release_rule_to_the_shipped_recipes():
    """docs/reports/validation = `python evaluate.py --suite validation --policy mpc,tpm-case2b+nav --recipe
    ppo-recipe --recipe sac-recipe --out docs/reports/validation`: the recipes' members on the validation suite,
    where the release rule picks each recipe's released network (agents/benchmark/recipe_record.py, RELEASE_RULE)."""
    rec = _json(VALIDATION / "suite.json")
    suite = load_suite("validation")
    assert rec["suite"] == "validation" and rec["days"] is None and rec["seeds"] == [0, 1, 2]
    assert rec["done"] == suite.names and rec["recipes"] == {r: _shipped_recipe(r) for r in RECIPES}
    assert sorted(rec["policies"]) == sorted(_with_members(["mpc", "tpm-case2b+nav"], *RECIPES))
    assert len(set(rec["policies"])) == len(rec["policies"])
    for scn in suite.scenarios:
        check_evaluation_folder(VALIDATION / scn.name, scn.evaluation_config(), scn.days, rec["policies"])
    board = _json(VALIDATION / "leaderboard.json")
    assert board == _roundtrip(build_leaderboard(VALIDATION))
    readme = (ROOT / "README.md").read_text()
    for recipe in RECIPES:
        pick = release_choice(board, recipe)
        entry = next(e for e in _json(VALIDATION / "recipes.json")["recipes"] if e["name"] == recipe)
        assert entry["release_rule_pick"] == pick and pick in (VALIDATION / "recipes.md").read_text()
        # the README says which seed the rule picks and whether that is the released network
        seed = next(m["seed"] for m in rec["recipes"][recipe]["members"] if m["policy"] == pick)
        released = next(m["seed"] for m in rec["recipes"][recipe]["members"] if m["released"])
        assert f"for `{recipe}` it picks seed {seed}" in readme, recipe
        if pick == rec["recipes"][recipe]["released"]:
            assert f"the released {ALGO[recipe]} (seed {released}) is the rule's pick" in readme
        else:
            assert f"the released {ALGO[recipe]} (seed {released}) is not the rule's pick" in readme


@pytest.mark.parametrize("suite_name", ["ops-validation", "ops-test"])
def test_ops_reports_are_their_commands_on_todays_files(suite_name):
    """docs/reports/ops-validation and docs/reports/ops-test = `python evaluate.py --suite NAME --out
    docs/reports/NAME`: the suite's own default policy set (the MPC) on every scenario at full length, seeds 0-2,
    scored against the operations track's limit."""
    folder = ROOT / "docs" / "reports" / suite_name
    rec = _json(folder / "suite.json")
    suite = load_suite(suite_name)
    assert rec["suite"] == suite_name and rec["days"] is None and rec["seeds"] == [0, 1, 2]
    assert rec["done"] == suite.names and rec["policies"] == list(suite.policies)
    for scn in suite.scenarios:
        doc = check_evaluation_folder(folder / scn.name, scn.evaluation_config(), scn.days, list(suite.policies))
        assert doc["ideal_dv"]["physical_limit"]["track"] == "ops"
        # scored against today's track limit (its terms, the firing rules' granularity among them)
        assert doc["ideal_dv"] == _roundtrip(track_yardstick(scn.evaluation_config(), float(doc["scenario"]["days"])))
    assert _json(folder / "leaderboard.json") == _roundtrip(build_leaderboard(folder))
    assert (folder / "report.md").read_text().startswith(f"# GeoSK operations track: suite {suite_name}")
