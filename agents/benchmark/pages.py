"""The pages people read: a scenario's report and a suite's page, written from the results files.

>>> write_report("reports/eval")          # a folder evaluate.py wrote (metrics.json, traces/*.npz)
>>> write_suite_page("reports/test")      # a folder evaluate.py --suite wrote (suite.json, <scenario>/)

A scenario folder gets ``metrics.csv``, ``report.md``, ``report.html`` and the figures of
:mod:`agents.benchmark.figures`. A suite folder gets ONE page, ``report.md`` / ``report.html`` (the leaderboard
over the suite and per scenario, the Pareto plot, the leaderboard figure, a link to every scenario's report),
beside the leaderboard's data: ``leaderboard.json``, ``leaderboard.csv`` and ``leaderboard.png``. Each page opens
with the label of a run that is not a benchmark result (:mod:`agents.benchmark.protocol`) and one sentence
saying who leads and by how much (:func:`lead_sentence`).
"""
from __future__ import annotations

import html
import json
from pathlib import Path
from typing import Any, Mapping, Sequence

from .figures import leaderboard_figure, load_traces, make_plots, pareto_figure, pareto_points
from .leaderboard import (build_leaderboard, episode_bound_mps_per_year, ideal_mps_per_year, rank,
                          scenario_entries)
from .protocol import scenario_label
from .style import policy_styles
from .tables import html_table, md_table, summary_table, table_rows, write_csv, write_leaderboard_csv

CSS = ("body{font-family:sans-serif;max-width:1200px;margin:auto;padding:0 12px;color:#222}"
       "table{border-collapse:collapse;margin:8px 0 18px}td,th{border:1px solid #ccc;padding:3px 7px;font-size:13px}"
       "th{background:#f2f2f2}tr:nth-child(even) td{background:#fafafa}td:first-child{text-align:center}"
       "img{max-width:100%}figure{margin:10px 0 22px}figcaption{font-size:13px;color:#555}"
       "code{background:#f4f4f4;padding:1px 4px}.label{background:#fff3cd;border:1px solid #e0c36a;"
       "padding:6px 10px;font-weight:bold}.lead{font-size:16px}")

CAPTIONS = {
    "pareto": "ΔV / ideal against the max window error; the mean over the seeds, bars the seed range; the leader "
              "large and edged, the oracle reference light; hollow markers left the window.",
    "board": "The scenario's leaderboard: ranked by ΔV / ideal among the policies that flew every run in full with "
             "zero violations.",
    "lon_lat_time": "Daily maximum of the longitude and latitude errors against time, one panel per policy.",
    "window": "Position in the window, one panel per policy.",
    "dv": "Cumulative ΔV and the running ratio to the ideal; the thick grey line is the ideal.",
    "range": "Range deviation, one panel per policy.",
    "arcs": "Thrust-arc durations (first seed) of the policies that fire arcs.",
}


def lead_sentence(board: Sequence[Mapping[str, Any]], over: str = "") -> str:
    """Who leads a ranked board and by how much, in one sentence ('' if nothing is ranked)."""
    ranked = [e for e in board if e.get("rank")]
    if not ranked:
        return "No policy is ranked: none flew every run in full within the window."
    w = ranked[0]
    r = w["dv_over_ideal"]["mean"]
    b = (w.get("dv_over_bound") or {}).get("mean")
    s = (f"**{w['policy']}** leads{over}: {r:.2f}× the ideal ΔV" + (f" ({b:.2f}× the episode bound)" if b else "")
         + f", within {w['max_window_err_deg']['max']:.3f}° and zero violations")
    if len(ranked) > 1:
        n = ranked[1]
        r2 = n["dv_over_ideal"]["mean"]
        s += f"; {100.0 * (r2 - r) / r2:.1f} % less ΔV than the next, {n['policy']} ({r2:.2f}×)"
    return s + "."


def _page(title: str, body: str) -> str:
    return (f"<!doctype html><html><head><meta charset='utf-8'><title>{html.escape(title)}</title>"
            f"<style>{CSS}</style></head><body><h1>{html.escape(title)}</h1>{body}</body></html>\n")


def _fig_html(f: str, caption: str | None = None) -> str:
    cap = CAPTIONS.get(f[:-4], "") if caption is None else caption
    return (f'<figure><img src="{html.escape(f)}" alt="{html.escape(f[:-4])}">'
            f"<figcaption>{html.escape(cap)}</figcaption></figure>")


def _strip(t: str) -> str:
    return t.replace("**", "").replace("`", "")


def _md_to_html_p(t: str, cls: str = "") -> str:
    """A paragraph with the markdown's **bold** kept as <b>."""
    parts = html.escape(t.replace("`", "")).split("**")
    inner = "".join(f"<b>{p}</b>" if i % 2 else p for i, p in enumerate(parts))
    return f"<p class='{cls}'>{inner}</p>" if cls else f"<p>{inner}</p>"


def _label_line(label: str) -> str:
    return f"**{label[0].upper() + label[1:]}.**" if label else ""


def write_report(folder: str | Path, title: str = "GeoSK-v0 evaluation", plots: bool = True,
                 policy_order: Sequence[str] | None = None) -> dict[str, Path]:
    """Write metrics.csv, report.md, report.html and the figures into ``folder`` from its metrics.json and traces.

    ``policy_order`` orders the legends (default: the document's policy list)."""
    folder = Path(folder)
    doc = json.loads((folder / "metrics.json").read_text())
    rows = doc["runs"]
    write_csv(rows, folder / "metrics.csv")
    scen = doc["scenario"]
    cfg = scen["config"]
    ideal = doc.get("ideal_dv")
    table = summary_table(doc)
    order = list(policy_order or scen.get("policies") or [r["policy"] for r in rows])
    styles = policy_styles(order + [r["policy"] for r in rows])
    files: list[str] = []
    board = rank(scenario_entries(doc)) if ideal else []
    bound = episode_bound_mps_per_year(ideal)
    ideal_y = ideal_mps_per_year(ideal)
    bound_ratio = bound / ideal_y if (bound and ideal_y) else None
    winner = next((e["policy"] for e in board if e.get("rank") == 1), None)
    if ideal:
        hw = min(float(cfg["window"]["lon_halfwidth_deg"]), float(cfg["window"]["lat_halfwidth_deg"]))
        pareto_figure(pareto_points(doc), folder / "pareto.png", styles, hw, bound_ratio, winner=winner)
        leaderboard_figure({"limit_ratio": bound_ratio}, folder / "board.png", board, styles,
                           title="this scenario's leaderboard: ranked by ΔV / ideal among policies with zero "
                                 "violations")
        files += ["pareto.png", "board.png"]
    if plots:
        files += make_plots(load_traces(folder, rows), folder, cfg["window"], ideal, styles=styles)
    sc = cfg["spacecraft"] if isinstance(cfg["spacecraft"], str) else (
        "custom: " + ", ".join(f"{k} {v:g}" for k, v in cfg["spacecraft"].items() if isinstance(v, (int, float))))
    fm = cfg["force_model"] if isinstance(cfg["force_model"], str) else "custom"
    lon = float(cfg["station_lon_deg"])
    label = scen.get("label", scenario_label(float(scen["days"]), scen["seeds"]))
    scen_line = (f"Scenario: station {abs(lon):g}°{'E' if lon >= 0 else 'W'} {cfg['station_lat_deg']}°N, start "
                 f"{scen['epoch']}, {scen['days']:g} days, spacecraft `{sc}`, force model `{fm}`, control interval "
                 f"{cfg['control_interval_s']:g} s, window ±{cfg['window']['lon_halfwidth_deg']}° × "
                 f"±{cfg['window']['lat_halfwidth_deg']}°, GPS noise seeds {', '.join(map(str, scen['seeds']))} "
                 "(the same injection error and noise for every policy).")
    ideal_line = ""
    if ideal:
        ideal_line = (f"Ideal ΔV of this span (cancelling the secular drift, `geosk_env.dynamics.ideal_dv`): "
                      f"**{ideal['total_mps_per_year']:.1f} m/s/yr** = {ideal['ns_mps_per_year']:.1f} N–S + "
                      f"{ideal['ew_mps_per_year']:.2f} E–W (EME2000 equator, E–W separate)")
        pl = ideal.get("physical_limit") or {}
        if pl:
            ideal_line += (f"; against the true equator of date with E–W folded into the N–S burns "
                           f"{pl['ideal_true_mps_per_year']:.1f}; steady-state physical limit "
                           f"{pl['total_mps_per_year']:.1f} m/s/yr (+ finite arcs {pl['arc_loss_mps_per_year']:.2f} "
                           f"and eccentricity control {pl['ecc_control_mps_per_year']:.2f} at "
                           f"±{pl['error_target_deg']:g}°); **episode bound "
                           f"{pl['episode_bound_mps_per_year']:.1f} m/s/yr**, the least this episode allows (the "
                           "limit less its start offset and the error box; "
                           "`geosk_env.dynamics.ideal_dv.physical_limit`)")
        ideal_line += "."
    lead = lead_sentence(board) if board else ""
    lines = [f"# {title}", ""] + ([_label_line(label), ""] if label else []) + ([lead, ""] if lead else []) + \
        [scen_line, ""] + ([ideal_line, ""] if ideal_line else [])
    if board:
        lines += ["Leaderboard (ranked by ΔV / ideal among the policies that flew every run in full with zero "
                  "violations; mean [min, max] over the seeds):", "", md_table(table_rows(board, bool(bound))), ""]
    lines += ["All metrics, mean [min, max] across seeds:", "", md_table(table), ""]
    if scen.get("command"):
        lines += ["Reproduce:", "", "```bash", scen["command"], "```", ""]
    for f in files:
        lines += [f"![{f[:-4]}]({f})", ""]
    (folder / "report.md").write_text("\n".join(lines))
    body = (_md_to_html_p(_label_line(label), "label") if label else "") + \
        (_md_to_html_p(lead, "lead") if lead else "") + f"<p>{html.escape(_strip(scen_line))}</p>" + \
        (_md_to_html_p(ideal_line) if ideal_line else "")
    if files:
        body += _fig_html(files[0])
    if board:
        body += "<h2>Leaderboard</h2>" + html_table(table_rows(board, bool(bound)))
    body += "<h2>All metrics</h2><p>Mean [min, max] across seeds.</p>" + html_table(table)
    if scen.get("command"):
        body += f"<p>Reproduce: <code>{html.escape(scen['command'])}</code></p>"
    body += "".join(_fig_html(f) for f in files[1:])
    (folder / "report.html").write_text(_page(title, body))
    return {"csv": folder / "metrics.csv", "md": folder / "report.md", "html": folder / "report.html"}


def suite_scenario_title(suite: str, scenario: str) -> str:
    return f"{suite} / {scenario}"


SUITE_FILES = ("leaderboard.json", "leaderboard.csv", "leaderboard.png", "pareto.png", "report.md", "report.html")


def write_suite_page(folder: str | Path, scenarios: bool = True, plot: bool = True) -> dict[str, Path]:
    """The page and leaderboard files of a suite run (module docstring); with ``scenarios``, rewrites each
    scenario's report too. Needs ``suite.json`` and the scenario folders."""
    folder = Path(folder)
    board = build_leaderboard(folder)
    (folder / "leaderboard.json").write_text(json.dumps(board, indent=1) + "\n")
    write_leaderboard_csv(board, folder / "leaderboard.csv")
    rec = json.loads((folder / "suite.json").read_text())
    order = list(rec["policies"])
    styles = policy_styles(order)
    for s in board["scenarios"] if scenarios else ():
        sub = folder / s["name"]
        if (sub / "metrics.json").exists() and s["name"] not in board["partial"]:
            write_report(sub, title=suite_scenario_title(board["suite"], s["name"]), plots=(sub / "traces").is_dir(),
                         policy_order=order)
    bound_ratio = board["limit_ratio"]
    winner = next((e["policy"] for e in board["suite_board"] if e.get("rank") == 1), None)
    points = [{"policy": e["policy"], "x": e["max_window_err_deg"], "y": e["dv_over_ideal"],
               "violations": e["violations"]["total"]}
              for e in board["suite_board"] if e.get("n_runs") and e.get("dv_over_ideal") and e.get("complete")]
    hw = 0.1
    flown = [json.loads((folder / s["name"] / "metrics.json").read_text())["scenario"].get("config", {})
             for s in board["scenarios"]
             if (folder / s["name"] / "metrics.json").exists() and s["name"] not in board["partial"]]
    cfgs = [w for w in (c.get("window") for c in flown) if w]
    ops = any(c.get("thrusters") is not None for c in flown)  # the operations track (docs/operations.md)
    if cfgs:
        hw = min(min(float(w["lon_halfwidth_deg"]), float(w["lat_halfwidth_deg"])) for w in cfgs)
    figs = []
    if plot and points:
        pareto_figure(points, folder / "pareto.png", styles, hw, bound_ratio, winner=winner, bound_mean=True,
                      title=f"suite {board['suite']}: mean ΔV / ideal over the scenarios against the max window "
                            "error (bars: range over scenarios × seeds)")
        figs.append("pareto.png")
    if plot and board["suite_board"]:
        leaderboard_figure(board, folder / "leaderboard.png", styles=styles)
        figs.append("leaderboard.png")
    title = f"{'GeoSK operations track' if ops else 'GeoSK-v0 benchmark'}: suite {board['suite']}"
    label = board.get("label", "")
    n = len(board["scenarios"]) - len(board["partial"])
    lead = lead_sentence(board["suite_board"], over=f" over the {n} scenario{'s' if n != 1 else ''}")
    seeds = ", ".join(map(str, board["seeds"]))
    desc = board["description"].rstrip()
    desc = desc + ("" if desc.endswith(".") or not desc else ".")
    head = (f"Suite `{board['suite']}`: {desc} Noise seeds {seeds}. Ranking: among the policies "
            "that flew every run of every scenario in full and never left the window, by mean ΔV / ideal "
            "(docs/benchmark.md); the others follow unranked with the reason.")
    if board.get("partial"):
        head += (f" **Partial run**: no results for {', '.join(board['partial'])}; the suite-wide board and the "
                 "Pareto plot cover the other scenarios only.")
    left = board.get("left_out_of_default") or {}
    left_line = ("Left out of the suite's default policy set (run them with `--policy`): "
                 + "; ".join(f"`{k}`: {v}" for k, v in left.items()) + ".") if left else ""
    incomplete = [e for e in board["suite_board"] if e.get("n_runs") and not e.get("complete")]
    note = ("Policies not run in full on every scenario (not in the Pareto plot): "
            + "; ".join(f"{e['policy']} ({e['status'].split(':')[0]})" for e in incomplete)
            + " (the tables below name the scenarios).") if incomplete else ""
    recipes = board.get("recipes") or {}
    if recipes:
        head += (" A *recipe* row pools the runs of every training seed's network of one training config (" +
                 "; ".join(f"`{n}`: {len(d['members'])} seeds, released network `{d.get('released') or 'none'}`"
                           for n, d in recipes.items())
                 + "); its other members appear on the recipes page only (recipes.md: each seed's errors, the "
                   "release rule, performance profiles and training curves).")
    rows = table_rows(board["suite_board"], board["has_limit"])
    intro = [x for x in (_label_line(label), lead, head, note) if x]
    md = [f"# {title}", ""] + [x for p in intro for x in (p, "")]
    md += [x for f in figs for x in (f"![{f[:-4]}]({f})", "")]
    md += ["## Over the suite", "", "Mean over the scenarios [min, max over every scenario and seed]; IQM: the "
           "interquartile mean over every complete run with its 95 % stratified-bootstrap interval (runs resampled "
           "within each scenario; for one network it covers the noise seeds only); violations: total over every "
           "run.", "", md_table(rows), ""]
    body = "".join(_md_to_html_p(p, "label" if p.startswith("**Not a benchmark") else
                                 ("lead" if p is lead else "")) for p in intro)
    if board["command"]:
        md += ["Reproduce:", "", "```bash", board["command"], "```", ""]
        body += f"<p>Reproduce: <code>{html.escape(board['command'])}</code></p>"
    if "pareto.png" in figs:
        body += _fig_html("pareto.png", "Mean ΔV / ideal over the scenarios against the max window error; bars: the "
                                        "range over scenarios × seeds; the leader large and edged, the oracle "
                                        "reference light; hollow markers left the window.")
    if "leaderboard.png" in figs:
        body += _fig_html("leaderboard.png", "Ranked by mean ΔV / ideal among the policies with zero violations; "
                                             "hatched: unranked; light: the oracle reference.")
    body += "<h2>Over the suite</h2>" + html_table(rows) + (_md_to_html_p(left_line) if left_line else "")
    if left_line:
        md += [left_line, ""]
    for s in board["scenarios"]:
        link = f"{s['name']}/report.html"
        ideal = s["ideal_mps_per_year"]
        b = s.get("episode_bound_mps_per_year")
        srows = table_rows(board["scenario_boards"][s["name"]], board["has_limit"])
        line = s["summary"] + (f"; ideal ΔV {ideal:.2f} m/s/yr" if ideal else "") + (
            f", episode bound {b:.2f} m/s/yr" if b else "") + "."
        slead = lead_sentence(board["scenario_boards"][s["name"]]) if s["name"] not in board["partial"] else ""
        md += [f"## [{s['name']}]({s['name']}/report.md)", "", line, ""] + ([slead, ""] if slead else []) + \
            ["Mean [min, max] over the seeds.", "", md_table(srows), ""]
        body += (f"<h2><a href='{html.escape(link)}'>{html.escape(s['name'])}</a></h2><p>{html.escape(line)}</p>"
                 + (_md_to_html_p(slead) if slead else "") + html_table(srows))
    (folder / "report.md").write_text("\n".join(md))
    (folder / "report.html").write_text(_page(title, body))
    return {k.replace(".", "_"): folder / k for k in SUITE_FILES if (folder / k).exists()}
