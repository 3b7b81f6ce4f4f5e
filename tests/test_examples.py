"""Every script in examples/ runs as documented, in its short form, from a fresh interpreter."""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = {
    "random_agent.py": (["--days", "0.5"], ["reward terms: alive", "max |lon err|"]),
    "baseline_from_python.py": (["--days", "0.5", "--policy", "lqr+nav"], ["lqr+nav: "]),
    "score_your_policy.py": (["--days", "0.5", "--scenario", "test-143e-2027", "--out", "o"],
                             ["not a benchmark result", "HoldRadius: dv/ideal", "tpm-case2b+nav: dv/ideal"]),
    "custom_scenario.py": (["--days", "0.5", "--out", "o"], ["station 60.0 deg E", "mpc: dv/ideal"]),
    "train_small_agent.py": (["--steps", "1024", "--days", "0.5", "--runs-dir", "runs", "--out", "o"],
                             ["[train] done: 1024 timesteps", "tpm-case2b+nav: dv/ideal"]),
}


def test_every_example_is_tested():
    assert sorted(p.name for p in (ROOT / "examples").glob("*.py")) == sorted(EXAMPLES)


@pytest.mark.parametrize("script", sorted(EXAMPLES))
def test_example_runs(script, tmp_path):
    args, expected = EXAMPLES[script]
    r = subprocess.run([sys.executable, "-W", "ignore", str(ROOT / "examples" / script), *args], cwd=tmp_path,
                       capture_output=True, text=True, timeout=600,
                       env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-3000:]
    for line in expected:
        assert line in r.stdout, (line, r.stdout[-2000:])
    if "--out" in args:
        assert (tmp_path / "o" / "report.html").is_file()
