"""The recipes page of a suite folder: each learned recipe's statistics over its training seeds beside the classical
policies', with a performance profile (``recipes.md``, ``recipes.json``, ``recipes.png``).

``python evaluate.py --report DIR --recipe NAME=POLICY,POLICY,...`` writes it for the policies of a suite run (each
a network of one training seed). The references are every ranked baseline of the board; "best classical" is the
best-ranked of them other than the MPCs (the heuristics: target point method, LQR).
"""
from __future__ import annotations

import json
from dataclasses import asdict
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

from .recipes import RecipeStats, improvement, recipe_stats
from .results import BenchmarkResult
from .stats import performance_profile
from .style import policy_styles

MPC_NAMES = ("mpc", "mpc-lat022")
TAU_STEP = 0.05  # the profile's τ range: the runs' ratios, widened to this step on each side


def profile_taus(ratios: Sequence[float], n: int = 400) -> np.ndarray:
    """The τ grid of a performance profile: from below the smallest ratio to beyond the largest (every curve rises
    from 0 to 1 inside it, whatever the policies spend)."""
    r = np.asarray([x for x in ratios if np.isfinite(x)], dtype=float)
    if r.size == 0:
        return np.linspace(0.9, 2.0, n)
    lo = np.floor(r.min() / TAU_STEP) * TAU_STEP - TAU_STEP
    hi = np.ceil(r.max() / TAU_STEP) * TAU_STEP + TAU_STEP
    return np.linspace(lo, hi, n)


def references(result: BenchmarkResult) -> tuple[list[str], str | None, str | None]:
    """(the ranked baselines, the MPC if ranked, the best-ranked heuristic)."""
    sources = {r.policy: r.policy_source for r in result.runs()}
    ranked = [r.policy for r in result.leaderboard if r.rank is not None and sources.get(r.policy) == "baseline"]
    mpc = next((p for p in ranked if p in MPC_NAMES), None)
    best = next((p for p in ranked if p not in MPC_NAMES), None)
    return ranked, mpc, best


def _ci(iv) -> str:
    return "–" if iv is None else f"{iv.point:.3f} [{iv.low:.3f}, {iv.high:.3f}]"


def write_recipe_page(folder: str | Path, recipes: Mapping[str, Sequence[str]] | None = None, reps: int = 2000,
                      seed: int = 0) -> dict[str, Path]:
    """``recipes`` (name → member policies) default: those recorded in the folder's ``suite.json``, whose members'
    seeds and training commands, the released member and the release rule's pick on this suite are written too."""
    folder = Path(folder)
    result = BenchmarkResult.from_folder(folder)
    recorded = json.loads((folder / "suite.json").read_text()).get("recipes") or {}
    board = json.loads((folder / "leaderboard.json").read_text()) if (folder / "leaderboard.json").is_file() else {}
    if recipes is None:
        recipes = {name: [m["policy"] for m in d["members"]] for name, d in recorded.items()}
    if not recipes:
        raise ValueError("no recipe given: --recipe NAME=POLICY,POLICY,...")
    ranked, mpc, best = references(result)
    learned = {name: recipe_stats(result, name, list(members), reps=reps, seed=seed)
               for name, members in recipes.items()}
    classical = {p: recipe_stats(result, p, [p], reps=reps, seed=seed) for p in ranked}

    def poi(members: Sequence[str], other: str | None) -> float | None:
        return None if other is None else improvement(result, list(members), [other])

    rows, doc = [], {"suite": result.suite, "label": result.label, "reps": reps, "seed": seed, "mpc": mpc,
                     "best_classical": best, "recipes": [], "classical": []}
    for kind, group in (("recipes", learned), ("classical", classical)):
        for name, st in group.items():
            entry = asdict(st) | {"any_seed_left_window": st.any_seed_left_window,
                                  "p_better_than_mpc": poi(st.members, mpc) if name != mpc else None,
                                  "p_better_than_best_classical": poi(st.members, best) if name != best else None}
            if kind == "recipes" and name in recorded:
                entry |= {"record": recorded[name], "release_rule_pick": _rule_pick(board, name)}
            doc[kind].append(entry)
            rows.append((kind, st, entry))
    (folder / "recipes.json").write_text(json.dumps(doc, indent=1) + "\n")

    fmt = lambda p: "–" if p is None else f"{p:.2f}"  # noqa: E731
    lines = [f"# Recipes over training seeds: {result.suite or 'scenarios'}", ""]
    if result.label:
        lines += [f"**{result.label}**", ""]
    lines += [f"Statistics over every complete run (scenarios × training seeds × noise seeds), 95 % stratified-bootstrap "
              f"intervals ({reps} resamples, by scenario), lower is better; P(better): the probability that a run of "
              f"the row spends less ΔV / ideal than a run of the reference on the same scenario (Agarwal et al. "
              f"2021). MPC: `{mpc}`; best classical heuristic: `{best}`.", "",
              "| | members | runs | ΔV / ideal: IQM [95 % CI] | mean [95 % CI] | median | ΔV / episode bound: IQM | "
              "P(better than the MPC) | P(better than the best heuristic) | worst lon / lat error (°) | violations |",
              "|---|---|---|---|---|---|---|---|---|---|---|"]
    for kind, st, e in rows:
        flag = "" if st.complete else " (a run ended early)"
        lines.append(f"| {'**' + st.name + '**' if kind == 'recipes' else st.name}{flag} | {len(st.members)} | "
                     f"{st.n_runs} | {_ci(st.dv_over_ideal_iqm)} | {_ci(st.dv_over_ideal_mean)} | "
                     f"{st.dv_over_ideal_median.point:.3f} | {_ci(st.dv_over_bound_iqm)} | "
                     f"{fmt(e['p_better_than_mpc'])} | {fmt(e['p_better_than_best_classical'])} | "
                     f"{st.worst_lon_err_deg:.3f} / {st.worst_lat_err_deg:.3f} | {st.violations} |")
    curves = {}
    for name, st in learned.items():
        rec = recorded.get(name)
        by = {m["policy"]: m for m in (rec or {}).get("members", [])}
        lines += ["", f"## {name}: each training seed", ""]
        if rec:
            lines += [f"Trained from `{rec['config'] or 'its members config.yaml'}`; released network: "
                      f"`{rec.get('released') or 'none'}`. Release rule: {rec.get('release_rule', '')}.", ""]
            pick = _rule_pick(board, name)
            if pick is not None or board.get("recipes"):
                lines += [f"On this suite (`{result.suite}`) the rule picks "
                          + (f"`{pick}`" if pick else "no member (none is ranked and within the error target)")
                          + ("" if result.suite == "validation" else " (the rule is applied on `validation` only)")
                          + ".", ""]
        lines += ["| member | training seed | runs | complete | mean ΔV / ideal | max lon error (°) | max lat error (°) "
                  "| violations | trained by |", "|---|---|---|---|---|---|---|---|---|"]
        lines += [f"| {s.policy}{' (released)' if by.get(s.policy, {}).get('released') else ''} | "
                  f"{by.get(s.policy, {}).get('seed', '–')} | {s.n_runs} | {'yes' if s.complete else 'no'} | "
                  f"{s.dv_over_ideal_mean:.3f} | {s.max_abs_lon_err_deg:.3f} | {s.max_abs_lat_err_deg:.3f} | "
                  f"{s.violations} | `{by.get(s.policy, {}).get('command', '–')}` |" for s in st.seeds]
        if st.any_seed_left_window:
            lines += ["", f"**A training seed of `{name}` left the window** (violations above)."]
        c = training_curves(st.members)
        if c:
            curves[name] = c
    lines += ["", "![performance profiles](recipes.png)", ""]
    paths = {"json": folder / "recipes.json", "md": folder / "recipes.md", "png": folder / "recipes.png"}
    if curves:
        lines += ["Training curves over the training seeds (each member's held-out evaluation reward during training, "
                  "from its `progress.csv`): the median and the range across seeds.", "",
                  "![training curves](recipes_training.png)", ""]
        paths["training_png"] = folder / "recipes_training.png"
        _training_figure(curves, paths["training_png"])
    (folder / "recipes.md").write_text("\n".join(lines))
    _profile_figure(result, learned, classical, folder / "recipes.png")
    return paths


def _rule_pick(board: Mapping, name: str) -> str | None:
    from .recipe_record import release_choice

    return release_choice(board, name) if name in (board.get("recipes") or {}) else None


def training_curves(members: Sequence[str]) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """member → (env steps, held-out evaluation reward) from its run folder's ``progress.csv``; members without one
    (a classical policy, a bare model file) are left out."""
    import csv

    from .registry import resolve_rl_path

    out = {}
    for m in members:
        path = resolve_rl_path(m)
        f = None if path is None else (path if path.is_dir() else path.parent) / "progress.csv"
        if f is None or not f.is_file():
            continue
        with open(f, newline="") as fh:
            rows = [r for r in csv.DictReader(fh) if r.get("eval/mean_reward")]
        if rows:
            out[m] = (np.array([float(r["time/total_timesteps"]) for r in rows]),
                      np.array([float(r["eval/mean_reward"]) for r in rows]))
    return out


def _training_figure(curves: Mapping[str, Mapping[str, tuple[np.ndarray, np.ndarray]]], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(curves), figsize=(6.0 * len(curves), 4.0), dpi=110, squeeze=False)
    for ax, (name, by) in zip(axes[0], curves.items()):
        # the members evaluate at the same step counts (one config); pool on the steps they all reached
        steps = sorted(set.intersection(*(set(x.tolist()) for x, _ in by.values())))
        for m, (x, y) in by.items():
            ax.plot(x / 1e6, y, lw=0.7, alpha=0.45)
        if steps:
            ys = np.array([[y[np.searchsorted(x, s)] for s in steps] for x, y in by.values()])
            xs = np.array(steps) / 1e6
            ax.fill_between(xs, ys.min(axis=0), ys.max(axis=0), color="C0", alpha=0.2, label="range over seeds")
            ax.plot(xs, np.median(ys, axis=0), color="C0", lw=2.2, label="median over seeds")
        ax.set_title(f"{name}: {len(by)} training seeds", fontsize=10)
        ax.set_xlabel("env steps (millions)")
        ax.set_ylabel("held-out evaluation reward")
        ax.grid(alpha=0.3)
        if steps:
            ax.legend(fontsize=8, loc="lower right")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def _profile_figure(result: BenchmarkResult, learned: Mapping[str, RecipeStats],
                    classical: Mapping[str, RecipeStats], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(10.0, 4.8), dpi=120)
    styles = policy_styles(list(classical) + list(learned))
    by_row = {}
    for name, st in list(classical.items()) + list(learned.items()):
        runs = {}
        for r in result.runs():
            if r.policy in st.members and r.complete and r.dv_over_ideal is not None:
                runs.setdefault(r.scenario, []).append(r.dv_over_ideal)
        by_row[name] = runs
    taus = profile_taus([x for runs in by_row.values() for v in runs.values() for x in v])
    for name, st in list(classical.items()) + list(learned.items()):
        runs = by_row[name]
        sty = styles.get(name, {})
        ax.step(taus, performance_profile(runs, taus), where="post", label=f"{name} ({len(st.members)} network"
                f"{'s' if len(st.members) != 1 else ''})" if name in learned else name,
                color=sty.get("color"), lw=2.6 if name in learned else 1.4, ls="-" if name in learned else "--")
    ax.set_xlabel("τ: ΔV / ideal ΔV")
    ax.set_ylabel("fraction of runs with ΔV / ideal ≤ τ")
    ax.set_title("Performance profiles (every scenario × seed; solid: recipes over training seeds)", fontsize=10)
    ax.set_ylim(-0.02, 1.02)
    ax.set_xlim(taus[0], taus[-1])
    ax.grid(alpha=0.3)
    # beside the axes: inside, the legend hides the profiles that rise late
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
