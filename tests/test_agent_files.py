"""A trained agent's files as a user gives them: a run folder's config.yaml read by the one strict reader of training
configs, damaged models and normalizers named, and releases that never overwrite, shadow or escape by accident."""
from __future__ import annotations

import importlib.util
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from agents.benchmark.cli import main as evaluate_main

REPO = Path(__file__).resolve().parents[1]
PPO = REPO / "agents" / "released" / "ppo"


@pytest.fixture()
def run_dir(tmp_path) -> Path:
    """A copy of the released PPO as a finished train.py run folder."""
    d = tmp_path / "run"
    shutil.copytree(PPO, d)
    return d


def _evaluate(run: Path, tmp_path: Path, capsys) -> tuple[int, str]:
    rc = evaluate_main(["--policy", str(run), "--days", "0.1", "--seeds", "0", "--quiet", "--out",
                        str(tmp_path / "out")])
    return rc, capsys.readouterr().err


@pytest.mark.parametrize("edit, msg", [
    (lambda d: d.update({"actt": d.pop("act")}), "unknown config section(s) ['actt']"),
    (lambda d: d["act"].update({"w_phsae": 16}), "w_phsae"),
    (lambda d: d["obs"].update({"filterr": True}), "filterr"),
])
def test_a_misspelt_section_or_key_of_a_run_config_is_an_error(run_dir, tmp_path, capsys, edit, msg):
    """An ignored ``actt:`` flew another action pipeline (94 instead of 27 m/s/yr) with exit 0."""
    cfg = yaml.safe_load((run_dir / "config.yaml").read_text())
    edit(cfg)
    (run_dir / "config.yaml").write_text(yaml.safe_dump(cfg))
    rc, err = _evaluate(run_dir, tmp_path, capsys)
    assert rc == 2 and msg in err and "config.yaml" in err
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("damage, msg", [
    (lambda d: (d / "config.yaml").write_text("env: [unclosed\n"), "not valid YAML"),
    (lambda d: (d / "best_model.zip").write_bytes((d / "best_model.zip").read_bytes()[:2000]),
     "not a loadable PPO model"),
    (lambda d: (d / "best_vecnormalize.pkl").write_bytes(b"\x80\x04garbage"), "not a loadable observation normalizer"),
])
def test_damaged_agent_files_are_named_exit_2(run_dir, tmp_path, capsys, damage, msg):
    damage(run_dir)
    rc, err = _evaluate(run_dir, tmp_path, capsys)
    assert rc == 2 and msg in err and "Traceback" not in err


def _release_module(tmp_path: Path, monkeypatch):
    import agents.release as mod

    monkeypatch.setattr(mod, "RELEASED", tmp_path / "released")
    return mod


def test_release_refuses_existing_baseline_and_escaping_names(run_dir, tmp_path, monkeypatch, capsys):
    rel = _release_module(tmp_path, monkeypatch)
    assert rel.main([str(run_dir), "mine", "--command", "python train.py"]) == 0
    first = (tmp_path / "released" / "mine" / "best_model.zip").read_bytes()
    for name, msg in (("mine", "exists"), ("lqr", "is a baseline's"), ("tpm-case2b+nav", "must match"),
                      ("../evil", "must match"), (".hidden", "must match"), ("PPO", "must match")):
        assert rel.main([str(run_dir), name]) == 2, name
        assert msg in capsys.readouterr().err, name
    assert not (tmp_path / "evil").exists()
    assert sorted(p.name for p in (tmp_path / "released").iterdir()) == ["mine"]
    # --force replaces it and keeps the old one recoverable
    (run_dir / "best_model.zip").write_bytes(PPO.joinpath("best_model.zip").read_bytes())
    assert rel.main([str(run_dir), "mine", "--force"]) == 0
    kept = list((tmp_path / "released" / rel.REPLACED).iterdir())
    assert len(kept) == 1 and kept[0].name.startswith("mine-") and (kept[0] / "best_model.zip").read_bytes() == first


def test_release_checks_the_run_before_copying(run_dir, tmp_path, monkeypatch, capsys):
    rel = _release_module(tmp_path, monkeypatch)
    cfg = yaml.safe_load((run_dir / "config.yaml").read_text())
    cfg["actt"] = cfg.pop("act")
    (run_dir / "config.yaml").write_text(yaml.safe_dump(cfg))
    assert rel.main([str(run_dir), "mine"]) == 2
    assert "unknown config section(s) ['actt']" in capsys.readouterr().err
    assert not (tmp_path / "released").exists() or not any((tmp_path / "released").iterdir())


def test_release_runs_from_the_command_line(run_dir, tmp_path):
    """``geosk-release`` is ``python -m agents.release`` (the console script goes through agents.extras)."""
    r = subprocess.run([sys.executable, "-m", "agents.release", str(run_dir), "lqr"], cwd=tmp_path,
                       capture_output=True, text=True, timeout=300, env={**__import__("os").environ,
                                                                          "PYTHONPATH": str(REPO)})
    assert r.returncode == 2 and "is a baseline's" in r.stderr
