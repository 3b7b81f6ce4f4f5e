"""evaluate.py and agents/benchmark/: the metrics.json format, identical scenarios across policies, the arc
and violation counting, and bad input."""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from agents.benchmark.episodes import EpisodeTrace, evaluation_config, run_episode
from agents.benchmark.metrics import episode_metrics, thrust_arcs
from agents.benchmark.registry import BASELINES, make_policy

REPO = Path(__file__).resolve().parents[1]
RUN_KEYS = {"policy", "seed", "days", "dv_mps_per_year", "propellant_kg", "max_abs_lon_err_deg",
            "max_abs_lat_err_deg", "time_outside_window_frac", "violations"}


def _trace(lon, on, dt=1800.0, lat=None):
    n = len(lon)
    lon = np.asarray(lon, float)
    return EpisodeTrace("x", 0, (n - 1) * dt / 86400.0, dt, np.arange(n) * dt, lon,
                        np.zeros(n) if lat is None else np.asarray(lat, float), np.zeros(n), np.zeros((n, 3)),
                        np.linspace(0.0, 1.0, n), np.linspace(100.0, 99.0, n), np.asarray(on, float),
                        np.abs(lon) > 0.1)


def test_arcs_join_whole_steps_and_split_on_partial_ones():
    dt = 1800.0
    on = [0, dt, dt, 300, 0, 0, 500, 0, dt, dt]
    starts, durs = thrust_arcs(np.array(on, float), dt)
    # the step ending at sample k starts at (k - 1)·dt
    assert np.allclose(starts, [0.0, 5 * dt, 7 * dt])
    assert np.allclose(durs, [2 * dt + 300, 500, 2 * dt])


def test_violations_count_excursions_and_time_outside():
    lon = [0.0, 0.05, 0.12, 0.15, 0.05, -0.11, -0.05, 0.0, 0.2]
    m = episode_metrics(_trace(lon, np.zeros(len(lon))))
    assert m["violations"] == 3
    assert m["time_outside_window_frac"] == pytest.approx(4 / 8)
    assert m["max_abs_lon_err_deg"] == pytest.approx(0.2)
    assert m["dv_mps_per_year"] == pytest.approx(1.0 / (8 * 1800 / 86400) * 365.25)
    assert m["propellant_kg"] == pytest.approx(1.0)


def test_trace_round_trip(tmp_path):
    tr = _trace([0.0, 0.01, 0.02], [0, 100, 0])
    tr.save(tmp_path / "t.npz")
    back = EpisodeTrace.load(tmp_path / "t.npz")
    assert back.policy == "x" and back.seed == 0 and back.control_interval_s == 1800.0
    assert np.array_equal(back.lon_err_deg, tr.lon_err_deg) and np.array_equal(back.outside_window, tr.outside_window)


def test_policies_see_the_same_scenario():
    """Same env seed: the same injection error and the same GPS noise for every policy."""
    base = evaluation_config(None, 0.25)
    first = {}
    for name in ("none", "tpm-case2", "lqr"):
        pol, cfg = make_policy(name, base)
        tr = run_episode(pol, cfg, seed=5, name=name)
        first[name] = (tr.lon_err_deg[0], tr.rsw_dev_m[0].copy())
        assert tr.t_s[-1] == pytest.approx(0.25 * 86400.0)
    ref = first["none"]
    for name, (lon0, dev0) in first.items():
        assert lon0 == ref[0] and np.array_equal(dev0, ref[1]), name
    assert make_policy("tpm-case2", base)[1].action_mode == "pulse"


def test_unknown_policy_names_the_choices():
    with pytest.raises(ValueError, match="unknown policy 'pid'.*tpm-case1"):
        make_policy("pid", evaluation_config(None, 1.0))
    assert {"tpm-case1", "tpm-case2", "tpm-case3", "lqr"} <= set(BASELINES)


def test_default_policy_list_resolves():
    """Every name `python evaluate.py` runs by default builds (baselines, +nav variants, released agents)."""
    from agents.benchmark import cli

    names = cli.default_policies()
    assert {"tpm-case2b+nav", "lqr+nav", "lqr-raw", *RELEASED} <= set(names)
    cfg = evaluation_config(None, 1.0)
    for name in cli.DEFAULT_BASELINES:
        assert make_policy(name, cfg) is not None, name


def test_cli_smoke_writes_metrics_json(tmp_path):
    out = tmp_path / "ev"
    r = subprocess.run([sys.executable, str(REPO / "evaluate.py"), "--policy", "tpm-case2,lqr", "--days", "1",
                        "--seeds", "0,1", "--out", str(out), "--workers", "2", "--quiet"],
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    doc = json.loads((out / "metrics.json").read_text())
    runs = doc["runs"]
    assert [(x["policy"], x["seed"]) for x in runs] == [("tpm-case2", 0), ("tpm-case2", 1), ("lqr", 0), ("lqr", 1)]
    for x in runs:
        assert RUN_KEYS <= set(x)
        assert x["days"] == pytest.approx(1.0)
        assert np.isfinite(x["dv_mps_per_year"]) and x["dv_mps_per_year"] > 0.0
        assert 0.0 <= x["time_outside_window_frac"] <= 1.0 and x["violations"] >= 0
        assert (out / "traces" / f"{x['policy']}_seed{x['seed']}.npz").exists()
    assert {s["policy"] for s in doc["summary"]} == {"tpm-case2", "lqr"}
    assert doc["ideal_dv"]["ns_mps"] > 0.0 and doc["ideal_dv"]["ew_mps"] > 0.0
    assert "evaluate.py" in doc["scenario"]["command"]
    # the report
    with open(out / "metrics.csv") as f:
        lines = f.read().strip().splitlines()
    assert lines[0].startswith("policy,seed,days,") and len(lines) == 5
    md = (out / "report.md").read_text()
    assert "| tpm-case2 | 2 |" in md and "| lqr | 2 |" in md and "Ideal ΔV" in md
    assert "<table>" in (out / "report.html").read_text()
    from agents.benchmark.staging import PLOTS  # pareto first, then the board and the trace figures

    for name in PLOTS:
        png = out / f"{name}.png"
        assert png.exists() and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", name


@pytest.mark.parametrize("args, msg", [
    (["--policy", "bogus"], "unknown policy 'bogus'"),
    (["--policy", "tpm-case2+kf"], "unknown policy suffix '+kf'"),
    (["--seeds", "x"], "--seeds"),
    (["--days", "-3"], "--days"),
    (["--days", "nan"], "--days"),
    (["--config", "/nonexistent.yaml"], "nonexistent.yaml"),
    (["--epoch", "2300-01-01T00:00:00Z"], "2300"),
])
def test_cli_bad_input(tmp_path, args, msg):
    r = subprocess.run([sys.executable, str(REPO / "evaluate.py"), "--out", str(tmp_path / "o"), "--days", "1",
                        *args], capture_output=True, text=True, timeout=300)
    assert r.returncode == 2
    assert msg in r.stderr


RELEASED = sorted(p.name for p in (REPO / "agents" / "released").glob("*") if (p / "config.yaml").is_file())


@pytest.mark.parametrize("name", RELEASED)
def test_released_agents_run_in_the_evaluation(name):
    """Each released agent loads by name (agents/released/<name>/), matches the env's spaces and keeps the window
    for a day of the evaluation scenario."""
    pol, cfg = make_policy(name, evaluation_config(None, 1.0))
    tr = run_episode(pol, cfg, seed=0, name=name)
    m = episode_metrics(tr)
    assert m["days"] == pytest.approx(1.0) and np.isfinite(m["dv_mps"])
    assert m["violations"] == 0
    readme = (REPO / "agents" / "released" / name / "README.md").read_text()
    assert "python train.py" in readme


def test_merge_combines_folders_of_one_scenario(tmp_path):
    common = ["--days", "0.5", "--seeds", "0", "--quiet", "--workers", "1"]
    for name in ("tpm-case2", "lqr"):
        r = subprocess.run([sys.executable, str(REPO / "evaluate.py"), "--policy", name, "--out",
                            str(tmp_path / name), *common], capture_output=True, text=True, timeout=600)
        assert r.returncode == 0, r.stderr
    r = subprocess.run([sys.executable, str(REPO / "evaluate.py"), "--merge",
                        f"{tmp_path / 'tpm-case2'},{tmp_path / 'lqr'}", "--out", str(tmp_path / "all")],
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    doc = json.loads((tmp_path / "all" / "metrics.json").read_text())
    assert [x["policy"] for x in doc["runs"]] == ["tpm-case2", "lqr"]
    assert (tmp_path / "all" / "traces" / "lqr_seed0.npz").exists() and (tmp_path / "all" / "report.md").exists()
    # another scenario does not merge
    r = subprocess.run([sys.executable, str(REPO / "evaluate.py"), "--policy", "none", "--days", "0.25", "--seeds",
                        "0", "--quiet", "--out", str(tmp_path / "other")], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    r = subprocess.run([sys.executable, str(REPO / "evaluate.py"), "--merge",
                        f"{tmp_path / 'lqr'},{tmp_path / 'other'}", "--out", str(tmp_path / "bad")],
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 2 and "another scenario" in r.stderr


def test_cli_smoke_mode(tmp_path):
    """`python evaluate.py --smoke`: 2 days, seed 0, tpm-case2, lqr, tpm-case2+nav and every released agent."""
    r = subprocess.run([sys.executable, str(REPO / "evaluate.py"), "--smoke", "--quiet", "--out", str(tmp_path / "s")],
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    doc = json.loads((tmp_path / "s" / "metrics.json").read_text())
    assert [x["policy"] for x in doc["runs"]] == ["tpm-case2", "lqr", "tpm-case2+nav", *RELEASED]
    assert all(x["days"] == pytest.approx(2.0) and x["seed"] == 0 for x in doc["runs"])


@pytest.mark.parametrize("name", ["ppo", "sac"])
def test_agent_fast_path_gives_sb3_predict_actions_bit_for_bit(name):
    """RLPolicy skips SB3's per-call predict() overhead; its actions must be SB3's deterministic predict() exactly,
    for in-range and saturating network inputs, one row or a batch."""
    from agents.benchmark.registry import resolve_policy

    pol = resolve_policy(name, evaluation_config(days=1.0)).policy
    rng = np.random.default_rng(7)
    x = (rng.standard_normal((64, pol.model.observation_space.shape[0])) * np.r_[np.ones(32), np.full(32, 8.0)][:, None]
         ).astype(np.float32)
    want = pol.model.predict(x, deterministic=True)[0]
    assert pol._deterministic_mean is not None  # the released agents take the network-mean path, not _predict
    assert np.array_equal(pol._network_actions(x), want)
    for row in x[:4]:  # one row at a time, as an episode runs (torch's batched and single-row sums may round apart)
        assert np.array_equal(pol._network_actions(row[None]), pol.model.predict(row[None], deterministic=True)[0])
    assert np.abs(want).max() <= 1.0 and not pol.model.policy.training


def test_default_workers_come_from_geosk_workers_or_the_cores(monkeypatch, capsys):
    """evaluate.py without --workers: GEOSK_WORKERS if set (a bad value is a named error, exit 2), else min(2, cores)."""
    import os

    from agents.benchmark.cli import main as evaluate_main
    from agents.benchmark.runner import default_workers

    monkeypatch.setenv("GEOSK_WORKERS", "3")
    assert default_workers() == 3
    monkeypatch.delenv("GEOSK_WORKERS")
    assert default_workers() == min(2, os.cpu_count() or 1)
    for bad in ("0", "-2", "two", "1.5"):
        monkeypatch.setenv("GEOSK_WORKERS", bad)
        with pytest.raises(ValueError, match=f"GEOSK_WORKERS must be a positive integer, got '{bad}'"):
            default_workers()
        with pytest.raises(SystemExit) as exc:
            evaluate_main(["--policy", "lqr", "--days", "0.1", "--seeds", "0", "--out", "/nonexistent/x"])
        assert exc.value.code == 2
        assert f"GEOSK_WORKERS must be a positive integer, got '{bad}'" in capsys.readouterr().err
