"""The documentation says what the code does: the environment page carries the env docstring's specification, the
README's examples run, its headline table is the committed `test` leaderboard, and the layout tables name the tree."""
from __future__ import annotations

import inspect
from pathlib import Path

from geosk_env.env import GeoSKEnv

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
ENV_PAGE = ROOT / "docs" / "environment.md"


def test_environment_page_has_the_env_docstring_spec():
    doc = inspect.getdoc(GeoSKEnv)
    page = ENV_PAGE.read_text(encoding="utf-8")
    lines = [ln.strip() for ln in doc.splitlines() if ln.strip()]
    missing = [ln for ln in lines if not ln.startswith("## ") and ln not in page]
    assert not missing, f"docs/environment.md lacks these lines of GeoSKEnv's docstring: {missing[:5]}"
    for header in (ln[3:] for ln in lines if ln.startswith("## ")):
        assert f"\n## {header}\n" in page, header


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


def test_readme_headline_table_is_the_committed_test_leaderboard():
    """The README's results table is the suite board of docs/reports/test, as the report code renders it."""
    import json

    from agents.benchmark.tables import md_table, table_rows

    board = json.loads((ROOT / "docs" / "reports" / "test" / "leaderboard.json").read_text())
    assert board["benchmark_result"], "the committed test run must be a benchmark result"
    assert md_table(table_rows(board["suite_board"], board["has_limit"])) in README.read_text(encoding="utf-8")


def test_readme_is_a_guide_not_a_log():
    """No run dates, try numbers, tracker references or per-host timings in the README."""
    import re

    text = README.read_text(encoding="utf-8")
    for pattern in (r"\b20\d\d-\d\d-\d\d\b(?!T)", r"\btry \d+", r"\btries\b", r"\bissue \d+", r"#\d{2,}\b",
                    r"\d+(\.\d+)? min on \d+ cores", r"\bseed 00[0-9]\b"):
        hits = [m.group(0) for m in re.finditer(pattern, text)]
        assert not hits, (pattern, hits)
    assert len(re.sub(r"```.*?```|^\|.*$", "", text, flags=re.S | re.M).split()) < 1400


def _layout_paths() -> list[str]:
    import re

    text = (ROOT / "CONTRIBUTING.md").read_text(encoding="utf-8")
    block = text[text.index("## Layout"):text.index("## Where things are")]
    paths = []
    for line in block.splitlines():
        if not line.startswith("| `"):
            continue
        first, rest = line.split("|")[1], "|".join(line.split("|")[2:])
        dirs = re.findall(r"`([^`]+)`", first)
        paths += dirs
        base = dirs[0] if len(dirs) == 1 and dirs[0].endswith("/") else ""
        paths += [base + name for name in re.findall(r"`([a-z_0-9]+(?:\.py)?)`", rest) if base]
    return paths


def test_layout_table_names_the_tree():
    """Every path the layout table names exists, and every module of the packages is named in it."""
    paths = _layout_paths()
    missing = []
    for p in paths:
        name = p.rsplit("/", 1)[-1] if not p.endswith("/") else ""
        cands = [ROOT / p, ROOT / f"{p}.py", ROOT / name] if name else [ROOT / p]  # `evaluate.py`: the root CLI
        if not any(c.exists() for c in cands):
            missing.append(p)
    assert not missing, f"the layout table names paths that do not exist: {missing}"
    text = (ROOT / "CONTRIBUTING.md").read_text(encoding="utf-8")
    block = text[text.index("## Layout"):text.index("## Where things are")]
    unnamed = [str(m.relative_to(ROOT)) for pkg in ("geosk_env", "geosk_env/dynamics", "agents/policies", "agents/rl",
                                                    "agents/benchmark")
               for m in sorted((ROOT / pkg).glob("*.py"))
               if m.name != "__init__.py" and m.name not in block and m.stem not in block]
    assert not unnamed, f"modules the layout table does not name: {unnamed}"


def test_no_tracker_or_try_references_outside_the_journal_and_changelog():
    """Code, configs, tests and the user docs say what is and why; where a choice came from (a numbered run, a
    tracker item) belongs in the experiment journal (docs/rl.md) and CHANGELOG.md."""
    import re

    pattern = re.compile(r"\bissue[- ]\d+|\btr(?:y|ies) \d+|\bseed[- ]00\d\b|\bitems? \d+[–-]\d+\b")
    roots = ["agents", "geosk_env", "configs", "tests", "scripts", "benchmarks", "examples", "docs"]
    files = [ROOT / "README.md", ROOT / "CONTRIBUTING.md", ROOT / "Makefile", ROOT / "pyproject.toml"]
    for r in roots:
        files += [p for p in (ROOT / r).rglob("*") if p.suffix in (".py", ".yaml", ".md", ".toml")]
    hits = []
    for p in files:
        rel = p.relative_to(ROOT).as_posix()
        if rel in ("docs/rl.md",) or rel.startswith("docs/reports/") or "__pycache__" in rel:
            continue
        for n, line in enumerate(p.read_text(encoding="utf-8").splitlines(), 1):
            if pattern.search(line):
                hits.append(f"{rel}:{n}: {line.strip()[:100]}")
    assert not hits, "\n".join(hits[:20])


def test_documentation_site_builds_strictly(tmp_path):
    """`mkdocs build --strict`: every page in the nav, every link and anchor resolves, the API reference renders
    from the docstrings (the `test` extra installs MkDocs, Material and mkdocstrings)."""
    import os
    import subprocess
    import sys

    r = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "-q", "-d", str(tmp_path / "site")],
                       cwd=ROOT, capture_output=True, text=True, timeout=600,
                       env={**os.environ, "NO_MKDOCS_2_WARNING": "1"})
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    api = (tmp_path / "site" / "api" / "index.html").read_text(encoding="utf-8")
    for name in ("GeoSKEnv", "evaluate", "BenchmarkResult", "MPCPolicy", "Propagator"):
        assert f'id="{name}"' in api or name in api, name
    assert (tmp_path / "site" / "reports" / "test" / "report" / "index.html").is_file()
