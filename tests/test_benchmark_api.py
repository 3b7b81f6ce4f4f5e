"""The open benchmark: a user's policy, scenario and suite scored from Python (agents.benchmark.evaluate) and from the
command line, with the same metrics; short runs labelled as not a benchmark result; bad input named, exit 2."""
from __future__ import annotations

import json
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from agents.benchmark import BenchmarkResult, evaluate, merge
from agents.benchmark.cli import main as evaluate_main
from geosk_env.config import GeoSKConfig
from geosk_env.dynamics.ideal_dv import physical_limit

REPO = Path(__file__).resolve().parents[1]
pytestmark = pytest.mark.filterwarnings("ignore::UserWarning")  # epochs past the leap-second / EOP tables

POLICY_SOURCE = '''
import numpy as np

class Brake:
    """Thrust against the fix's along-track velocity and radial offset: a user's toy policy (not a Policy subclass)."""

    policy_env = {"action_mode": "throttle", "action_frame": "RSW"}

    def __init__(self, cfg):
        self.gain = 0.2 * 4500.0 / cfg.spacecraft_model.mass_kg

    def reset(self):
        pass

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        obs = np.asarray(obs, dtype=float)
        a = np.zeros(obs.shape[:-1] + (3,))
        a[..., 1] = -self.gain * obs[..., 4] - 0.05 * obs[..., 0]
        return np.clip(a, -1.0, 1.0).astype(np.float32), state


NOT_A_POLICY = 42


class Broken:
    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        raise ZeroDivisionError("my bug")


class NaNs:
    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        return np.full(3, np.nan, dtype=np.float32), state
'''


@pytest.fixture()
def user_module(tmp_path, monkeypatch):
    """A module ``geosk_test_userpol`` with the policy class, importable here and in spawned workers."""
    mod = tmp_path / "mods"
    mod.mkdir()
    (mod / "geosk_test_userpol.py").write_text(POLICY_SOURCE)
    monkeypatch.syspath_prepend(str(mod))
    monkeypatch.setenv("PYTHONPATH", str(mod) + ":" + str(REPO))
    return mod / "geosk_test_userpol.py"


def _strip(rows):
    return [{k: v for k, v in r.items() if k not in ("wall_s",)} for r in rows]


def test_a_user_policy_scores_the_same_from_python_and_from_the_command_line(tmp_path, user_module):
    """The policy class in a temporary module, on two scenarios for 2 days, beside a baseline: the API (a worker
    pool) and ``evaluate.py --policy module:Class`` (a subprocess) give identical runs; the result is typed and
    labelled; the run records its source and sha256."""
    res = evaluate(["geosk_test_userpol:Brake", "lqr"], scenarios=["test-143e-2034", "test-75e-2029"], days=2,
                   seeds=[0], out=tmp_path / "api", workers=2)
    assert isinstance(res, BenchmarkResult) and not res.benchmark_result
    assert res.label == "not a benchmark result: named scenarios, not a suite, 2 days, seed 0"
    assert {r.policy for r in res.leaderboard} == {"geosk_test_userpol:Brake", "lqr"}
    mine = res.runs("geosk_test_userpol:Brake")
    assert len(mine) == 2 and all(r.complete and r.days_flown == pytest.approx(2.0) for r in mine)
    assert all(r.dv_over_ideal > 0 and r.dv_mps_per_year > 0 for r in mine)
    row = mine[0].metrics
    assert row["policy_source"] == "geosk_test_userpol:Brake"
    assert list(row["policy_sha256"]) == ["geosk_test_userpol.py"] and len(row["policy_sha256"]
                                                                          ["geosk_test_userpol.py"]) == 64
    assert BenchmarkResult.from_json(res.to_json()) == res  # the model round-trips

    r = subprocess.run([sys.executable, str(REPO / "evaluate.py"), "--policy", "geosk_test_userpol:Brake,lqr",
                        "--scenario", "test-143e-2034,test-75e-2029", "--days", "2", "--seeds", "0", "--workers", "1",
                        "--quiet", "--out", str(tmp_path / "cli")], capture_output=True, text=True, timeout=900)
    assert r.returncode == 0, r.stderr
    for name in ("test-143e-2034", "test-75e-2029"):
        a = json.loads((tmp_path / "api" / name / "metrics.json").read_text())
        b = json.loads((tmp_path / "cli" / name / "metrics.json").read_text())
        assert _strip(a["runs"]) == _strip(b["runs"]), name
        assert a["ideal_dv"] == b["ideal_dv"]
    page = (tmp_path / "cli" / "report.md").read_text()
    assert "**Not a benchmark result: named scenarios, not a suite, 2 days, seed 0.**" in page


def test_a_policy_object_a_factory_and_a_file_reference(tmp_path, user_module):
    """An object flown as given, a factory called with the scenario, and path/to/file.py:Class, in one process."""
    sys.path.insert(0, str(user_module.parent))
    import geosk_test_userpol as m

    cfg = GeoSKConfig()
    res = evaluate([m.Brake(cfg), m.Brake, f"{user_module}:Brake"], days=0.25, seeds=[0], out=tmp_path / "o")
    names = [r.policy for r in res.leaderboard]
    assert names[0] != names[1] and f"{user_module}:Brake" in names
    dv = {r.policy: r.dv_mps_per_year for r in res.runs()}
    assert len(set(np.round(list(dv.values()), 9))) == 1  # the same policy three ways: the same run
    assert res.suite is None and res.label.startswith("not a benchmark result: one scenario")


def test_a_user_scenario_file_and_a_user_suite_file_run(tmp_path):
    scen = tmp_path / "my-scenario.yaml"
    scen.write_text("station_lon_deg: 100.0\nepoch: '2030-01-01T00:00:00Z'\nepisode_days: 365.0\n"
                    "spacecraft: eutelsat-115wb\n")
    suite = tmp_path / "my-suite.yaml"
    suite.write_text("mine:\n  description: a user's suite\n  scenarios: [my-scenario.yaml, test-143e-2034]\n")
    out = tmp_path / "s"
    assert evaluate_main(["--suite", str(suite), "--policy", "lqr", "--days", "0.25", "--seeds", "0", "--workers",
                          "1", "--quiet", "--no-traces", "--out", str(out)]) == 0
    rec = json.loads((out / "suite.json").read_text())
    assert rec["suite"] == "mine" and rec["done"] == ["my-scenario", "test-143e-2034"]
    assert rec["label"] == f"not a benchmark result: a user suite ({suite}), 0.25 days, seed 0"
    m = json.loads((out / "my-scenario" / "metrics.json").read_text())
    assert m["scenario"]["config"]["station_lon_deg"] == 100.0 and m["scenario"]["config"]["spacecraft"] == \
        "eutelsat-115wb"
    out2 = tmp_path / "one"
    assert evaluate_main(["--scenario", str(scen), "--policy", "lqr", "--days", "0.25", "--seeds", "0",
                          "--workers", "1", "--quiet", "--no-traces", "--no-report", "--out", str(out2)]) == 0
    assert json.loads((out2 / "suite.json").read_text())["done"] == ["my-scenario"]


def test_merge_puts_a_user_run_beside_a_suite_run(tmp_path, user_module):
    common = ["--scenario", "test-143e-2034", "--days", "0.25", "--seeds", "0", "--workers", "1", "--quiet",
              "--no-traces"]
    assert evaluate_main(common + ["--policy", "lqr,tpm-case2b", "--out", str(tmp_path / "ours")]) == 0
    assert evaluate_main(common + ["--policy", "geosk_test_userpol:Brake", "--out", str(tmp_path / "mine")]) == 0
    assert evaluate_main(["--merge", f"{tmp_path / 'ours'},{tmp_path / 'mine'}", "--out", str(tmp_path / "all")]) == 0
    res = BenchmarkResult.from_folder(tmp_path / "all")
    assert {r.policy for r in res.leaderboard} == {"lqr", "tpm-case2b", "geosk_test_userpol:Brake"}
    runs = {r.policy: r for r in res.runs()}
    assert runs["geosk_test_userpol:Brake"].metrics["policy_source"] == "geosk_test_userpol:Brake"
    ours = json.loads((tmp_path / "ours" / "test-143e-2034" / "metrics.json").read_text())["runs"]
    assert _strip([r.metrics for r in res.runs("lqr")]) == _strip([r for r in ours if r["policy"] == "lqr"])
    with pytest.raises(ValueError, match="appear in more than one folder"):
        merge([tmp_path / "ours", tmp_path / "all"], tmp_path / "again")
    assert evaluate_main(["--merge", f"{tmp_path / 'ours'},{tmp_path / 'ours'}", "--out", str(tmp_path / "x")]) == 2
    # --replace: a policy re-flown in a later folder keeps that folder's runs; --drop leaves a policy out; both said
    assert evaluate_main(["--merge", f"{tmp_path / 'all'},{tmp_path / 'ours'}", "--replace", "--drop", "tpm-case2b",
                          "--out", str(tmp_path / "again")]) == 0
    again = BenchmarkResult.from_folder(tmp_path / "again")
    assert _strip([r.metrics for r in again.runs("lqr")]) == _strip([r for r in ours if r["policy"] == "lqr"])
    assert len(again.runs("lqr")) == 1 and {r.policy for r in again.leaderboard} == runs.keys() - {"tpm-case2b"}
    rec = json.loads((tmp_path / "again" / "suite.json").read_text())
    assert rec["dropped"] == ["tpm-case2b"] and rec["replaced"] == {"lqr": [str(tmp_path / "all")]}
    scn = json.loads((tmp_path / "again" / "test-143e-2034" / "metrics.json").read_text())
    assert scn["dropped"] == ["tpm-case2b"] and scn["replaced"] == {"lqr": [str(tmp_path / "all" / "test-143e-2034")]}
    # a replaced policy keeps its place (first in 'all'), in the runs as in the policy list
    assert [r["policy"] for r in scn["runs"]] == scn["scenario"]["policies"] == ["lqr", "geosk_test_userpol:Brake"]
    with pytest.raises(ValueError, match=r"cannot drop \['nope'\]: not a policy"):
        merge([tmp_path / "ours", tmp_path / "mine"], tmp_path / "y", drop=["nope"])
    assert evaluate_main(["--drop", "lqr", "--out", str(tmp_path / "z")]) == 2  # --drop without --merge


@pytest.mark.parametrize("args, msg", [
    (["--policy", "geosk_no_such_module:Policy"], "cannot import module 'geosk_no_such_module'"),
    (["--policy", "geosk_test_userpol:NOT_A_POLICY"], "is not a policy: int has no predict(obs) method"),
    (["--policy", "geosk_test_userpol:Missing"], "has no attribute 'Missing'"),
    (["--policy", "/nonexistent/pol.py:Policy"], "policy file not found: /nonexistent/pol.py"),
    (["--scenario", "BADSCEN"], "unknown GeoSK config key(s) ['stationlon_deg']"),
    (["--suite", "/nonexistent/suite.yaml"], "suite file not found"),
    (["--scenario", "test-143e-2034", "--policy", "geosk_test_userpol:NOT_A_POLICY"], "is not a policy"),
    (["--policy", "geosk_test_userpol:Broken"],
     "policy 'geosk_test_userpol:Broken' failed in predict() at step 0 (day 0.00): ZeroDivisionError: my bug"),
    (["--policy", "geosk_test_userpol:NaNs"], "nan"),
    (["--config", "BADYAML"], "not valid YAML"),
    (["--scenario", "BADYAML"], "not valid YAML"),
    (["--suite", "BADYAML"], "not valid YAML"),
])
def test_bad_user_input_is_named_exit_2_nothing_written(tmp_path, user_module, args, msg):
    bad = tmp_path / "bad.yaml"
    bad.write_text("stationlon_deg: 10.0\n")
    broken = tmp_path / "broken.yaml"
    broken.write_text("episode_days: [1\n")
    args = [str(bad) if a == "BADSCEN" else str(broken) if a == "BADYAML" else a for a in args]
    out = tmp_path / "o"
    r = subprocess.run([sys.executable, str(REPO / "evaluate.py"), "--days", "0.1", "--seeds", "0", "--out", str(out),
                        *args], capture_output=True, text=True, timeout=300)
    assert r.returncode == 2, r.stderr
    assert msg in r.stderr and "Traceback" not in r.stderr
    assert not out.exists()


def test_a_short_run_never_replaces_a_benchmark_result(tmp_path):
    """A folder whose suite.json is a complete benchmark run refuses a run that is not one."""
    out = tmp_path / "test"
    out.mkdir()
    (out / "suite.json").write_text(json.dumps({"suite": "test", "source": "suites.yaml", "seeds": [0, 1, 2],
                                                "days": None, "scenarios": [{"name": "a", "days": 365.0}],
                                                "done": ["a"]}))
    assert evaluate_main(["--suite", "test", "--policy", "lqr", "--days", "2", "--seeds", "0", "--out", str(out),
                          "--quiet"]) == 2
    assert json.loads((out / "suite.json").read_text())["done"] == ["a"]


def test_protocol_labels():
    from agents.benchmark.protocol import scenario_label, suite_label

    scen = [{"name": n, "days": 365.0, "own_days": 365.0} for n in "abc"]
    assert suite_label({"suite": "test", "source": "suites.yaml", "days": None, "seeds": [0, 1, 2],
                        "scenarios": scen}) == (True, "")
    assert suite_label({"suite": "test", "source": "suites.yaml", "days": 2.0, "seeds": [0],
                        "scenarios": scen}) == (False, "not a benchmark result: 2 days, seed 0")
    # --days equal to every scenario's own length is the protocol's length
    assert suite_label({"suite": "test", "source": "suites.yaml", "days": 365.0, "seeds": [0, 1, 2, 3],
                        "scenarios": scen})[0]
    assert suite_label({"suite": "mine", "source": "x.yaml", "days": None, "seeds": [0, 1, 2],
                        "scenarios": scen}) == (False, "not a benchmark result: a user suite (x.yaml)")
    assert suite_label({"suite": "test", "source": "suites.yaml", "shipped": False, "days": None, "seeds": [0, 1, 2],
                        "scenarios": scen}) == (False, "not a benchmark result: scenario files that are not the "
                                                       "benchmark's")
    assert scenario_label(365.0, [0, 1, 2]).startswith("not a benchmark result: one scenario")
    assert scenario_label(2.0, [0]).endswith("2 days, seed 0")


def test_a_two_day_yardstick_is_the_two_day_one():
    """A 2-day run is scored against its own span: the limit's secular N–S term is v·|b|·span for the 2 days
    (analytic), its per-year rate matches the one-year figure scaled (the secular rates are fitted over a year in
    both, so the N–S term per year agrees to rounding; the arc and E–W terms to a few %), and the episode bound
    subtracts the start offset and the box credit of those 2 days."""
    cfg = GeoSKConfig(episode_days=2.0)
    two, year = physical_limit(cfg, 2.0), physical_limit(cfg, 365.0)
    assert two.days == 2.0
    v_b = year.ns_true_mps / (365.0 * 86400.0)  # v·|b| [m/s per s] from the year's figure
    assert two.ns_true_mps == pytest.approx(v_b * 2.0 * 86400.0, rel=1e-9)  # the same rate × the 2-day span
    assert two.per_year(two.ns_true_mps) == pytest.approx(year.per_year(year.ns_true_mps), rel=1e-9)
    assert two.limit_mps_per_year == pytest.approx(year.limit_mps_per_year, rel=0.05)
    assert two.limit_mps == pytest.approx(year.limit_mps * 2.0 / 365.0, rel=0.05)
    assert two.episode_bound_mps == pytest.approx(max(two.limit_mps - two.ns_start_offset_mps
                                                      - two.ns_box_credit_mps, 0.0))
    assert two.ns_box_credit_mps <= two.ns_true_mps  # never more credit than the span's own secular drift


def test_a_two_day_report_carries_the_label_and_its_own_limit(tmp_path):
    out = tmp_path / "short"
    assert evaluate_main(["--policy", "lqr", "--days", "2", "--seeds", "0", "--out", str(out), "--quiet",
                          "--no-traces"]) == 0
    doc = json.loads((out / "metrics.json").read_text())
    assert doc["scenario"]["label"] == ("not a benchmark result: one scenario, not a suite (the benchmark: "
                                        "evaluate.py --suite test), 2 days, seed 0")
    pl = doc["ideal_dv"]["physical_limit"]
    assert pl["days"] == 2.0
    ref = physical_limit(GeoSKConfig(episode_days=2.0, epoch_range_days=0.0), 2.0, 0.05)
    assert pl["limit_mps"] == pytest.approx(ref.limit_mps, rel=1e-9)
    md = (out / "report.md").read_text()
    assert md.splitlines()[2].startswith("**Not a benchmark result: one scenario")
    assert textwrap.shorten(f"episode bound {pl['episode_bound_mps_per_year']:.1f} m/s/yr", 200) in md


def test_an_output_folder_is_claimed_by_one_evaluation(tmp_path, capsys):
    """A second writer into the same --out is refused at once (exit 2, the holder's pid named), nothing written; a
    claim that created the folder and wrote nothing removes it again."""
    import os

    from agents.benchmark.staging import LOCK_NAME, OutputLock

    out = tmp_path / "shared"
    with OutputLock(out):
        for args in (["--policy", "lqr", "--days", "0.1", "--seeds", "0"],
                     ["--scenario", "test-143e-2034", "--policy", "lqr", "--days", "0.1", "--seeds", "0"]):
            assert evaluate_main(args + ["--quiet", "--out", str(out)]) == 2
            assert f"another evaluation (pid {os.getpid()}) is writing into {out}" in capsys.readouterr().err
        assert sorted(p.name for p in out.iterdir()) == [LOCK_NAME]
    assert not out.exists()
    assert evaluate_main(["--policy", "lqr", "--days", "0.1", "--seeds", "0", "--quiet", "--no-traces",
                          "--out", str(out)]) == 0  # free again


@pytest.mark.parametrize("seeds, msg", [
    ("5-2", "seed range '5-2' is empty: its start 5 is after its end 2"),
    ("-1", "seed -1 is outside [0, 4294967295]"),
    ("4294967296", "seed 4294967296 is outside [0, 4294967295]"),
    ("0-4000000000", "holds 4000000001 seeds; at most 10000"),
    ("1,x", "not a seed or a range of seeds: 'x'"),
])
def test_seeds_in_gymnasiums_range_and_bounded(tmp_path, capsys, seeds, msg):
    with pytest.raises(SystemExit) as e:
        evaluate_main(["--policy", "lqr", "--days", "0.1", "--seeds", seeds, "--out", str(tmp_path / "o")])
    assert e.value.code == 2 and msg in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


def test_the_api_checks_seeds_too(tmp_path):
    for bad, msg in (([1.5], "must be an integer"), ([-3], "outside"), ([], "no seeds"), ([True], "integer"),
                     (range(10_001), "10001 seeds; at most 10000")):
        with pytest.raises(ValueError, match=msg):
            evaluate("lqr", seeds=bad, days=0.1, out=tmp_path / "o")
    assert not (tmp_path / "o").exists()


def test_a_run_that_runs_out_of_propellant_is_marked_and_not_ranked(tmp_path):
    """End to end: 10 g of propellant, 2 days: lqr spends it on day 0 and its episode terminates; the leaderboard
    marks it 'ended early' and ranks only the policy that flew the whole span (none, the uncontrolled drift)."""
    scen = tmp_path / "dry.yaml"
    scen.write_text("episode_days: 2.0\nspacecraft: {mass_kg: 4500.0, area_m2: 100.0, cr: 1.3, thrust_n: 0.075, "
                    "isp_s: 1544.0, propellant_kg: 0.01}\n")
    res = evaluate(["lqr", "none"], scenarios=[scen], seeds=[0], out=tmp_path / "o", traces=False, report=False)
    lqr = res.runs("lqr")[0]
    assert not lqr.complete and lqr.days_flown < 1.0 and lqr.metrics["propellant_kg"] == pytest.approx(0.01, abs=1e-6)
    row = res.row("lqr")
    assert row.rank is None and row.status == "ended early on 1 of 1 scenarios: dry"
    board = json.loads((tmp_path / "o" / "leaderboard.json").read_text())
    entry = next(e for e in board["scenario_boards"]["dry"] if e["policy"] == "lqr")
    assert entry["status"].startswith("ended early: seed 0 at day 0.")
    assert [(e.policy, e.rank) for e in res.leaderboard] == [("none", 1), ("lqr", None)]


def test_a_factory_product_declares_how_its_actions_are_played(tmp_path):
    """policy_env on the object a factory returns (not on the factory) is honoured and recorded."""
    class Pulse:
        policy_env = {"action_mode": "pulse", "action_frame": "EME2000"}

        def predict(self, obs, state=None, episode_start=None, deterministic=True):
            return np.zeros(3, dtype=np.float32), state

    res = evaluate(lambda cfg: Pulse(), days=0.1, seeds=[0], out=tmp_path / "o", traces=False, report=False,
                   name="pulse-coast")
    row = res.runs("pulse-coast")[0].metrics
    assert row["policy_env"] == Pulse.policy_env
    assert row["env_config"]["action_mode"] == "pulse" and row["env_config"]["action_frame"] == "EME2000"
