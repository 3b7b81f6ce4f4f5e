"""Metrics of an evaluation episode (the ``metrics.json`` row) and their summary across noise seeds.

Metrics (:func:`episode_metrics` of an :class:`agents.benchmark.episodes.EpisodeTrace`):


===============================  ==================================================================================
``dv_mps``                       ΔV spent, Σ rocket-equation ΔV of the steps [m/s]
``dv_mps_per_year``              ``dv_mps`` / days × 365.25
``propellant_kg``                m0 − m at the end [kg]
``max_abs_lon_err_deg``          max |true geocentric longitude − station| over the samples [deg]
``max_abs_lat_err_deg``          max |true geocentric latitude − station| [deg]
``max_abs_radial_err_m``         max |true radius − station radius| [m]
``max_abs_rsw_dev_m``            max |deviation| per station-RSW axis (3,) [m]
``time_outside_window_frac``     fraction of the control steps that END outside the window
``violations``                   number of excursions: transitions inside → outside between consecutive samples
``thrust_duty_cycle``            thrust on-time / elapsed time
``n_arcs``, ``arc_duration_s``,  thrust arcs: maximal runs of thrust in which each step but the last thrusts for the
``arc_interval_s``               whole step (``pulse`` mode plays an arc from the start of its step); durations and
                                 intervals between arc starts as {min, median, max} [s]
===============================  ==================================================================================
"""
from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np

from geosk_env.dynamics.constants import SECONDS_PER_DAY

if TYPE_CHECKING:
    from .episodes import EpisodeTrace

YEAR_DAYS = 365.25
DAY_S = SECONDS_PER_DAY  # s


def thrust_arcs(on_time_s: np.ndarray, dt_s: float) -> tuple[np.ndarray, np.ndarray]:
    """Arc start times [s] and durations [s] from the per-step on-times (``on_time_s[k]``: the step ending at k).

    A step's thrust starts at the beginning of the step (pulse mode); an arc continues into the next step when
    the step thrusts for (all but 1 ms of) the whole step.
    """
    on = np.asarray(on_time_s, float)[1:]
    starts, durs = [], []
    cur = None
    for j, o in enumerate(on):
        if o <= 0.0:
            if cur is not None:
                starts.append(cur[0]), durs.append(cur[1])
                cur = None
            continue
        if cur is None:
            cur = [j * dt_s, 0.0]
        cur[1] += o
        if o < dt_s - 1e-3:
            starts.append(cur[0]), durs.append(cur[1])
            cur = None
    if cur is not None:
        starts.append(cur[0]), durs.append(cur[1])
    return np.array(starts), np.array(durs)


def _spread(x: np.ndarray) -> dict[str, float] | None:
    if x.size == 0:
        return None
    return {"min": float(np.min(x)), "median": float(np.median(x)), "max": float(np.max(x))}


def episode_metrics(trace: EpisodeTrace) -> dict[str, Any]:
    """The ``metrics.json`` row of one episode (module docstring)."""
    days = float(trace.t_s[-1] / DAY_S)
    dv = float(trace.dv_total_mps[-1])
    out = trace.outside_window.astype(bool)
    starts, durs = thrust_arcs(trace.thrust_on_time_s, trace.control_interval_s)
    return {
        "policy": trace.policy,
        "seed": int(trace.seed),
        "days": days,
        "dv_mps": dv,
        "dv_mps_per_year": dv / days * YEAR_DAYS if days > 0 else math.nan,
        "propellant_kg": float(trace.mass_kg[0] - trace.mass_kg[-1]),
        "max_abs_lon_err_deg": float(np.max(np.abs(trace.lon_err_deg))),
        "max_abs_lat_err_deg": float(np.max(np.abs(trace.lat_err_deg))),
        "max_abs_radial_err_m": float(np.max(np.abs(trace.radial_err_m))),
        "max_abs_rsw_dev_m": [float(x) for x in np.max(np.abs(trace.rsw_dev_m), axis=0)],
        "time_outside_window_frac": float(np.mean(out[1:])) if out.size > 1 else 0.0,
        "violations": int(np.sum(out[1:] & ~out[:-1]) + int(out[0])),
        "thrust_duty_cycle": float(np.sum(trace.thrust_on_time_s) / max(trace.t_s[-1], 1e-9)),
        "n_arcs": int(starts.size),
        "arc_duration_s": _spread(durs),
        "arc_interval_s": _spread(np.diff(starts)),
        "wall_s": float(trace.wall_s),
    }


def summarize(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Mean and spread (min, max, sample std) across seeds of each policy's scalar metrics."""
    keys = ("dv_mps_per_year", "propellant_kg", "max_abs_lon_err_deg", "max_abs_lat_err_deg",
            "time_outside_window_frac", "violations", "thrust_duty_cycle", "n_arcs")
    out = []
    for pol in dict.fromkeys(r["policy"] for r in rows):
        rs = [r for r in rows if r["policy"] == pol]
        s: dict[str, Any] = {"policy": pol, "n_seeds": len(rs), "seeds": [r["seed"] for r in rs]}
        for k in keys:
            x = np.array([float(r[k]) for r in rs])
            s[k] = {"mean": float(x.mean()), "min": float(x.min()), "max": float(x.max()),
                    "std": float(x.std(ddof=1)) if x.size > 1 else 0.0}
        out.append(s)
    return out
