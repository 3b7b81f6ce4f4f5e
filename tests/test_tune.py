"""tune.py / agents.rl.tune: bad input is refused (exit 2) before Ray starts, a 2-trial smoke sweep of tiny
trainings writes results.csv / best.yaml / ordinary train.py run folders, a finished sweep restores, and --seeds
trains one config with several seeds. Needs the ``ray`` extra (skipped without it)."""
from __future__ import annotations

import csv
import math
import socket
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

ray = pytest.importorskip("ray")
pytest.importorskip("optuna")

from agents.rl.config import load_run_config  # noqa: E402
from agents.rl.tune import load_spec, main  # noqa: E402


@pytest.fixture(autouse=True)
def _ray_shutdown():
    yield
    if ray.is_initialized():
        ray.shutdown()


def _spec(tmp_path: Path, space: dict, **extra) -> Path:
    p = tmp_path / "spec.yaml"
    p.write_text(yaml.safe_dump({"base": "ppo.yaml", "space": space, **extra}))
    return p


def _closed_port() -> int:
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()  # nothing listens there now
    return port


@pytest.mark.parametrize("space, needle", [
    ({"algo.learnin_rate": {"loguniform": [1e-5, 1e-3]}}, "learnin_rate"),
    ({"env.reward.dv_weigth": {"uniform": [1.0, 2.0]}}, "dv_weigth"),
    ({"algo.learning_rate": {"loguniform": [0.0, 1e-3]}}, "low > 0"),
    ({"algo.learning_rate": {"uniform": [-1e-3, 1e-3]}}, "learning_rate"),  # the low bound fails the schema
    ({"algo.gamma": {"choice": [0.99, 1.5]}}, "gamma"),
    ({"algo.n_epochs": {"normal": [1, 2]}}, "normal"),
    ({"learning_rate": {"uniform": [1e-4, 2e-4]}}, "learning_rate"),  # not dotted
])
def test_bad_search_space_exits_2_before_ray(tmp_path, capsys, space, needle):
    rc = main(["--config", str(_spec(tmp_path, space)), "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert rc == 2 and needle in err, err
    assert not ray.is_initialized()  # validated before Ray started
    assert not (tmp_path / "out").exists()


def test_bad_tune_key_and_plain_config_without_seeds(tmp_path, capsys):
    spec = _spec(tmp_path, {"algo.learning_rate": {"uniform": [1e-4, 2e-4]}}, tune={"num_sample": 3})
    assert main(["--config", str(spec)]) == 2 and "num_sample" in capsys.readouterr().err
    assert main(["--config", "ppo.yaml"]) == 2 and "--seeds" in capsys.readouterr().err
    assert not ray.is_initialized()


@pytest.mark.parametrize("scheme", ["", "ray://"])
def test_address_that_does_not_answer_exits_2_quickly(tmp_path, capsys, scheme):
    addr = f"{scheme}127.0.0.1:{_closed_port()}"
    t0 = time.monotonic()
    rc = main(["--smoke", "--address", addr, "--out", str(tmp_path / "out")])
    assert rc == 2 and addr in capsys.readouterr().err
    assert time.monotonic() - t0 < 30.0  # Ray alone retries for a minute or more
    assert not ray.is_initialized()


def test_resume_of_a_folder_that_is_not_a_sweep_exits_2(tmp_path, capsys):
    (tmp_path / "notasweep").mkdir()
    (tmp_path / "notasweep" / "config.yaml").write_text("train: {}\n")
    assert main(["--resume", str(tmp_path / "notasweep")]) == 2
    assert "not a tune.py sweep folder" in capsys.readouterr().err
    assert main(["--resume", str(tmp_path / "missing")]) == 2
    assert "no sweep folder" in capsys.readouterr().err


def test_spec_is_validated_at_every_bound():
    spec = load_spec("tune_ppo.yaml")  # the shipped sweep
    keys = {d.key for d in spec.space}
    assert {"algo.learning_rate", "env.reward.dv_weight"} <= keys
    assert spec.base["train"]["total_timesteps"] == 2_000_000  # fixed: merged into the base


def test_smoke_sweep_writes_results_best_yaml_and_run_folders_then_restores(tmp_path, capsys):
    out = tmp_path / "sweep"
    # one evaluation a trial (1024 steps, the smoke eval_freq) is all the table needs
    assert main(["--smoke", "--out", str(out), "--quiet", "--num-cpus", "2", "--set", "train.total_timesteps=1024"]) == 0
    rows = list(csv.DictReader(open(out / "results.csv")))
    assert len(rows) == 2
    for r in rows:
        assert r["status"] in ("complete", "stopped")
        assert math.isfinite(float(r["best_score"])) and math.isfinite(float(r["best_dv_mps_per_year"]))
        run = Path(r["run_dir"])
        cfg = yaml.safe_load((run / "config.yaml").read_text())  # an ordinary train.py run folder
        assert cfg["algo"]["learning_rate"] == pytest.approx(float(r["algo.learning_rate"]))
        with np.load(run / "evaluations.npz") as ev:  # the reported best is that of train.py's own evaluations
            assert float(r["best_score"]) == pytest.approx(float(np.max(np.mean(ev["results"], axis=1))), rel=1e-6)
        assert (run / "best_model.zip").is_file() and any((run / "tb").iterdir())
    best = load_run_config(out / "best.yaml")  # a ready train.py --config file: the best trial's config
    assert best.algo.learning_rate == pytest.approx(float(rows[0]["algo.learning_rate"]))
    assert float(rows[0]["best_score"]) >= float(rows[1]["best_score"])
    ray.shutdown()
    # a finished sweep restores (nothing left to run) and rewrites the same table
    assert main(["--resume", str(out), "--quiet", "--num-cpus", "2"]) == 0
    again = list(csv.DictReader(open(out / "results.csv")))
    assert [r["trial_id"] for r in again] == [r["trial_id"] for r in rows]


def test_seeds_trains_one_config_with_each_seed(tmp_path, capsys):
    out = tmp_path / "seeds"
    assert main(["--seeds", "3-4", "--config", "ppo.yaml", "--smoke", "--out", str(out), "--quiet",
                 "--num-cpus", "2", "--set", "train.total_timesteps=1024"]) == 0
    rows = list(csv.DictReader(open(out / "results.csv")))
    assert sorted(int(r["train.seed"]) for r in rows) == [3, 4]
    for r in rows:
        assert yaml.safe_load((Path(r["run_dir"]) / "config.yaml").read_text())["train"]["seed"] == int(r["train.seed"])
    summary = yaml.safe_load((out / "seeds_summary.yaml").read_text())
    scores = [float(r["best_score"]) for r in rows]
    assert summary["best_score"]["min"] == pytest.approx(min(scores))
    assert summary["best_score"]["max"] == pytest.approx(max(scores))
    assert "held-out score: mean" in capsys.readouterr().out


@pytest.mark.slow
def test_interrupted_sweep_resumes_and_finishes(tmp_path):
    """Ctrl-C (SIGINT) during a 2-trial sweep run one at a time: exit 130 with the rest left for --resume, which
    finishes every trial (a trial in flight continues its run folder's checkpoint). 3072 steps a trial: the signal
    comes at the first one's first evaluation (1024), well before its end."""
    import os
    import signal
    import subprocess
    import sys

    from sigint import as_at_a_terminal

    repo = Path(__file__).resolve().parents[1]
    out = tmp_path / "sweep"
    cmd = [sys.executable, str(repo / "tune.py"), "--smoke", "--num-samples", "2", "--max-concurrent", "1",
           "--num-cpus", "2", "--quiet", "--set", "train.total_timesteps=3072"]
    env = dict(os.environ, PYTHONPATH=str(repo))
    proc = subprocess.Popen(cmd + ["--out", str(out)], cwd=repo, env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True, preexec_fn=as_at_a_terminal)
    deadline = time.monotonic() + 240
    while time.monotonic() < deadline and not list((out / "runs").glob("*/evaluations.npz")):
        time.sleep(1.0)  # the first trial has reported at least once
    proc.send_signal(signal.SIGINT)
    log, _ = proc.communicate(timeout=180)
    assert proc.returncode == 130, log
    assert "--resume" in log
    done = subprocess.run([sys.executable, str(repo / "tune.py"), "--resume", str(out), "--quiet", "--num-cpus", "2"],
                          cwd=repo, env=env, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stdout + done.stderr
    rows = list(csv.DictReader(open(out / "results.csv")))
    assert len(rows) == 2 and all(r["status"] in ("complete", "stopped") for r in rows), rows
    assert all(math.isfinite(float(r["best_score"])) for r in rows)


def test_trial_env_threads_follow_cpus_per_trial():
    """A 1-CPU trial steps its batched env on 1 thread (GeoSKVectorEnv would otherwise use every core)."""
    import os
    import subprocess
    import sys

    if (os.cpu_count() or 1) < 2:
        pytest.skip("one core: the env uses one thread anyway")
    code = ("from agents.rl.tune import limit_env_threads; limit_env_threads(1.0)\n"
            "from geosk_env.vector import GeoSKVectorEnv\n"
            "print(GeoSKVectorEnv(num_envs=16, episode_days=1.0).engine.n_threads)")
    repo = Path(__file__).resolve().parents[1]
    out = subprocess.run([sys.executable, "-c", code], cwd=repo, capture_output=True, text=True, timeout=300,
                         env={**os.environ, "PYTHONPATH": str(repo)})
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip().splitlines()[-1] == "1"


def test_a_trials_status_comes_from_its_run_folder(tmp_path):
    """Tune may call a trial done whose training never finished: the run folder's train_metrics.json decides."""
    import json

    from agents.rl.tune import reconcile_status

    run = tmp_path / "t1"
    assert reconcile_status("complete", str(run)) == "error"  # no run folder at all
    run.mkdir()
    (run / "train_metrics.json").write_text(json.dumps({"status": "running"}))
    assert reconcile_status("complete", str(run)) == "interrupted"
    (run / "train_metrics.json").write_text(json.dumps({"status": "complete"}))
    assert reconcile_status("complete", str(run)) == "error"  # said complete, but no model
    (run / "model.zip").write_bytes(b"zip")
    assert reconcile_status("complete", str(run)) == "complete"
    assert reconcile_status("stopped", str(run)) == "stopped" and reconcile_status("error", str(run)) == "error"


def test_a_sweep_whose_every_trial_failed_exits_non_zero_without_best_yaml(tmp_path, capsys, monkeypatch):
    import agents.rl.tune as tune_mod

    def rows(spec, out, **kw):
        r = [{"train.seed": s, "trial_id": f"t{s}", "status": "error", "best_score": None,
              "best_dv_mps_per_year": None, "best_timesteps": None, "run_dir": ""} for s in (0, 1)]
        out.mkdir(parents=True)
        tune_mod.write_results(r, spec, out)
        return r

    monkeypatch.setattr(tune_mod, "init_ray", lambda *a, **k: None)
    monkeypatch.setattr(tune_mod, "run_sweep", rows)
    out = tmp_path / "sweep"
    assert main(["--seeds", "0-1", "--config", "ppo.yaml", "--out", str(out), "--quiet"]) == 1
    assert "every trial failed (2 of 2)" in capsys.readouterr().err
    assert not (out / "best.yaml").exists()
