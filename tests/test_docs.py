"""The README carries the same GeoSK-v0 specification as the environment's docstring."""
from __future__ import annotations

import inspect
from pathlib import Path

from geosk_env.env import GeoSKEnv

README = Path(__file__).resolve().parents[1] / "README.md"


def test_readme_has_the_env_docstring_spec():
    doc = inspect.getdoc(GeoSKEnv)
    readme = README.read_text(encoding="utf-8")
    lines = [ln.strip() for ln in doc.splitlines() if ln.strip()]
    missing = [ln for ln in lines if not ln.startswith("## ") and ln not in readme]
    assert not missing, f"README.md lacks these lines of GeoSKEnv's docstring: {missing[:5]}"
    for header in (ln[3:] for ln in lines if ln.startswith("## ")):
        assert f"### {header}" in readme, header


def test_readme_score_your_own_policy_example_runs(tmp_path):
    """The README's Python example of scoring a policy runs as written (in a fresh interpreter, from tmp_path)."""
    import subprocess
    import sys

    readme = README.read_text(encoding="utf-8")
    sec = readme[readme.index("### Score your own policy"):]
    code = sec[sec.index("```python\n") + 10:sec.index("```\n", sec.index("```python\n") + 10)]
    assert "evaluate(" in code
    r = subprocess.run([sys.executable, "-W", "ignore", "-c", code], cwd=tmp_path, capture_output=True, text=True,
                       timeout=600, env={**__import__("os").environ, "PYTHONPATH": str(README.parent)})
    assert r.returncode == 0, r.stderr[-3000:]
    assert r.stdout.splitlines()[0] == "not a benchmark result: 2 days, seed 0"
    assert (tmp_path / "reports" / "mine" / "report.html").is_file()
