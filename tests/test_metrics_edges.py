"""The episode metrics at their edges: the first and last samples, window edges, arc thresholds, zero-length and
one-step episodes, the per-policy summary (agents/benchmark/metrics.py)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from agents.benchmark.episodes import EpisodeTrace
from agents.benchmark.metrics import episode_metrics, summarize, thrust_arcs

DT = 1800.0


def _trace(lon, on=None, lat=None, rsw=None, dv=None, mass=None, outside=None, dt=DT):
    n = len(lon)
    lon = np.asarray(lon, float)
    return EpisodeTrace(
        "p", 3, (n - 1) * dt / 86400.0, dt, np.arange(n) * dt, lon,
        np.zeros(n) if lat is None else np.asarray(lat, float), np.linspace(5.0, -7.0, n),
        np.zeros((n, 3)) if rsw is None else np.asarray(rsw, float),
        np.linspace(0.0, 2.0, n) if dv is None else np.asarray(dv, float),
        np.linspace(100.0, 99.5, n) if mass is None else np.asarray(mass, float),
        np.zeros(n) if on is None else np.asarray(on, float),
        (np.abs(lon) > 0.1) if outside is None else np.asarray(outside, bool), wall_s=1.25)


# --- metrics: first sample and window edges ----------------------------------------------------------------
def test_first_sample_outside_counts_one_violation_but_no_time_outside():
    """Starting outside is one excursion (the +out[0] term), yet time outside counts the steps that END outside
    (samples 1..K), so the first sample is not part of it."""
    m = episode_metrics(_trace([0.2, 0.05, 0.05, 0.05, 0.05]))
    assert m["violations"] == 1
    assert m["time_outside_window_frac"] == 0.0
    m = episode_metrics(_trace([0.2, 0.2, 0.05, 0.05, 0.05]))  # still outside at sample 1: one excursion, 1/4
    assert m["violations"] == 1 and m["time_outside_window_frac"] == pytest.approx(0.25)
    m = episode_metrics(_trace([0.0, 0.05, 0.05, 0.05, 0.2]))  # an exit on the last sample counts
    assert m["violations"] == 1 and m["time_outside_window_frac"] == pytest.approx(0.25)


def test_maxima_include_the_first_and_last_samples_and_use_absolute_values():
    m = episode_metrics(_trace([-0.09, 0.01, 0.02, 0.03], lat=[0.0, 0.01, -0.07, 0.02],
                               rsw=[[1.0, -9.0, 2.0], [3.0, 1.0, -4.0], [-2.0, 2.0, 1.0], [0.0, 0.0, 0.0]]))
    assert m["max_abs_lon_err_deg"] == pytest.approx(0.09)  # at the first sample, negative
    assert m["max_abs_lat_err_deg"] == pytest.approx(0.07)  # negative
    assert m["max_abs_radial_err_m"] == pytest.approx(7.0)  # last sample, negative (radial 5 → −7)
    assert m["max_abs_rsw_dev_m"] == [3.0, 9.0, 4.0]  # per axis (axis 0), absolute values


def test_dv_days_propellant_duty_cycle_and_pass_through_fields():
    on = [0.0, DT, 900.0, 0.0, 450.0]
    m = episode_metrics(_trace([0.0] * 5, on=on, dv=[0.0, 0.5, 0.7, 0.7, 3.0], mass=[100.0, 99.9, 99.8, 99.8, 99.0]))
    assert m["policy"] == "p" and m["seed"] == 3 and m["wall_s"] == 1.25
    assert m["days"] == pytest.approx(4 * DT / 86400.0)
    assert m["dv_mps"] == 3.0  # the LAST cumulative value
    assert m["dv_mps_per_year"] == pytest.approx(3.0 / (4 * DT / 86400.0) * 365.25)
    assert m["propellant_kg"] == pytest.approx(1.0)  # first − last mass
    assert m["thrust_duty_cycle"] == pytest.approx((DT + 900.0 + 450.0) / (4 * DT))
    assert m["n_arcs"] == 2
    assert m["arc_duration_s"] == {"min": 450.0, "median": pytest.approx((DT + 900.0 + 450.0) / 2), "max": DT + 900.0}
    assert m["arc_interval_s"] == {"min": 3 * DT, "median": 3 * DT, "max": 3 * DT}


def test_zero_length_episode_and_no_arcs():
    m = episode_metrics(_trace([0.0], on=[0.0], dv=[0.0], mass=[100.0]))
    assert m["days"] == 0.0 and math.isnan(m["dv_mps_per_year"])
    assert m["time_outside_window_frac"] == 0.0 and m["violations"] == 0
    assert m["n_arcs"] == 0 and m["arc_duration_s"] is None and m["arc_interval_s"] is None
    assert m["thrust_duty_cycle"] == 0.0


def test_arc_edges_first_sample_and_the_1ms_tolerance():
    # the first sample's on-time (0 by contract) is ignored even if set
    s, d = thrust_arcs(np.array([DT, 0.0, 0.0]), DT)
    assert s.size == 0 and d.size == 0
    # a step short of the full step by < 1 ms continues the arc; by more it ends it
    s, d = thrust_arcs(np.array([0.0, DT - 0.5e-3, DT]), DT)
    assert s.tolist() == [0.0] and d.tolist() == [2 * DT - 0.5e-3]
    s, d = thrust_arcs(np.array([0.0, DT - 2e-3, DT]), DT)
    assert s.tolist() == [0.0, DT] and d.tolist() == [DT - 2e-3, DT]
    # exactly 0 ends an arc; an arc still running at the end is closed
    s, d = thrust_arcs(np.array([0.0, DT, 0.0, DT, DT]), DT)
    assert s.tolist() == [0.0, 2 * DT] and d.tolist() == [DT, 2 * DT]
    # a single partial step is one arc starting at its step start
    s, d = thrust_arcs(np.array([0.0, 0.0, 10.0]), DT)
    assert s.tolist() == [DT] and d.tolist() == [10.0]


def test_summarize_mean_min_max_sample_std_per_policy_in_order():
    rows = []
    for pol, vals in (("b", [1.0, 2.0, 6.0]), ("a", [4.0])):
        for i, v in enumerate(vals):
            rows.append({"policy": pol, "seed": 10 + i, "dv_mps_per_year": v, "propellant_kg": 2 * v,
                         "max_abs_lon_err_deg": v, "max_abs_lat_err_deg": v, "time_outside_window_frac": v,
                         "violations": v, "thrust_duty_cycle": v, "n_arcs": v})
    out = summarize(rows)
    assert [s["policy"] for s in out] == ["b", "a"]  # first-seen order
    b, a = out
    assert b["n_seeds"] == 3 and b["seeds"] == [10, 11, 12]
    assert b["dv_mps_per_year"] == {"mean": 3.0, "min": 1.0, "max": 6.0, "std": pytest.approx(np.std([1, 2, 6], ddof=1))}
    assert b["propellant_kg"]["mean"] == 6.0
    assert a["n_seeds"] == 1 and a["dv_mps_per_year"]["std"] == 0.0
    for k in ("max_abs_lon_err_deg", "max_abs_lat_err_deg", "time_outside_window_frac", "violations",
              "thrust_duty_cycle", "n_arcs"):
        assert b[k]["max"] == 6.0


def test_arc_thresholds_exactly_at_their_edges():
    # any positive on-time is thrust (also below 1 s: pulse mode fires down to 1 ms)
    s, d = thrust_arcs(np.array([0.0, 0.5, 0.0]), DT)
    assert s.tolist() == [0.0] and d.tolist() == [0.5]
    # exactly dt − 1 ms still counts as a whole step (the arc continues)
    s, d = thrust_arcs(np.array([0.0, DT - 1e-3, DT]), DT)
    assert s.tolist() == [0.0] and d.tolist() == [2 * DT - 1e-3]


def test_one_step_episode_and_sub_second_steps():
    m = episode_metrics(_trace([0.0, 0.2]))  # K = 1: the only step ends outside
    assert m["time_outside_window_frac"] == 1.0 and m["violations"] == 1
    m = episode_metrics(_trace([0.0, 0.0], on=[0.0, 0.5], dt=0.5))  # a 0.5 s episode thrusting throughout
    assert m["thrust_duty_cycle"] == pytest.approx(1.0)


def test_summarize_two_seeds_has_a_sample_std():
    rows = [{"policy": "p", "seed": s, "dv_mps_per_year": v, "propellant_kg": v, "max_abs_lon_err_deg": v,
             "max_abs_lat_err_deg": v, "time_outside_window_frac": v, "violations": v, "thrust_duty_cycle": v,
             "n_arcs": v} for s, v in ((0, 1.0), (1, 3.0))]
    assert summarize(rows)[0]["dv_mps_per_year"]["std"] == pytest.approx(math.sqrt(2.0))
