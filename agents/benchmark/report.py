"""Evaluation reports people can read: ``metrics.csv``, ``report.md``, ``report.html`` and PNG figures of one scenario
(from ``metrics.json`` and the traces), and the page of a suite run (from its leaderboard).

>>> write_report("reports/eval")          # the folder evaluate.py wrote (metrics.json, traces/*.npz)
>>> write_suite_report("reports/test")    # the folder evaluate.py --suite wrote (suite.json, leaderboard, <scenario>/)

Figures of a scenario, in this order (each policy keeps one colour, line style and marker in every figure and every
report of a run, :func:`policy_styles`; the first noise seed is drawn solid, the others faint):

==========================  ================================================================================
``pareto.png``              ΔV / ideal against the max window error (max of |lon|, |lat|), one point per policy at
                            the mean over the seeds, bars the seed range; the ideal (1.0), the physical limit (when
                            the ideal record has one) and the window edge marked; hollow markers: violations
``board.png``               the scenario's leaderboard: ΔV / ideal per policy, ranked first, violators after
``lon_lat_time.png``        small multiples: daily max |longitude| and |latitude| error against time, per policy
``window.png``              small multiples: longitude–latitude error in the window (seed 000 Fig. 7)
``dv.png``                  cumulative ΔV against time, every policy (distinct colour and line style), the ideal;
                            beside it the running ratio ΔV so far / ideal so far
``range.png``               small multiples: range (radial) deviation against time (Fig. 11)
``arcs.png``                thrust-arc durations against time for the policies that fire arcs (Fig. 15)
==========================  ================================================================================

A suite page (``report.md``/``report.html`` of the suite folder) shows the suite's Pareto plot (``pareto.png``,
the mean over the scenarios, bars the range over scenarios and seeds), the leaderboard figure
(``leaderboard.png``), the leaderboard tables and a link to every scenario's report.
"""
from __future__ import annotations

import csv
import html
import json
import math
import sys
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from .episodes import EpisodeTrace
from .metrics import thrust_arcs

DAY_S = 86400.0
PLOTS = ("pareto", "board", "lon_lat_time", "window", "dv", "range", "arcs")
CSV_KEYS = ("policy", "seed", "days", "dv_mps", "dv_mps_per_year", "propellant_kg", "max_abs_lon_err_deg",
            "max_abs_lat_err_deg", "max_abs_radial_err_m", "time_outside_window_frac", "violations",
            "thrust_duty_cycle", "n_arcs", "arc_duration_median_s", "arc_interval_median_s", "wall_s")
# 16 colours told apart on white (no two of the default cycle's repeats); more policies than colours reuse a colour
# with another line style and marker
COLOURS = ("#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2", "#17becf", "#7f7f7f",
           "#bcbd22", "#000000", "#000075", "#800000", "#469990", "#f032e6", "#e6ab02")
LINESTYLES = ("-", "--", "-.", ":")
MARKERS = ("o", "s", "^", "D", "v", "P", "X", "*", "<", ">", "h", "p", "d", "8", "H", "1")


def policy_styles(policies: Sequence[str]) -> dict[str, dict[str, Any]]:
    """A distinct (colour, line style, marker) per policy, by position: colours differ for up to 16 policies, and
    neighbours differ in line style too."""
    out = {}
    for i, p in enumerate(dict.fromkeys(policies)):
        out[p] = {"color": COLOURS[i % len(COLOURS)],
                  "ls": LINESTYLES[(i + i // len(COLOURS)) % len(LINESTYLES)],
                  "marker": MARKERS[(i + i // len(COLOURS)) % len(MARKERS)]}
    return out


def _flat(row: dict[str, Any]) -> dict[str, Any]:
    out = {k: row.get(k) for k in CSV_KEYS}
    out["arc_duration_median_s"] = (row.get("arc_duration_s") or {}).get("median")
    out["arc_interval_median_s"] = (row.get("arc_interval_s") or {}).get("median")
    return out


def write_csv(rows: list[dict[str, Any]], path: Path) -> None:
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(CSV_KEYS))
        w.writeheader()
        for r in rows:
            w.writerow(_flat(r))


def _fmt(s: dict[str, float], digits: int, pct: bool = False) -> str:
    k = 100.0 if pct else 1.0
    if s["min"] == s["max"]:
        return f"{s['mean'] * k:.{digits}f}"
    return f"{s['mean'] * k:.{digits}f} [{s['min'] * k:.{digits}f}, {s['max'] * k:.{digits}f}]"


def summary_table(doc: dict[str, Any]) -> list[list[str]]:
    """Rows (header first) of the per-policy summary: mean [min, max] across seeds."""
    rows = [["policy", "seeds", "ΔV (m/s/yr)", "propellant (kg)", "max lon error (°)", "max lat error (°)",
             "time outside (%)", "violations", "duty cycle (%)", "arcs"]]
    for s in doc["summary"]:
        rows.append([s["policy"], str(s["n_seeds"]), _fmt(s["dv_mps_per_year"], 1), _fmt(s["propellant_kg"], 2),
                     _fmt(s["max_abs_lon_err_deg"], 3), _fmt(s["max_abs_lat_err_deg"], 3),
                     _fmt(s["time_outside_window_frac"], 2, pct=True), _fmt(s["violations"], 0),
                     _fmt(s["thrust_duty_cycle"], 1, pct=True), _fmt(s["n_arcs"], 0)])
    return rows


def _md_table(rows: list[list[str]]) -> str:
    lines = ["| " + " | ".join(rows[0]) + " |", "|" + "---|" * len(rows[0])]
    lines += ["| " + " | ".join(r) + " |" for r in rows[1:]]
    return "\n".join(lines)


def _html_table(rows: list[list[str]]) -> str:
    head = "".join(f"<th>{html.escape(c)}</th>" for c in rows[0])
    body = "".join("<tr>" + "".join(f"<td>{html.escape(c)}</td>" for c in r) + "</tr>" for r in rows[1:])
    return f"<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"


def load_traces(folder: Path, rows: list[dict[str, Any]]) -> dict[str, list[EpisodeTrace]]:
    """Traces per policy (in the rows' seed order); policies without traces are left out."""
    out: dict[str, list[EpisodeTrace]] = {}
    for r in rows:
        safe = r["policy"].replace("/", "_").replace("\\", "_")
        p = folder / "traces" / f"{safe}_seed{r['seed']}.npz"
        if p.exists():
            out.setdefault(r["policy"], []).append(EpisodeTrace.load(p))
    return out


# -- figures ------------------------------------------------------------------------------------------------------
def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def pareto_points(doc: Mapping[str, Any]) -> list[dict[str, Any]]:
    """Per policy of a scenario's metrics document: x = max window error (deg), y = ΔV / ideal, as {mean, min, max}
    over the seeds, and the total violations."""
    from .leaderboard import scenario_entries

    return [{"policy": e["policy"], "x": e["max_window_err_deg"], "y": e["dv_over_ideal"],
             "violations": e["violations"]["total"]}
            for e in scenario_entries(doc) if e["n_runs"] and e.get("dv_over_ideal")]


def _pareto_panel(ax, points, styles, window_deg, limit_ratio, log, floor, labels="all"):
    """Draw the points of a Pareto panel (see :func:`pareto_figure`); ``labels``: "all" or "spread" (alternating
    offsets, for a crowded zoom)."""
    offsets = [(6, 4), (6, -11), (-6, 4), (-6, -11)]
    order = sorted(range(len(points)), key=lambda i: points[i]["y"]["mean"])
    for rank_i, i in enumerate(order):
        p = points[i]
        st = styles.get(p["policy"], {"color": "k", "marker": "o"})
        x, y = p["x"], p["y"]
        viol = p["violations"] > 0
        label = p["policy"] + (f" ({p['violations']} violations)" if viol else "")
        if log and y["min"] <= 0.0:
            ax.plot([x["mean"]], [floor], "v", ms=8, color=st["color"], mfc="none" if viol else st["color"],
                    clip_on=False, label=label + f" (ΔV / ideal {y['mean']:.2f}, off the scale)")
            continue
        ax.errorbar([x["mean"]], [y["mean"]], xerr=[[x["mean"] - x["min"]], [x["max"] - x["mean"]]],
                    yerr=[[y["mean"] - y["min"]], [y["max"] - y["mean"]]], fmt=st["marker"], ms=8, color=st["color"],
                    mfc="none" if viol else st["color"], mew=1.6, elinewidth=1.0, capsize=3, label=label)
        dx, dy = offsets[rank_i % len(offsets)] if labels == "spread" else offsets[0]
        ax.annotate(p["policy"], (x["mean"], y["mean"]), xytext=(dx, dy), textcoords="offset points", fontsize=7.5,
                    color=st["color"], ha="left" if dx > 0 else "right")
    ax.axhline(1.0, color="k", lw=1.2)
    ax.text(0.0, 1.0, " ideal ΔV (1.0)", va="bottom", ha="left", fontsize=8.5, transform=ax.get_yaxis_transform())
    if limit_ratio:
        ax.axhline(limit_ratio, color="k", lw=1.0, ls="--")
        ax.text(0.0, limit_ratio, f" physical limit ({limit_ratio:.2f})", va="bottom", ha="left", fontsize=8.5,
                transform=ax.get_yaxis_transform())
    ax.axvline(window_deg, color="firebrick", lw=1.0, ls=":")
    ax.grid(True, which="both", alpha=0.25)


def pareto_figure(points: Sequence[Mapping[str, Any]], path: Path, styles: Mapping[str, Mapping[str, Any]],
                  window_deg: float, limit_ratio: float | None = None, title: str = "", dpi: int = 90) -> None:
    """ΔV / ideal (y) against the max window error (x): a point per policy at the mean, bars the range; ideal 1.0,
    ``limit_ratio`` (physical limit / ideal) and the window edge ``window_deg`` drawn; hollow: violations.

    Left: every policy (log scale when one spends over 6× the ideal). Right, when the left is crowded: a zoom on the
    policies without violations that spend at most twice the best one's ΔV.
    """
    plt = _plt()
    ys = [p["y"]["max"] for p in points] + [p["y"]["min"] for p in points] + [1.0] + ([limit_ratio] if limit_ratio
                                                                                     else [])
    log = max(ys) > 6.0  # one policy far above the others: log scale, a zero-ΔV reference drawn on the bottom edge
    floor = 0.8 * min(y for y in ys if y > 0.0)
    clean = [p for p in points if p["violations"] == 0 and p["y"]["mean"] > 0.0]
    best = min((p["y"]["mean"] for p in clean), default=None)
    zoom = [p for p in clean if best is not None and p["y"]["mean"] <= 2.0 * best]
    two = len(zoom) >= 4 and len(zoom) < len(points)
    fig, axs = plt.subplots(1, 2 if two else 1, figsize=(15.0 if two else 10.5, 6.4), squeeze=False)
    ax = axs[0][0]
    _pareto_panel(ax, points, styles, window_deg, limit_ratio, log, floor)
    xs = [p["x"]["max"] for p in points] + [window_deg]
    if log:
        from matplotlib.ticker import FuncFormatter

        ax.set_yscale("log")
        ax.set_ylim(floor, 1.2 * max(ys))
        ax.yaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
        ax.yaxis.set_minor_formatter(FuncFormatter(lambda v, _: f"{v:g}" if str(f"{v:g}")[0] in "2358" else ""))
    else:
        ax.set_ylim(0.0, 1.1 * max(ys))
    ax.set_xlim(0.0, 1.12 * max(xs))
    ax.text(window_deg, 0.99, " window edge", color="firebrick", fontsize=8.5, va="top", ha="left",
            transform=ax.get_xaxis_transform())
    ax.set_xlabel("max window error: max over the run of |lon error|, |lat error| (°)")
    ax.set_ylabel("ΔV / ideal ΔV")
    ax.set_title("every policy" if two else (title or "ΔV against window error (lower left is better; bars: range "
                                                       "over the seeds)"), fontsize=10)
    handles, labels = ax.get_legend_handles_labels()
    order = {name: i for i, name in enumerate(styles)}
    pairs = sorted(zip(handles, labels), key=lambda hl: order.get(hl[1].split(" ")[0], len(order)))
    handles, labels = [h for h, _ in pairs], [lab for _, lab in pairs]
    if two:
        az = axs[0][1]
        _pareto_panel(az, zoom, styles, window_deg, limit_ratio, False, floor, labels="spread")
        zy = [p["y"]["min"] for p in zoom] + [p["y"]["max"] for p in zoom] + [1.0]
        zx = [p["x"]["max"] for p in zoom]
        az.set_ylim(min(zy) - 0.08 * (max(zy) - min(zy)), max(zy) + 0.12 * (max(zy) - min(zy)))
        az.set_xlim(0.0, max(1.15 * max(zx), 0.25 * window_deg) if max(zx) < window_deg else 1.12 * max(zx))
        az.set_xlabel("max window error (°)")
        az.set_title(f"zoom: no violations, within 2× the best ΔV ({len(zoom)} policies)", fontsize=10)
        fig.suptitle(title or "ΔV / ideal against the max window error (lower left is better; bars: range over the "
                              "seeds; hollow: violations)", fontsize=11)
    fig.legend(handles, labels, fontsize=7.5, loc="center left", bbox_to_anchor=(0.995 if two else 0.99, 0.5),
               frameon=False)
    fig.tight_layout()
    fig.savefig(path, dpi=dpi, bbox_inches="tight")
    plt.close(fig)


def _short_status(status: str) -> str:
    """The reason without its list (the tables carry it): 'not run on 4 of 6 scenarios', '6 violations'."""
    short = status.split(":")[0]
    return short if len(short) <= 60 else short[:57] + "..."


def leaderboard_figure(board: Mapping[str, Any], path: Path, entries: Sequence[Mapping[str, Any]] | None = None,
                       styles: Mapping[str, Mapping[str, Any]] | None = None, title: str = "", dpi: int = 90) -> None:
    """The leaderboard as horizontal bars of ΔV / ideal (mean, bars the range), in board order (rank 1 at the top);
    unranked policies hatched grey with the reason. ``entries`` default: the suite board of ``board``."""
    plt = _plt()
    entries = list(entries if entries is not None else board["suite_board"])
    styles = styles or policy_styles(list(board.get("policies") or sorted(e["policy"] for e in entries)))
    fig, ax = plt.subplots(figsize=(10.5, 0.42 * len(entries) + 1.4))
    maxes = sorted(e["dv_over_ideal"]["max"] for e in entries if e.get("dv_over_ideal"))
    # one policy far off the rest (the released SAC at 8-50x the ideal) would squeeze every other bar to a sliver:
    # cut the axis above the second-largest and write the off-scale values beside their bars
    cap = 1.25 * max(maxes[-2], 1.5) if len(maxes) > 1 and maxes[-1] > 3.0 * max(maxes[-2], 1.0) else None
    ymax = cap if cap is not None else max(maxes + [1.5])
    for i, e in enumerate(entries):
        y = -i
        r = e.get("dv_over_ideal")
        label = (f"{e['rank']}. " if e.get("rank") else "–  ") + e["policy"]
        ax.text(-0.01 * ymax, y, label, ha="right", va="center", fontsize=8.5,
                fontweight="bold" if e.get("rank") == 1 else "normal")
        if not r:
            ax.text(0.02 * ymax, y, _short_status(e["status"]), va="center", fontsize=8, color="0.35")
            continue
        ranked = e.get("rank") is not None
        col = styles.get(e["policy"], {}).get("color", "C0") if ranked else "0.75"
        off = cap is not None and r["max"] > cap
        mean = min(r["mean"], cap) if off else r["mean"]
        ax.barh(y, mean, height=0.65, color=col, alpha=0.85 if ranked else 0.6,
                hatch=None if ranked else "///", edgecolor="0.3" if not ranked else col)
        if r["mean"] < ymax:
            ax.errorbar([r["mean"]], [y], xerr=[[r["mean"] - r["min"]], [min(r["max"], ymax) - r["mean"]]],
                        fmt="none", ecolor="k", capsize=0 if off else 3, lw=0.9)
        note = (f"{r['mean']:.2f} [{r['min']:.2f}, {r['max']:.2f}], off the scale" if off else f"{r['mean']:.2f}")
        note += "" if ranked else f"   {_short_status(e['status'])}"
        ax.text(min(r["max"], ymax) + 0.01 * ymax, y, note, va="center", fontsize=7.5)
    ax.axvline(1.0, color="k", lw=1.0)
    lim = board.get("limit_ratio")
    if lim:
        ax.axvline(lim, color="k", lw=1.0, ls="--")
    ax.set_xlim(0.0, ymax * 1.35)
    ax.set_ylim(-len(entries) + 0.4, 0.8)
    ax.set_yticks([])
    ax.set_xlabel("ΔV / ideal ΔV (1.0: the ideal; bars: range)"
                  + (f"; axis cut at {cap:.2f}, larger values written" if cap is not None else ""))
    ax.set_title(title or f"leaderboard, suite {board.get('suite', '')}: ranked by ΔV / ideal among policies "
                          "with zero violations")
    for side in ("top", "right", "left"):
        ax.spines[side].set_visible(False)
    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    plt.close(fig)


def _grid(plt, n: int, width: float = 13.0, panel_h: float = 2.0, ncol: int = 4, **kw):
    ncol = max(1, min(ncol, n))
    nrow = int(math.ceil(n / ncol))
    fig, axs = plt.subplots(nrow, ncol, figsize=(width, panel_h * nrow + 0.8), squeeze=False, **kw)
    for ax in axs.flat[n:]:
        ax.set_visible(False)
    return fig, list(axs.flat[:n])


def make_plots(traces: dict[str, list[EpisodeTrace]], out: Path, window: dict[str, Any],
               ideal: dict[str, Any] | None = None, dpi: int = 90,
               styles: Mapping[str, Mapping[str, Any]] | None = None) -> list[str]:
    """Write the trace figures (module docstring, after pareto and board) into ``out``; returns their file names."""
    plt = _plt()
    if not traces:
        return []
    styles = styles or policy_styles(list(traces))
    lon_hw, lat_hw = float(window["lon_halfwidth_deg"]), float(window["lat_halfwidth_deg"])
    pols = list(traces)
    files = []

    def save(fig, name):
        fig.tight_layout()
        fig.savefig(out / f"{name}.png", dpi=dpi)
        plt.close(fig)
        files.append(f"{name}.png")

    def faint(j):
        return {"alpha": 1.0 if j == 0 else 0.3, "lw": 0.8 if j == 0 else 0.5}

    # daily max |longitude| and |latitude| error against time, one panel per policy: over a year the daily
    # oscillation (±0.05° of latitude) fills any plot of the raw error, while the daily envelope shows the margin
    def daily_max(tr, x):
        day = np.floor(tr.t_s / DAY_S).astype(int)
        out = np.full(day[-1] + 1, np.nan)
        np.fmax.at(out, day, np.abs(x))
        return np.arange(out.size) + 0.5, out

    fig, axs = _grid(plt, len(pols), sharex=True, sharey=True)
    for ax, p in zip(axs, pols):
        for j, tr in enumerate(traces[p]):
            ax.plot(*daily_max(tr, tr.lon_err_deg), color="#1f77b4", **faint(j),
                    label="|longitude|" if j == 0 else None)
            ax.plot(*daily_max(tr, tr.lat_err_deg), color="#d62728", ls="--", **faint(j),
                    label="|latitude|" if j == 0 else None)
        ax.axhline(lon_hw, color="k", ls=":", lw=0.9)
        if lat_hw != lon_hw:
            ax.axhline(lat_hw, color="#d62728", ls=":", lw=0.9)
        ax.set_title(p, fontsize=9, color=styles[p]["color"], fontweight="bold")
        ax.grid(alpha=0.25)
    axs[0].set_ylim(0.0, 1.6 * max(lon_hw, lat_hw))
    axs[0].legend(fontsize=7, loc="upper left", ncol=2)
    fig.supxlabel("days")
    fig.supylabel("daily max |error| (°)")
    fig.suptitle("daily maximum of |longitude error| (solid) and |latitude error| (dashed); window edge dotted; "
                 "first seed solid, others faint", fontsize=10)
    save(fig, "lon_lat_time")

    # the window: one panel per policy
    fig, axs = _grid(plt, len(pols), width=13.0, panel_h=3.0, sharex=True, sharey=True)
    for ax, p in zip(axs, pols):
        for j, tr in enumerate(traces[p]):
            ax.plot(tr.lon_err_deg, tr.lat_err_deg, color=styles[p]["color"], **faint(j))
        ax.add_patch(plt.Rectangle((-lon_hw, -lat_hw), 2 * lon_hw, 2 * lat_hw, fill=False, ec="k", ls="--"))
        ax.set_title(p, fontsize=9, color=styles[p]["color"], fontweight="bold")
        ax.set_aspect("equal", adjustable="box")
    axs[0].set_xlim(-1.5 * lon_hw, 1.5 * lon_hw)
    axs[0].set_ylim(-1.5 * lat_hw, 1.5 * lat_hw)
    fig.supxlabel("longitude error (°)")
    fig.supylabel("latitude error (°)")
    fig.suptitle("position in the station-keeping window (dashed box)", fontsize=10)
    save(fig, "window")

    # cumulative ΔV (left) and, readable where the policies crowd, the running ratio to the ideal spent so far (right)
    two = bool(ideal)
    fig, axs = plt.subplots(1, 2 if two else 1, figsize=(15 if two else 11, 5), squeeze=False)
    ax = axs[0][0]
    rate = ideal["total_mps_per_year"] / 365.25 if ideal else None
    for p in pols:
        st = styles[p]
        for j, tr in enumerate(traces[p]):
            kw = dict(color=st["color"], ls=st["ls"], lw=1.3 if j == 0 else 0.6, alpha=1.0 if j == 0 else 0.35)
            ax.plot(tr.t_s / DAY_S, tr.dv_total_mps, label=p if j == 0 else None, **kw)
            if two:
                d = tr.t_s / DAY_S
                keep = d >= 5.0  # the first days' ratio is the injection correction over a tiny ideal
                axs[0][1].plot(d[keep], tr.dv_total_mps[keep] / (rate * d[keep]), **kw)
    if ideal:
        t = np.array([0.0, max(tr.t_s[-1] for trs in traces.values() for tr in trs) / DAY_S])
        ax.plot(t, t * rate, color="k", lw=2.2, alpha=0.5, label="ideal (N–S + E–W)")
        az = axs[0][1]
        az.axhline(1.0, color="k", lw=2.2, alpha=0.5)
        final = sorted(tr.dv_total_mps[-1] / (rate * tr.t_s[-1] / DAY_S) for trs in traces.values() for tr in trs)
        top = min(max(final), max(2.5, 1.15 * final[len(final) // 2]))
        az.set_ylim(0.8, 1.1 * top)
        off = [p for p in pols if traces[p][0].dv_total_mps[-1] / (rate * traces[p][0].t_s[-1] / DAY_S) > 1.1 * top]
        az.set_title("ΔV spent so far / ideal so far" + (f" (off scale: {', '.join(off)})" if off else ""),
                     fontsize=10)
        az.set_xlabel("days")
        az.set_ylabel("running ΔV / ideal")
        az.grid(alpha=0.25)
    ax.set_xlabel("days")
    ax.set_ylabel("cumulative ΔV (m/s)")
    ax.grid(alpha=0.25)
    fig.legend(*ax.get_legend_handles_labels(), fontsize=7.5, loc="center left", bbox_to_anchor=(0.995, 0.5),
               frameon=False)
    fig.tight_layout()
    fig.savefig(out / "dv.png", dpi=dpi, bbox_inches="tight")
    plt.close(fig)
    files.append("dv.png")

    # range deviation: one panel per policy
    fig, axs = _grid(plt, len(pols), sharex=True, sharey=True)
    for ax, p in zip(axs, pols):
        for j, tr in enumerate(traces[p]):
            ax.plot(tr.t_s / DAY_S, tr.radial_err_m / 1e3, color=styles[p]["color"], **faint(j))
        ax.set_title(p, fontsize=9, color=styles[p]["color"], fontweight="bold")
        ax.grid(alpha=0.25)
    fig.supxlabel("days")
    fig.supylabel("range deviation (km)")
    save(fig, "range")

    # thrust arcs, for the policies that fire arcs (a throttle policy thrusts all along: one arc, not plotted)
    fig, ax = plt.subplots(figsize=(11, 4.2))
    for p in pols:
        st = styles[p]
        tr = traces[p][0]
        starts, durs = thrust_arcs(tr.thrust_on_time_s, tr.control_interval_s)
        keep = durs < 10.0 * DAY_S
        if keep.any() and keep.sum() > 1:
            ax.plot(starts[keep] / DAY_S, durs[keep], st["marker"], ms=2.5, color=st["color"], label=p, alpha=0.8)
    ax.set_yscale("log")
    ax.set_xlabel("days")
    ax.set_ylabel("thrust-arc duration (s), first seed")
    ax.grid(alpha=0.25, which="both")
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=7.5, markerscale=3, loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False)
    save(fig, "arcs")
    return files


# -- pages --------------------------------------------------------------------------------------------------------
CSS = ("body{font-family:sans-serif;max-width:1200px;margin:auto;padding:0 12px;color:#222}"
       "table{border-collapse:collapse;margin:8px 0 18px}td,th{border:1px solid #ccc;padding:3px 7px;font-size:13px}"
       "th{background:#f2f2f2}tr:nth-child(even) td{background:#fafafa}td:first-child{text-align:center}"
       "img{max-width:100%}figure{margin:10px 0 22px}figcaption{font-size:13px;color:#555}"
       "code{background:#f4f4f4;padding:1px 4px}")

CAPTIONS = {
    "pareto": "ΔV / ideal against the max window error; the mean over the seeds, bars the seed range; hollow markers "
              "left the window.",
    "board": "The scenario's leaderboard: ranked by ΔV / ideal among the policies with zero violations.",
    "lon_lat_time": "Daily maximum of the longitude and latitude errors against time, one panel per policy.",
    "window": "Position in the window, one panel per policy.",
    "dv": "Cumulative ΔV and the running ratio to the ideal; the thick grey line is the ideal.",
    "range": "Range deviation, one panel per policy.",
    "arcs": "Thrust-arc durations (first seed) of the policies that fire arcs.",
}


def _page(title: str, body: str) -> str:
    return (f"<!doctype html><html><head><meta charset='utf-8'><title>{html.escape(title)}</title>"
            f"<style>{CSS}</style></head><body><h1>{html.escape(title)}</h1>{body}</body></html>\n")


def _fig_html(f: str) -> str:
    cap = CAPTIONS.get(f[:-4], "")
    return (f'<figure><img src="{html.escape(f)}" alt="{html.escape(f[:-4])}">'
            f"<figcaption>{html.escape(cap)}</figcaption></figure>")


def write_report(folder: str | Path, title: str = "GeoSK-v0 evaluation", plots: bool = True,
                 policy_order: Sequence[str] | None = None) -> dict[str, Path]:
    """Write metrics.csv, report.md, report.html and the figures into ``folder`` from its metrics.json and traces.

    ``policy_order`` fixes the styles (default: the document's policy list), so that a suite's reports agree.
    """
    from .leaderboard import md_table, physical_limit_mps_per_year, rank, scenario_entries, table_rows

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
    lim = physical_limit_mps_per_year(ideal)
    limit_ratio = lim / ideal["total_mps_per_year"] if (lim and ideal) else None
    if ideal:
        hw = min(float(cfg["window"]["lon_halfwidth_deg"]), float(cfg["window"]["lat_halfwidth_deg"]))
        pareto_figure(pareto_points(doc), folder / "pareto.png", styles, hw, limit_ratio)
        leaderboard_figure({"limit_ratio": limit_ratio}, folder / "board.png", board, styles,
                           title="this scenario's leaderboard: ranked by ΔV / ideal among policies with zero "
                                 "violations")
        files += ["pareto.png", "board.png"]
    if plots:
        files += make_plots(load_traces(folder, rows), folder, cfg["window"], ideal, styles=styles)
    sc = cfg["spacecraft"] if isinstance(cfg["spacecraft"], str) else (
        "custom: " + ", ".join(f"{k} {v:g}" for k, v in cfg["spacecraft"].items() if isinstance(v, (int, float))))
    fm = cfg["force_model"] if isinstance(cfg["force_model"], str) else "custom"
    lon = float(cfg["station_lon_deg"])
    scen_line = (f"Scenario: station {abs(lon):g}°{'E' if lon >= 0 else 'W'} {cfg['station_lat_deg']}°N, start "
                 f"{scen['epoch']}, {scen['days']:g} days, spacecraft `{sc}`, force model `{fm}`, control interval "
                 f"{cfg['control_interval_s']:g} s, window ±{cfg['window']['lon_halfwidth_deg']}° × "
                 f"±{cfg['window']['lat_halfwidth_deg']}°, GPS noise seeds {', '.join(map(str, scen['seeds']))} "
                 "(the same injection error and noise for every policy).")
    ideal_line = ""
    if ideal:
        ideal_line = (f"Ideal ΔV of this scenario (cancelling the secular drift, `geosk_env.dynamics.ideal_dv`): "
                      f"**{ideal['total_mps_per_year']:.1f} m/s/yr** = {ideal['ns_mps_per_year']:.1f} N–S + "
                      f"{ideal['ew_mps_per_year']:.2f} E–W (EME2000 equator, E–W separate)")
        pl = ideal.get("physical_limit") or {}
        if pl:
            ideal_line += (f"; against the true equator of date with E–W folded into the N–S burns "
                           f"{pl['ideal_true_mps_per_year']:.1f}; **physical limit {pl['total_mps_per_year']:.1f} "
                           f"m/s/yr** (+ finite arcs {pl['arc_loss_mps_per_year']:.2f} and eccentricity control "
                           f"{pl['ecc_control_mps_per_year']:.2f} at ±{pl['error_target_deg']:g}°, steady state); "
                           f"the least this episode allows {pl['episode_bound_mps_per_year']:.1f} (less its start "
                           f"offset and the error box; `geosk_env.dynamics.ideal_dv.physical_limit`)")
        ideal_line += "."
    lines = [f"# {title}", "", scen_line, ""] + ([ideal_line, ""] if ideal_line else [])
    if board:
        lines += ["Leaderboard (ranked by ΔV / ideal among the policies with zero violations; mean [min, max] over "
                  "the seeds):", "", md_table(table_rows(board, bool(lim))), ""]
    lines += ["All metrics, mean [min, max] across seeds:", "", _md_table(table), ""]
    if scen.get("command"):
        lines += ["Reproduce:", "", "```bash", scen["command"], "```", ""]
    for f in files:
        lines += [f"![{f[:-4]}]({f})", ""]
    (folder / "report.md").write_text("\n".join(lines))
    strip = lambda t: t.replace("**", "").replace("`", "")  # noqa: E731 (markdown emphasis, not in html)
    body = f"<p>{html.escape(strip(scen_line))}</p>" + (f"<p>{html.escape(strip(ideal_line))}</p>" if ideal_line else "")
    if files:
        body += _fig_html(files[0])
    if board:
        body += "<h2>Leaderboard</h2>" + _html_table(table_rows(board, bool(lim)))
    body += "<h2>All metrics</h2><p>Mean [min, max] across seeds.</p>" + _html_table(table)
    if scen.get("command"):
        body += f"<p>Reproduce: <code>{html.escape(scen['command'])}</code></p>"
    body += "".join(_fig_html(f) for f in files[1:])
    (folder / "report.html").write_text(_page(title, body))
    return {"csv": folder / "metrics.csv", "md": folder / "report.md", "html": folder / "report.html"}


def suite_scenario_title(suite: str, scenario: str) -> str:
    return f"{suite} / {scenario}"


def write_suite_report(folder: str | Path, scenarios: bool = True) -> dict[str, Path]:
    """The page of a suite run (module docstring) from its leaderboard; with ``scenarios``, rewrites each scenario's
    report with the suite's policy styles (a suite run wrote them so already). Needs ``suite.json`` and the scenario
    folders."""
    from .leaderboard import build_leaderboard, md_table, table_rows

    folder = Path(folder)
    board = build_leaderboard(folder)
    rec = json.loads((folder / "suite.json").read_text())
    order = list(rec["policies"])
    styles = policy_styles(order)
    for s in board["scenarios"] if scenarios else ():
        sub = folder / s["name"]
        if (sub / "metrics.json").exists():
            write_report(sub, title=suite_scenario_title(board["suite"], s["name"]), plots=(sub / "traces").is_dir(),
                         policy_order=order)
    limit_ratio = board["limit_ratio"]
    points = [{"policy": e["policy"], "x": e["max_window_err_deg"], "y": e["dv_over_ideal"],
               "violations": e["violations"]["total"]}
              for e in board["suite_board"] if e.get("n_runs") and e.get("dv_over_ideal") and e.get("complete")]
    hw = 0.1
    cfgs = [json.loads((folder / s["name"] / "metrics.json").read_text())["scenario"]["config"]["window"]
            for s in board["scenarios"] if (folder / s["name"] / "metrics.json").exists()]
    if cfgs:
        hw = min(min(float(w["lon_halfwidth_deg"]), float(w["lat_halfwidth_deg"])) for w in cfgs)
    pareto_figure(points, folder / "pareto.png", styles, hw, limit_ratio,
                  title=f"suite {board['suite']}: mean ΔV / ideal over the scenarios against the max window error "
                        "(bars: range over scenarios × seeds)")
    leaderboard_figure(board, folder / "leaderboard.png", styles=styles)
    title = f"GeoSK-v0 benchmark: suite {board['suite']}"
    head = (f"{board['description']} Seeds {', '.join(map(str, board['seeds']))}. Ranking: among the policies that "
            "ran on every scenario with every seed and never left the window, by mean ΔV / ideal "
            "(docs/benchmark.md); the others follow unranked with the reason.")
    if board.get("partial"):
        head += (f" Partial run: no results for {', '.join(board['partial'])}; the suite-wide board and the Pareto "
                 "plot cover the other scenarios only.")
    incomplete = [e for e in board["suite_board"] if e.get("n_runs") and not e.get("complete")]
    note = ("Policies not run on every scenario (not in the Pareto plot): "
            + "; ".join(f"{e['policy']} ({_short_status(e['status'])})" for e in incomplete)
            + " (the tables below name the scenarios).") if incomplete else ""
    rows = table_rows(board["suite_board"], board["has_limit"])
    md = [f"# {title}", "", head, ""] + ([note, ""] if note else []) + ["![pareto](pareto.png)", "",
          "![leaderboard](leaderboard.png)", "", "## Over the suite", "", md_table(rows), ""]
    body = f"<p>{html.escape(head)}</p>" + (f"<p>{html.escape(note)}</p>" if note else "")
    if board["command"]:
        md += ["Reproduce:", "", "```bash", board["command"], "```", ""]
        body += f"<p>Reproduce: <code>{html.escape(board['command'])}</code></p>"
    body += _fig_html("pareto.png").replace(html.escape(CAPTIONS["pareto"]), html.escape(
        "Mean ΔV / ideal over the scenarios against the max window error; bars: the range over scenarios × seeds; "
        "hollow markers left the window."))
    body += ('<figure><img src="leaderboard.png" alt="leaderboard"><figcaption>Ranked by mean ΔV / ideal among the '
             "policies with zero violations; hatched: unranked.</figcaption></figure>")
    body += "<h2>Over the suite</h2>" + _html_table(rows)
    for s in board["scenarios"]:
        link = f"{s['name']}/report.html"
        ideal = s["ideal_mps_per_year"]
        srows = table_rows(board["scenario_boards"][s["name"]], board["has_limit"])
        line = s["summary"] + (f"; ideal ΔV {ideal:.2f} m/s/yr" if ideal else "") + "."
        md += [f"## [{s['name']}]({s['name']}/report.md)", "", line, "", md_table(srows), ""]
        body += (f"<h2><a href='{html.escape(link)}'>{html.escape(s['name'])}</a></h2><p>{html.escape(line)}</p>"
                 + _html_table(srows))
    (folder / "report.md").write_text("\n".join(md))
    (folder / "report.html").write_text(_page(title, body))
    return {"md": folder / "report.md", "html": folder / "report.html"}


def rewrite_report(folder: Path) -> int:
    """Regenerate csv/md/html/plots of an evaluation folder (adds the ideal ΔV if metrics.json lacks it), or of a
    suite folder (one with ``suite.json``: leaderboard, suite page, every scenario's report)."""
    from geosk_env.config import GeoSKConfig
    from geosk_env.dynamics.ideal_dv import scenario_yardstick

    if (folder / "suite.json").exists():  # a suite folder: the leaderboard, the suite page and every scenario's report
        from .leaderboard import write_leaderboard

        write_leaderboard(folder)
        write_suite_report(folder)
        print(f"wrote {folder / 'leaderboard.md'} and {folder / 'report.md'}", file=sys.stderr)
        return 0
    path = folder / "metrics.json"
    if not path.exists():
        print(f"evaluate.py: error: no metrics.json (nor suite.json) in {folder}", file=sys.stderr)
        return 2
    doc = json.loads(path.read_text())
    if "ideal_dv" not in doc:
        scen = GeoSKConfig.from_dict(doc["scenario"]["config"])
        doc["ideal_dv"] = scenario_yardstick(scen, float(doc["scenario"]["days"]))
        path.write_text(json.dumps(doc, indent=1, default=str) + "\n")
    write_report(folder, plots=(folder / "traces").is_dir())
    print(f"wrote {folder / 'report.md'}", file=sys.stderr)
    return 0
