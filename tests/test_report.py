"""Reports (agents/benchmark/pages.py, figures.py, style.py): one look per policy name in every report, the Pareto plot
first, the lead sentence and the not-a-benchmark label, the suite page, and a cheap check that report.html renders
in a real headless browser (Chromium; skipped with the reason if it is missing)."""
from __future__ import annotations

import json
import re
import shutil
import subprocess
import tempfile
from pathlib import Path

import numpy as np
import pytest

from agents.benchmark.episodes import EpisodeTrace
from agents.benchmark.metrics import episode_metrics, summarize
from agents.benchmark.cli import default_policies
from agents.benchmark.pages import lead_sentence, write_report, write_suite_page
from agents.benchmark.registry import baseline_names
from agents.benchmark.staging import PLOTS
from agents.benchmark.style import BUILTIN_STYLES, USER_STYLES, policy_style, policy_styles
from geosk_env.config import GeoSKConfig

POLICIES = ["tpm-case1", "tpm-case2", "tpm-case3", "tpm-case1b", "tpm-case2b", "tpm-case3b", "lqr", "tpm-case1+nav",
            "tpm-case2+nav", "tpm-case2b+nav", "lqr-raw", "lqr+nav", "ppo", "sac"]


def test_every_builtin_policy_has_its_own_fixed_look():
    """Every built-in name (baselines, +nav, released agents) keeps one (colour, marker) in every report, and no two
    share both; the policies of one default report all have different colours."""
    names = baseline_names() + ["ppo", "sac"]
    assert set(names) <= set(BUILTIN_STYLES), sorted(set(names) - set(BUILTIN_STYLES))
    looks = [(BUILTIN_STYLES[n]["color"], BUILTIN_STYLES[n]["marker"]) for n in names]
    assert len(set(looks)) == len(looks)
    for order in (POLICIES, list(reversed(POLICIES)), POLICIES[3:]):  # the same look whatever the set and order
        st = policy_styles(order)
        assert all(st[p] == BUILTIN_STYLES[p] for p in order)
    default = policy_styles(default_policies())
    assert len({s["color"] for s in default.values()}) == len(default)
    assert BUILTIN_STYLES["oracle"]["light"] and BUILTIN_STYLES["mpc"]["color"] != BUILTIN_STYLES["oracle"]["color"]


def test_user_policies_keep_their_look_across_reports_and_never_collide():
    a = policy_styles(["mpc", "mine:A", "other.py:B"])
    b = policy_styles(["other.py:B", "lqr", "mine:A", "third:C"])
    assert a["mine:A"] == b["mine:A"] == policy_style("mine:A") and a["other.py:B"] == b["other.py:B"]
    many = policy_styles([f"user:P{i}" for i in range(len(USER_STYLES))])
    assert len({(s["color"], s["marker"], s["ls"]) for s in many.values()}) == len(USER_STYLES)


def test_lead_sentence_names_the_winner_and_the_gap():
    def e(p, rank, r, b):
        return {"policy": p, "rank": rank, "dv_over_ideal": {"mean": r}, "dv_over_bound": {"mean": b},
                "max_window_err_deg": {"max": 0.046}}

    s = lead_sentence([e("mpc", 1, 0.97, 1.01), e("ppo", 2, 1.09, 1.12), e("oracle", None, 0.99, 1.0)])
    assert s.startswith("**mpc** leads: 0.97× the ideal ΔV (1.01× the episode bound), within 0.046°")
    assert "11.0 % less ΔV than the next, ppo (1.09×)" in s  # (1.09 - 0.97) / 1.09
    assert lead_sentence([e("oracle", None, 0.99, 1.0)]).startswith("No policy is ranked")


def _trace(policy: str, seed: int, scale: float, n: int = 97, dt: float = 1800.0) -> EpisodeTrace:
    t = np.arange(n) * dt
    rng = np.random.default_rng(seed)
    lon = scale * 0.05 * np.sin(t / 86400.0) + 0.002 * rng.standard_normal(n)
    lat = scale * 0.04 * np.cos(t / 43200.0)
    on = np.where(np.arange(n) % 8 == 1, 900.0, 0.0)
    on[0] = 0.0
    dv = np.cumsum(on) * 1e-5 * scale
    return EpisodeTrace(policy, seed, (n - 1) * dt / 86400.0, dt, t, lon, lat, 5e3 * np.sin(t / 86400.0),
                        np.zeros((n, 3)), dv, 4500.0 - dv, on, (np.abs(lon) > 0.1) | (np.abs(lat) > 0.1))


def _folder(path: Path, policies: list[str], seeds=(0, 1), epoch="2027-06-21T12:00:00Z") -> Path:
    path.mkdir(parents=True)
    (path / "traces").mkdir()
    rows = []
    for i, p in enumerate(policies):
        for k in seeds:
            tr = _trace(p, k, 0.8 + 0.4 * i / len(policies) + (1.5 if p == "tpm-case3" else 0.0))
            tr.save(path / "traces" / f"{p.replace('/', '_')}_seed{k}.npz")
            rows.append(episode_metrics(tr))
    cfg = GeoSKConfig(epoch=epoch, episode_days=2.0)
    doc = {"scenario": {"epoch": epoch, "days": 2.0, "seeds": list(seeds), "policies": policies, "command": "test",
                        "config": cfg.to_dict()},
           "ideal_dv": {"total_mps_per_year": 52.0, "ns_mps_per_year": 50.9, "ew_mps_per_year": 1.1,
                        "physical_limit": {"total_mps_per_year": 51.0, "episode_bound_mps_per_year": 49.5,
                                           "ideal_true_mps_per_year": 50.5, "arc_loss_mps_per_year": 0.2,
                                           "ecc_control_mps_per_year": 0.1, "error_target_deg": 0.05}},
           "runs": rows, "summary": summarize(rows)}
    (path / "metrics.json").write_text(json.dumps(doc))
    return path


def test_scenario_report_puts_the_pareto_plot_first(tmp_path):
    folder = _folder(tmp_path / "s", POLICIES)
    out = write_report(folder)
    md = out["md"].read_text()
    figs = re.findall(r"!\[[^]]*\]\(([^)]+)\)", md)
    assert figs[0] == "pareto.png" and figs == [f"{p}.png" for p in PLOTS]
    for f in figs:
        assert (folder / f).stat().st_size > 5000, f
    page = out["html"].read_text()
    imgs = re.findall(r'<img src="([^"]+)"', page)
    assert imgs[0] == "pareto.png" and set(imgs) == set(figs)
    assert "Leaderboard" in page and "violations" in page
    assert out["csv"].read_text().count("\n") == 1 + 2 * len(POLICIES)
    # a 2-day, single-scenario run says it is not a benchmark result, first; then who leads
    lines = [ln for ln in md.splitlines() if ln.strip()]
    assert lines[1].startswith("**Not a benchmark result: one scenario, not a suite") and "2 days" in lines[1]
    assert " leads: " in lines[2] and "ΔV / episode bound" in md
    assert page.index("Not a benchmark result") < page.index(" leads: ") < page.index("<img")


def test_suite_page(tmp_path):
    root = tmp_path / "suite"
    for name in ("a", "b"):
        _folder(root / name, ["lqr", "tpm-case2b", "tpm-case3"])
    (root / "suite.json").write_text(json.dumps({
        "suite": "t", "description": "two scenarios.", "seeds": [0, 1], "policies": ["lqr", "tpm-case2b", "tpm-case3"],
        "command": "python evaluate.py --suite t", "scenarios": [{"name": "a", "summary": "A"},
                                                                  {"name": "b", "summary": "B"}],
        "not_run": {"a": {}, "b": {}}}))
    out = write_suite_page(root)
    page = out["report_html"].read_text()
    assert re.findall(r'<img src="([^"]+)"', page) == ["pareto.png", "leaderboard.png"]
    assert "a/report.html" in page and (root / "a" / "report.html").is_file()
    assert (root / "pareto.png").stat().st_size > 5000 and (root / "leaderboard.png").stat().st_size > 5000
    assert not (root / "leaderboard.md").exists()  # one suite page: report.md
    md = out["report_md"].read_text()
    assert md.count("## Over the suite") == 1 and "**Not a benchmark result: named scenarios" not in md
    assert "**Not a benchmark result: a user suite" in md  # suite "t" is no suite of configs/suites.yaml
    board = json.loads((root / "leaderboard.json").read_text())
    assert board["benchmark_result"] is False and board["label"].startswith("not a benchmark result")


def _chromium() -> str | None:
    return shutil.which("chromium") or shutil.which("chromium-browser") or shutil.which("google-chrome")


def test_report_html_renders_in_a_headless_browser(tmp_path):
    browser = _chromium()
    if browser is None:
        pytest.skip("no chromium on PATH (Debian: apt-get install chromium): the screenshot check needs a browser")
    folder = _folder(tmp_path / "s", POLICIES[:6])
    write_report(folder)
    shot = tmp_path / "shot.png"
    subprocess.run([browser, "--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
                    "--disable-component-update", "--disable-sync", "--no-first-run",
                    f"--user-data-dir={tempfile.mkdtemp(dir=tmp_path)}", f"--screenshot={shot}",
                    "--window-size=1400,2000", (folder / "report.html").as_uri()],
                   check=True, capture_output=True, timeout=120)
    import matplotlib.image as mpimg

    img = mpimg.imread(shot)
    assert img.shape[0] == 2000 and img.shape[1] == 1400
    grey = img[..., :3].mean(axis=2)
    # the page shows more than a blank or an error page: dark text and coloured figure pixels over much of it
    assert (grey < 0.5).mean() > 0.005
    rows_with_ink = (grey < 0.9).any(axis=1).mean()
    assert rows_with_ink > 0.5
    colourful = (img[..., :3].max(axis=2) - img[..., :3].min(axis=2)) > 0.3
    assert colourful.mean() > 0.001  # the figures loaded (the page alone is black on white)
