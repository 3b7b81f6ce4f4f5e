"""One evaluation job (agents/benchmark/jobs.py): trace file names, the seed and name checks with their messages,
how a policy's source is recorded, and the row of a short episode of a user policy (what flew, its checksum)."""
from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np
import pytest

from agents.benchmark import jobs
from agents.benchmark.jobs import (MAX_SEED, MAX_SEEDS, check_seeds, check_unique, display_source, run_job,
                                   trace_file_name)
from geosk_env.config import GeoSKConfig

ROOT = Path(jobs.__file__).resolve().parents[2]


def test_trace_file_names():
    assert trace_file_name("mpc", 3) == "mpc_seed3.npz"
    assert trace_file_name("runs/a\\b:c", 0) == "runs_a_b_c_seed0.npz"


def test_seeds():
    assert check_seeds([0, 5.0, np.int64(7), MAX_SEED]) == [0, 5, 7, MAX_SEED]
    assert all(type(s) is int for s in check_seeds([np.int32(1), 2.0]))
    for bad in (True, 1.5, "1", None):
        with pytest.raises(ValueError, match=rf"^a seed must be an integer, got {bad!r}$".replace("(", r"\(")):
            check_seeds([bad])
    with pytest.raises(ValueError, match=rf"^seed -1 is outside \[0, {MAX_SEED}\] \(Gymnasium's seed range\)$"):
        check_seeds([-1])
    with pytest.raises(ValueError, match=rf"^seed {MAX_SEED + 1} is outside"):
        check_seeds([MAX_SEED + 1])
    with pytest.raises(ValueError, match=r"^no seeds given$"):
        check_seeds([])
    assert len(check_seeds(range(MAX_SEEDS))) == MAX_SEEDS == 10_000
    with pytest.raises(ValueError, match=rf"^{MAX_SEEDS + 1} seeds; at most {MAX_SEEDS}$"):
        check_seeds(range(MAX_SEEDS + 1))


def test_unique_names_and_seeds():
    check_unique(["a", "b"], [0, 1])
    with pytest.raises(ValueError, match=r"^policy name\(s\) given more than once: \['a', 'b'\] \(each policy runs once "
                                         r"per seed\)$"):
        check_unique(["b", "a", "b", "a", "c"], [0])
    with pytest.raises(ValueError, match=r"^seed\(s\) given more than once: \[1, 2\]$"):
        check_unique(["a"], [2, 1, 2.0, 1, 0])
    with pytest.raises(ValueError, match=r"^policy names 'x/y' and 'x:y' would write the same trace file; rename one$"):
        check_unique(["x/y", "z", "x:y"], [0])


def test_display_source(tmp_path, monkeypatch):
    monkeypatch.chdir(ROOT / "agents")   # non-path sources are kept whatever the working folder
    assert display_source("baseline") == "baseline"
    assert display_source("pkg.mod:Cls") == "pkg.mod:Cls"
    assert display_source("python object a.B") == "python object a.B"
    assert display_source(str(ROOT / "agents" / "released" / "ppo")) == "agents/released/ppo"
    assert display_source(str(tmp_path / "run")) == str(tmp_path / "run")
    assert display_source("released/ppo") == "agents/released/ppo"     # relative to the working folder


class ThrustPolicy:
    """A constant along-track thrust fraction (0.5), in throttle mode."""

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        obs = np.asarray(obs)
        a = np.zeros(obs.shape[:-1] + (3,))
        a[..., 1] = 0.5
        return a, state


def test_row_of_a_short_user_policy_episode(tmp_path):
    f = tmp_path / "thrust_policy.py"
    f.write_text("import numpy as np\n\n"
                 "class P:\n"
                 "    def predict(self, obs, state=None, episode_start=None, deterministic=True):\n"
                 "        a = np.zeros(np.asarray(obs).shape[:-1] + (3,))\n"
                 "        a[..., 1] = 0.5\n"
                 "        return a, state\n")
    base = GeoSKConfig(episode_days=4 * 1800.0 / 86400.0).to_dict()     # four control intervals
    traces = tmp_path / "traces"
    traces.mkdir()
    row = run_job(f"{f}:P", 2, base, str(traces), verbose=False)
    assert row["policy"] == f"{f}:P" and row["seed"] == 2
    assert row["env_config"] == base and row["policy_env"] == {}
    assert row["policy_source"] == f"{f}:P"
    assert row["policy_sha256"] == {"thrust_policy.py": hashlib.sha256(f.read_bytes()).hexdigest()}
    # half of Next-ETS's thrust for 4 × 1800 s: ΔV = 0.5·F/m·t (the mass falls by 1e-5 relative)
    assert row["dv_mps"] == pytest.approx(0.5 * 0.075 / 4500.0 * 4 * 1800.0, rel=1e-4)
    assert (traces / trace_file_name(f"{f}:P", 2)).is_file()
    # an object policy: no checksum, no trace folder
    row = run_job(ThrustPolicy(), 0, base, None, verbose=False)
    assert row["policy"] == "ThrustPolicy" and "policy_sha256" not in row
    assert row["policy_source"] == f"python object {__name__}.ThrustPolicy"


def test_verbose_progress_goes_to_stderr(capsys):
    base = GeoSKConfig(episode_days=30.0, terminate_on_exit=False).to_dict()           # the progress line comes every 30 days
    run_job(ThrustPolicy(), 0, base, None, verbose=True)
    err = capsys.readouterr().err
    assert err == "  [ThrustPolicy seed 0] day 30/30\n"
    run_job(ThrustPolicy(), 0, GeoSKConfig(episode_days=30.0, terminate_on_exit=False).to_dict(), None, verbose=False)
    assert capsys.readouterr().err == ""


def _sha(path):
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def test_rows_of_a_baseline_and_of_a_released_agent():
    base = GeoSKConfig(episode_days=2 * 1800.0 / 86400.0).to_dict()
    row = run_job("none", 1, base, None, verbose=False)
    assert row["policy_source"] == "baseline" and "policy_sha256" not in row and row["dv_mps"] == 0.0
    ppo = ROOT / "agents" / "released" / "ppo"
    want = {n: _sha(ppo / n) for n in ("best_model.zip", "best_vecnormalize.pkl", "config.yaml")}
    row = run_job("ppo", 0, base, None, verbose=False)
    assert row["policy_source"] == "agents/released/ppo" and row["policy_sha256"] == want
    assert jobs.agent_files_sha256(ppo) == want
    assert jobs.agent_files_sha256(str(ppo / "best_model.zip")) == want


def test_agent_checksums_skip_the_files_a_run_does_not_have(tmp_path):
    """A run folder with a model and its config but no observation normalizer: the two files it has."""
    ppo = ROOT / "agents" / "released" / "ppo"
    for n in ("best_model.zip", "config.yaml"):
        (tmp_path / n).write_bytes((ppo / n).read_bytes())
    assert jobs.agent_files_sha256(tmp_path / "best_model.zip") == {n: _sha(ppo / n)
                                                                   for n in ("best_model.zip", "config.yaml")}
