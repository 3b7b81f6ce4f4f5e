"""The leaderboard of a suite run (a pure computation from its files): per scenario and over the suite, policies
ranked by ΔV / ideal among those that flew every run in full with zero violations.

>>> board = build_leaderboard(Path("reports/test"))     # reads suite.json and <scenario>/metrics.json

The files it is written to (``leaderboard.json``, ``.csv``, ``.png`` and the suite page): :mod:`agents.benchmark.pages`.

Per (scenario, policy), over the noise seeds (mean, min, max): ``dv_over_ideal`` = the run's ΔV per year / the
scenario's ideal ΔV per year (``geosk_env.dynamics.ideal_dv``: N–S + E–W, EME2000 equator); ``dv_over_bound`` the same
over the *episode bound*, the least the episode allows (``physical_limit.episode_bound_mps_per_year``: the
steady-state physical limit less the start offset and the error box a finite episode may leave unpaid; no run can
read below 1×); ΔV per year; max |lon| and |lat| error and their max, the *window error* (deg); time outside the
window; violations (total over the seeds and the most in one run). A run that ended before the span asked for
(propellant spent, a window exit with ``terminate_on_exit``) makes its policy's entry incomplete ("ended early").

Over the suite, per policy: every metric's mean = the mean over the scenarios of the per-scenario means, min/max over
every (scenario, seed) run (time outside: mean over every run); violations: total over every run.

**Ranking rule** (:func:`rank`): a policy is ranked only if it ran on every scenario of the scope with every seed,
each run over the whole span, and never left the window (zero violations in every run); ranked policies are ordered by mean ΔV / ideal (ties: the
smaller max window error). The others follow, unranked: first those that were not run everywhere, then those with
violations (fewest first), each with the reason; the references (:data:`REFERENCES`) last. A policy with
violations is therefore never ranked above one without, whatever its ΔV.
"""
from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any, Mapping, Sequence

from .protocol import suite_label

SUITE_SCOPE = "suite"


# -- the ideal and the physical limit --------------------------------------------------------------------------
def ideal_mps_per_year(ideal: Mapping[str, Any] | None) -> float | None:
    """Total ideal ΔV per year of an ``ideal_dv`` record (``IdealDeltaV.to_dict()``), None if absent."""
    if not ideal:
        return None
    v = ideal.get("total_mps_per_year")
    return float(v) if v is not None else None


def episode_bound_mps_per_year(ideal: Mapping[str, Any] | None) -> float | None:
    """The least this episode allows, per year (``physical_limit.episode_bound_mps_per_year``: the steady-state
    limit less what a finite episode may leave unpaid, its start offset and the error box), None if absent or 0."""
    sub = (ideal or {}).get("physical_limit")
    if isinstance(sub, Mapping) and sub.get("episode_bound_mps_per_year"):
        return float(sub["episode_bound_mps_per_year"])
    return None


def physical_limit_mps_per_year(ideal: Mapping[str, Any] | None) -> float | None:
    """The physical limit per year in an ``ideal_dv`` record, if it has one (keys ``physical_limit_mps_per_year``,
    ``physical_limit_total_mps_per_year`` or a ``physical_limit`` mapping with ``total_mps_per_year``), else None."""
    if not ideal:
        return None
    for key in ("physical_limit_mps_per_year", "physical_limit_total_mps_per_year"):
        if ideal.get(key) is not None:
            return float(ideal[key])
    sub = ideal.get("physical_limit")
    if isinstance(sub, Mapping) and sub.get("total_mps_per_year") is not None:
        return float(sub["total_mps_per_year"])
    if isinstance(sub, (int, float)):
        return float(sub)
    return None


# -- entries ------------------------------------------------------------------------------------------------------
def _stats(x: Sequence[float]) -> dict[str, float]:
    x = [float(v) for v in x]
    return {"mean": sum(x) / len(x), "min": min(x), "max": max(x)}


def scenario_entries(doc: Mapping[str, Any], not_run: Mapping[str, str] | None = None,
                     seeds: Sequence[int] | None = None) -> list[dict[str, Any]]:
    """One entry per policy of a scenario's ``metrics.json`` document (module docstring), plus one per policy of
    ``not_run`` (name → reason). ``seeds``: the seeds every policy must have (default: the document's)."""
    ideal = ideal_mps_per_year(doc.get("ideal_dv"))
    bound = episode_bound_mps_per_year(doc.get("ideal_dv"))
    want = sorted(set(seeds if seeds is not None else doc.get("scenario", {}).get("seeds", [])))
    asked_days = doc.get("scenario", {}).get("days")
    dt_s = float(doc.get("scenario", {}).get("config", {}).get("control_interval_s", 0.0))
    out = []
    for pol in dict.fromkeys(r["policy"] for r in doc["runs"]):
        rs = [r for r in doc["runs"] if r["policy"] == pol]
        dv = [float(r["dv_mps_per_year"]) for r in rs]
        win = [max(float(r["max_abs_lon_err_deg"]), float(r["max_abs_lat_err_deg"])) for r in rs]
        e: dict[str, Any] = {
            "policy": pol, "seeds": sorted(int(r["seed"]) for r in rs), "n_runs": len(rs),
            "dv_mps_per_year": _stats(dv),
            "dv_over_ideal": _stats([d / ideal for d in dv]) if ideal else None,
            "dv_over_bound": _stats([d / bound for d in dv]) if bound else None,
            "max_abs_lon_err_deg": _stats([r["max_abs_lon_err_deg"] for r in rs]),
            "max_abs_lat_err_deg": _stats([r["max_abs_lat_err_deg"] for r in rs]),
            "max_window_err_deg": _stats(win),
            "time_outside_window_frac": _stats([r["time_outside_window_frac"] for r in rs]),
            "violations": {"total": int(sum(int(r["violations"]) for r in rs)),
                           "max": int(max(int(r["violations"]) for r in rs))},
            "not_run": None,
        }
        missing = sorted(set(want) - set(e["seeds"]))
        # a run that ended before the span asked for (propellant spent, a window exit with terminate_on_exit):
        # its ΔV per year is not comparable with a full run's
        short = sorted((int(r["seed"]), float(r["days"])) for r in rs if not run_complete(r["days"], asked_days, dt_s))
        e["complete"] = not missing and not short
        if missing:
            e["not_run"] = f"seeds {missing} missing"
        elif short:
            e["not_run"] = "ended early: " + ", ".join(f"seed {k} at day {d:.1f} of {float(asked_days):g}"
                                                       for k, d in short)
        out.append(e)
    for pol, why in (not_run or {}).items():
        out.append({"policy": pol, "seeds": [], "n_runs": 0, "complete": False, "not_run": why,
                    "violations": {"total": 0, "max": 0}})
    return out


def aggregate(per_scenario: Mapping[str, list[dict[str, Any]]], policies: Sequence[str]) -> list[dict[str, Any]]:
    """Suite-level entries of ``policies`` from their per-scenario entries (module docstring)."""
    out = []
    for pol in policies:
        es = {s: next((e for e in ents if e["policy"] == pol), None) for s, ents in per_scenario.items()}
        ran = {s: e for s, e in es.items() if e is not None and e["n_runs"] > 0}
        missing = [s for s, e in es.items() if e is None or not e["complete"]]
        early = [s for s in missing if es[s] is not None and str(es[s].get("not_run") or "").startswith("ended early")]
        absent = [s for s in missing if s not in early]
        why = "; ".join(([f"not run on {len(absent)} of {len(es)} scenarios: " + ", ".join(absent)] if absent else [])
                        + ([f"ended early on {len(early)} of {len(es)} scenarios: " + ", ".join(early)]
                           if early else []))
        e: dict[str, Any] = {"policy": pol, "n_scenarios": len(ran), "n_runs": sum(x["n_runs"] for x in ran.values()),
                             "seeds": sorted({k for x in ran.values() for k in x["seeds"]}),
                             "complete": not missing,
                             "not_run": why or None,
                             "violations": {"total": sum(x["violations"]["total"] for x in ran.values()),
                                            "max": max((x["violations"]["max"] for x in ran.values()), default=0)}}
        if ran:
            for key in ("dv_over_ideal", "dv_over_bound", "dv_mps_per_year"):
                parts = [x[key] for x in ran.values()]
                e[key] = None if any(p is None for p in parts) else {
                    "mean": sum(p["mean"] for p in parts) / len(parts),
                    "min": min(p["min"] for p in parts), "max": max(p["max"] for p in parts)}
            for key in ("max_abs_lon_err_deg", "max_abs_lat_err_deg", "max_window_err_deg"):
                parts = [x[key] for x in ran.values()]
                e[key] = {"mean": sum(p["mean"] for p in parts) / len(parts),
                          "min": min(p["min"] for p in parts), "max": max(p["max"] for p in parts)}
            w = [(x["time_outside_window_frac"], x["n_runs"]) for x in ran.values()]
            n = sum(k for _, k in w)
            e["time_outside_window_frac"] = {"mean": sum(p["mean"] * k for p, k in w) / n,
                                             "min": min(p["min"] for p, _ in w), "max": max(p["max"] for p, _ in w)}
        out.append(e)
    return out


# Policies that are references rather than competitors: listed last, never ranked. The oracle reads the true state,
# but it is a two-arcs-a-day heuristic, not the best controller given the truth: the MPC behind the navigation
# filter spends less, so it is no bound and is not called one.
REFERENCES = {"oracle": "reference: reads the true state (not a bound; not ranked)"}


def rank(entries: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """The entries in leaderboard order with ``rank`` (1, 2, ... or None) and ``status`` set (module docstring)."""
    def key_ranked(e):
        r = e.get("dv_over_ideal") or {}
        return (r.get("mean", math.inf), (e.get("max_window_err_deg") or {}).get("max", math.inf), e["policy"])

    refs = [e for e in entries if e["policy"] in REFERENCES]
    entries = [e for e in entries if e["policy"] not in REFERENCES]
    ok = [e for e in entries if e.get("complete") and e["violations"]["total"] == 0 and e.get("dv_over_ideal")]
    ok_ids = {id(e) for e in ok}
    not_run = [e for e in entries if id(e) not in ok_ids and not e.get("complete")]
    bad = [e for e in entries if id(e) not in ok_ids and e.get("complete")]
    out = []
    for i, e in enumerate(sorted(ok, key=key_ranked), 1):
        out.append({**e, "rank": i, "status": "ranked"})
    for e in sorted(bad, key=lambda e: (e["violations"]["total"], key_ranked(e))):
        why = (f"{e['violations']['total']} violations" if e["violations"]["total"] else "no ideal ΔV")
        out.append({**e, "rank": None, "status": why})
    for e in sorted(not_run, key=lambda e: e["policy"]):
        out.append({**e, "rank": None, "status": e.get("not_run") or "incomplete"})
    for e in sorted(refs, key=key_ranked):  # listed last: a reference, not a competitor
        out.append({**e, "rank": None, "status": REFERENCES[e["policy"]]})
    return out


# -- recipes: several training seeds' networks scored as one ---------------------------------------------------
STAT_KEYS = ("dv_mps_per_year", "dv_over_ideal", "dv_over_bound", "max_abs_lon_err_deg", "max_abs_lat_err_deg",
             "max_window_err_deg", "time_outside_window_frac")
IQM_REPS = 2000


def recipe_entry(name: str, members: Sequence[str], entries: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """A recipe's entry on one scenario: the pooled runs of its members' entries (every run weighs the same: means
    weighted by runs, min/max over all). Complete only if every member flew every seed in full."""
    es = {m: next((e for e in entries if e["policy"] == m), None) for m in members}
    ran = [e for e in es.values() if e is not None and e.get("n_runs")]
    absent = [m for m, e in es.items() if e is None or not e.get("n_runs")]
    short = [e for e in ran if not e["complete"]]
    early = [f"{e['policy']} {e['not_run'].removeprefix('ended early: ')}" for e in short
             if str(e.get("not_run") or "").startswith("ended early")]
    other = [f"{e['policy']}: {e['not_run']}" for e in short if not str(e.get("not_run") or "").startswith("ended early")]
    # "ended early" first when it is the reason, as aggregate() reads it
    why = "; ".join(([f"members not run: {', '.join(absent)}"] if absent else []) + other)
    why = ("ended early: " + "; ".join(early) + (f"; {why}" if why else "")) if early else why
    out: dict[str, Any] = {"policy": name, "seeds": sorted({k for e in ran for k in e["seeds"]}),
                           "n_runs": sum(e["n_runs"] for e in ran), "complete": not why, "not_run": why or None,
                           "violations": {"total": sum(e["violations"]["total"] for e in ran),
                                          "max": max((e["violations"]["max"] for e in ran), default=0)}}
    n = out["n_runs"]
    for key in STAT_KEYS if ran else ():
        parts = [(e.get(key), e["n_runs"]) for e in ran]
        out[key] = None if any(p is None for p, _ in parts) else {
            "mean": sum(p["mean"] * k for p, k in parts) / n, "min": min(p["min"] for p, _ in parts),
            "max": max(p["max"] for p, _ in parts)}
    return out


def _iqm(scores: Mapping[str, Sequence[float]]) -> dict[str, float] | None:
    """IQM of ΔV / ideal over every run pooled, with its 95 % stratified-bootstrap interval (agents.benchmark.stats)."""
    from .stats import stratified_bootstrap

    if not scores:
        return None
    point, low, high = stratified_bootstrap(scores, "iqm", reps=IQM_REPS, seed=0)
    return {"point": point, "low": low, "high": high}


def run_complete(days_flown: float, asked_days: float | None, control_interval_s: float) -> bool:
    """Whether a run flew the whole span asked for (within one control interval: the last step may end before the
    span's end), the rule of every board and of :class:`~agents.benchmark.results.RunResult`."""
    return asked_days is None or float(days_flown) >= float(asked_days) - control_interval_s / 86400.0 - 1e-9


def _run_scores(doc: Mapping[str, Any]) -> dict[str, list[float]]:
    """policy → ΔV / ideal of each complete run of one scenario's document."""
    ideal = ideal_mps_per_year(doc.get("ideal_dv"))
    asked = doc.get("scenario", {}).get("days")
    dt_s = float(doc.get("scenario", {}).get("config", {}).get("control_interval_s", 0.0))
    out: dict[str, list[float]] = {}
    for r in doc.get("runs", []) if ideal else ():
        if run_complete(r["days"], asked, dt_s):
            out.setdefault(r["policy"], []).append(float(r["dv_mps_per_year"]) / ideal)
    return out


def with_iqm(board: list[dict[str, Any]], scores: Mapping[str, Mapping[str, Sequence[float]]],
             recipes: Mapping[str, Sequence[str]]) -> list[dict[str, Any]]:
    """Each complete entry of a suite board with ``dv_over_ideal_iqm`` (a recipe's over its members' runs)."""
    out = []
    for e in board:
        pols = recipes.get(e["policy"], [e["policy"]])
        s = {scn: [v for p in pols for v in by.get(p, [])] for scn, by in scores.items()}
        out.append({**e, "dv_over_ideal_iqm": _iqm({k: v for k, v in s.items() if v}) if e.get("complete") else None})
    return out


# -- the whole board ----------------------------------------------------------------------------------------------
def build_leaderboard(folder: Path) -> dict[str, Any]:
    """The leaderboard of a suite folder (``suite.json`` and ``<scenario>/metrics.json``)."""
    folder = Path(folder)
    rec = json.loads((folder / "suite.json").read_text())
    per: dict[str, list[dict[str, Any]]] = {}
    docs: dict[str, Any] = {}
    scen_info = []
    # the scenarios this run wrote (a folder left by an older run beside them does not count)
    done = set(rec["done"]) if "done" in rec else {s["name"] for s in rec["scenarios"]}
    for s in rec["scenarios"]:
        name = s["name"]
        path = folder / name / "metrics.json"
        not_run = rec.get("not_run", {}).get(name, {})
        if name in done and path.exists():
            doc = docs[name] = json.loads(path.read_text())
        else:  # an interrupted suite run: this scenario has no results
            doc = {"runs": [], "ideal_dv": None, "scenario": {}}
            not_run = {**{p: "not run: the suite run stopped before this scenario" for p in rec["policies"]},
                       **not_run}
        per[name] = scenario_entries(doc, not_run, rec["seeds"])
        ideal = doc.get("ideal_dv")
        scen_info.append({**s, "ideal_mps_per_year": ideal_mps_per_year(ideal),
                          "physical_limit_mps_per_year": physical_limit_mps_per_year(ideal),
                          "episode_bound_mps_per_year": episode_bound_mps_per_year(ideal),
                          "ideal_dv": ideal})
    policies = list(dict.fromkeys(list(rec["policies"]) + [e["policy"] for es in per.values() for e in es]))
    # recipes (suite.json "recipes", agents.benchmark.recipe_record): one row each, pooled over its members; a member
    # other than the released one shows on the recipe's own board only
    recipes = {name: [m["policy"] for m in d["members"]] for name, d in (rec.get("recipes") or {}).items()}
    released = {d.get("released"): name for name, d in (rec.get("recipes") or {}).items() if d.get("released")}
    hidden = {m for name, ms in recipes.items() for m in ms if m not in released}
    for ents in per.values():
        ents += [recipe_entry(name, ms, ents) for name, ms in recipes.items()]
    shown = [p for p in policies if p not in hidden] + list(recipes)
    finished = {s["name"]: per[s["name"]] for s in scen_info if s["name"] in done}
    scores = {name: _run_scores(docs.get(name, {})) for name in finished}
    has_limit = all(s["episode_bound_mps_per_year"] is not None and s["ideal_mps_per_year"] for s in scen_info)
    ratio = (sum(s["episode_bound_mps_per_year"] / s["ideal_mps_per_year"] for s in scen_info) / len(scen_info)
             if has_limit and scen_info else None)
    missing = [s["name"] for s in scen_info if s["name"] not in done]
    is_benchmark, label = suite_label(rec)
    return {"suite": rec["suite"], "description": rec.get("description", ""), "seeds": rec["seeds"],
            "benchmark_result": is_benchmark, "label": label, "partial": missing,
            "command": rec.get("command", ""), "policies": policies, "scenarios": scen_info,
            "has_limit": has_limit, "limit_ratio": ratio, "left_out_of_default": rec.get("left_out_of_default", {}),
            # an interrupted run: the suite-wide board over the scenarios that finished ("partial" lists the rest)
            "suite_board": _label(with_iqm(rank(aggregate(finished or per, shown)), scores, recipes), recipes, released),
            "scenario_boards": {name: _label(rank([e for e in ents if e["policy"] not in hidden]), recipes, released)
                                for name, ents in per.items()},
            "recipes": {name: {**rec["recipes"][name],
                               "member_board": with_iqm(rank(aggregate(finished or per, ms)), scores, {})}
                        for name, ms in recipes.items()}}


def _label(board: list[dict[str, Any]], recipes: Mapping[str, Sequence[str]],
           released: Mapping[str, str]) -> list[dict[str, Any]]:
    """Mark recipe rows (``recipe``: its members) and each recipe's released network (``released_of``)."""
    out = []
    for e in board:
        extra: dict[str, Any] = {}
        if e["policy"] in recipes:
            extra["recipe_members"] = list(recipes[e["policy"]])
        if e["policy"] in released:
            extra["released_of"] = released[e["policy"]]
        out.append({**e, **extra})
    return out
