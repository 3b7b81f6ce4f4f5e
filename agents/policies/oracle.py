"""``oracle``: a true-state station-keeping controller — a bound for the benchmark, not a competitor.

It reads the TRUE state of the env (``info``: ``t_s``, ``r_eme2000_m``, ``v_eme2000_mps``, ``mass_kg``) through the
truth hook of :func:`agents.benchmark.episodes.run_episode` (``uses_true_state = True`` → ``observe_truth(info)`` before each
``predict``) and ignores the GPS fix; everything else about the scenario (injection error, force model, spacecraft)
is the env's. It predicts with its own copy of the simulator (:class:`geosk_env.dynamics.propagator.Propagator`,
the env's force model) and flies two cross-track arcs per sidereal day (the "two burns a day" of
:func:`geosk_env.dynamics.ideal_dv.physical_limit`, whose derivation this follows):

* **Mean elements relative to the true equator of date**, from one sidereal day of predicted free motion of the
  true state (600 s samples): least squares on the geocentric ITRF longitude l(t) = λ + D τ + 2 e_x sin L − 2 e_y cos L
  and latitude φ(t) = φ₀ − (i_x + i̇_x τ) cos L − (i_y + i̇_y τ) sin L (L the right ascension, τ from the window's
  middle; i = n_xy − p_xy, Soop 1994 §3): mean longitude λ, drift D, e-vector, inclination vector and its rate;
  λ̈ = −3ā_S/a from the natural drift's secular along-track term (a quadratic in the one-day fit leaks into the e
  terms).
* **Targets** at the end of the planning window t_e, from the scenario's natural drift
  (:func:`~geosk_env.dynamics.ideal_dv.natural_drift` along the station point over max(episode + 3 d, 1 year), daily
  means): inclination i*(t) = P(t), the natural inclination-vector motion relative to the true equator minus its
  secular trend (:func:`~geosk_env.dynamics.ideal_dv.secular_fit`), so that only the secular drift is paid for and the
  solar semi-annual / lunar fortnightly terms librate (|P| ≤ 0.03°); eccentricity e*(t) = (e_c/e_r)·E(t), E the
  natural e-vector path (Gauss's equations with the full a_p: the SRP "sun-pointing" ellipse with the shadow and the
  luni-solar terms), shrunk to e_c = min(e_r, f_e·target/2); mean longitude back to 0 in ``lon_time_days`` with
  λ̈ (D* = −λ/τ − λ̈τ/2). The i and e commands are the feed-forward (−b·Δt; the ellipse shrink) plus
  ``inc_gain``/``ecc_gain`` times the remaining error, capped at ``inc_step_deg``/``ecc_step`` per plan (so that
  the start, where the state is not on the targets, and the estimation noise cost little). At the first plan, if
  the free longitude would pass 80 % of the target before the first node, two along-track arcs half a revolution
  apart (the first at once) fix the drift without touching e.
* **Burns** (Gauss, near-circular equatorial; see ideal_dv): node L₁ such that (sin L₁, −cos L₁) ∥ Δi;
  N₁ = −N₂ = v|Δi|/2, T₁ + T₂ = −aΔD/3, T₁ − T₂ = v Δe·(cos L₁, sin L₁)/2, R₁ = −R₂ = v Δe·(sin L₁, −cos L₁)/2;
  periodic parts (N, e terms) divided by sinc(φ/2), φ = ω_E·duration. Each burn is ONE thrust vector (R, T, N) in
  the satellite's RSW frame at full thrust F for |ΔV|·m/F (so the arc length follows from F/m: ~70 min for
  Next-ETS), centred on the predicted passage of L₁ (L₁ + π), starting at the nearest control-step start (pulse
  mode plays F from the step start: centring error ≤ Δt/2, 3.8° at Δt = 1800 s, a cos loss ≤ 0.2 %).

After the second arc a new plan is made from the then true state. Env settings required (set by the registry):
``action_mode="pulse"``, ``action_frame="RSW"``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from geosk_env.config import GeoSKConfig
from geosk_env.dynamics.checks import check_number
from geosk_env.dynamics.constants import EARTH_ROTATION_RATE
from geosk_env.dynamics.ideal_dv import (DAY_S, FIT_MIN_DAYS, NaturalDrift, natural_drift, secular_fit,
                                         sinc_half)
from geosk_env.dynamics.propagator import Propagator
from geosk_env.dynamics.station import lon_lat_radius_table

from ..config import ConfigIO
from .base import Policy

SIDEREAL_DAY_S = 2.0 * math.pi / EARTH_ROTATION_RATE
ORACLE_ENV = {"action_mode": "pulse", "action_frame": "RSW"}


@dataclass(frozen=True)
class OracleConfig(ConfigIO):
    """Settings of the true-state controller (defaults: ``configs/oracle.yaml``, tested equal; errors within ±0.05°)."""

    error_target_deg: float = 0.05    # the |longitude| and |latitude| error the controller plans to hold
    ecc_fraction: float = 0.6         # share of the longitude target given to the ±2e libration
    lon_time_days: float = 3.0        # mean longitude brought back to 0 in this time
    inc_step_deg: float = 0.001       # max inclination correction per plan beyond the secular feed-forward
    ecc_step: float = 1.5e-5          # max eccentricity correction per plan
    inc_gain: float = 0.25            # share of the inclination error (beyond the feed-forward) corrected per plan
    ecc_gain: float = 0.15            # share of the eccentricity error corrected per plan
    sample_s: float = 600.0           # prediction output step for the mean-element fit

    CONFIG_NAME = "oracle config"

    def __post_init__(self):
        for f in ("error_target_deg", "ecc_fraction", "lon_time_days", "inc_step_deg", "ecc_step", "inc_gain",
                  "ecc_gain", "sample_s"):
            object.__setattr__(self, f, check_number(f"oracle {f}", getattr(self, f), positive=True))
        for f in ("ecc_fraction", "inc_gain", "ecc_gain"):
            if getattr(self, f) > 1.0:
                raise ValueError(f"oracle {f} must be in (0, 1], got {getattr(self, f)}")


def _unit(x: np.ndarray) -> np.ndarray:
    n = float(np.linalg.norm(x))
    return x / n if n > 0 else np.zeros_like(x)


def _daily_mean(x: np.ndarray, n: int) -> np.ndarray:
    """Centred running mean over n samples (one day) per column; the ends use the samples available."""
    k = np.ones(n) / n
    w = np.convolve(np.ones(x.shape[0]), k, mode="same")
    return np.column_stack([np.convolve(x[:, j], k, mode="same") / w for j in range(x.shape[1])])


def _clip_norm(x: np.ndarray, limit: float) -> np.ndarray:
    n = float(np.linalg.norm(x))
    return x if n <= limit else x * (limit / n)


class OraclePolicy(Policy):
    """True-state two-arcs-a-day controller (module docstring). Call :meth:`observe_truth` before each predict."""

    uses_true_state = True

    def __init__(self, env_config: GeoSKConfig | str | Path | dict | None = None,
                 oracle_config: OracleConfig | str | Path | Mapping | None = None,
                 drift: NaturalDrift | None = None):
        """``drift``: a precomputed :func:`natural_drift` of this scenario over at least max(episode + 3 d, 1 yr)
        (it depends on the epoch, station, force model and spacecraft only; tests share one)."""
        super().__init__(env_config)
        c = self.env_config
        if c.action_mode != "pulse" or c.action_frame != "RSW":
            raise ValueError(f"the oracle needs action_mode='pulse' and action_frame='RSW', got "
                             f"{c.action_mode!r}, {c.action_frame!r}")
        if oracle_config is None:
            oracle_config = OracleConfig()
        elif isinstance(oracle_config, (str, Path)):
            oracle_config = OracleConfig.from_yaml(oracle_config)
        elif isinstance(oracle_config, Mapping):
            oracle_config = OracleConfig.from_dict(oracle_config)
        self.cfg: OracleConfig = oracle_config
        sc = c.spacecraft_model
        self.isp_g0 = sc.isp_s * 9.80665
        horizon_days = c.epoch_range_days + c.episode_days + 3.0
        self.prop = Propagator(c.epoch, (0.0, horizon_days * DAY_S), c.force_model_resolved, sc, c.integrator)
        # the natural drift of the scenario: secular rate and periodic part of the inclination vector, SRP e ellipse
        fit_days = max(horizon_days, FIT_MIN_DAYS)
        if drift is None or drift.t_s[-1] < fit_days * DAY_S - 1.0:
            drift = natural_drift(c, fit_days, 1800.0)
        self.drift = drift
        self._drift_t = drift.t_s
        self.inc_fit = secular_fit(drift.t_s, drift.inc_true)
        day = int(round(DAY_S / (drift.t_s[1] - drift.t_s[0])))
        # periodic natural motion (daily means): what is left to librate
        self._inc_per = _daily_mean(drift.inc_true - self.inc_fit.y0 - np.outer(drift.t_s, self.inc_fit.rate), day)
        e_nat = _daily_mean(drift.ecc - drift.ecc.mean(axis=0), day)
        self.ecc_natural = float(np.max(np.linalg.norm(e_nat, axis=1)))
        self.ecc_held = min(self.ecc_natural, 0.5 * self.cfg.ecc_fraction * math.radians(self.cfg.error_target_deg))
        self._e_nat = e_nat
        self.v_mps, self.a_m = drift.v_mps, drift.r_m
        self.lon_acc = -3.0 * float(secular_fit(drift.t_s, drift.along_mps).rate[0]) / drift.r_m  # λ̈ [rad/s²]
        self.plans: list[dict[str, Any]] = []
        self.reset()

    # -- truth hook ----------------------------------------------------------------------------------------
    def observe_truth(self, info: Mapping[str, Any]) -> None:
        """Store the env's true state (``info`` of reset/step): t_s, r_eme2000_m, v_eme2000_mps, mass_kg."""
        try:
            t = float(np.asarray(info["t_s"]).reshape(-1)[0])
            r = np.asarray(info["r_eme2000_m"], float).reshape(3)
            v = np.asarray(info["v_eme2000_mps"], float).reshape(3)
            m = float(np.asarray(info["mass_kg"]).reshape(-1)[0])
        except KeyError as exc:
            raise ValueError(f"observe_truth needs the env info keys t_s, r_eme2000_m, v_eme2000_mps, mass_kg; "
                             f"missing {exc}") from None
        self._truth = (t, r, v, m)

    def reset(self) -> None:
        super().reset()
        self._truth = None
        self._arcs: list[dict[str, Any]] = []  # pending arcs: start_s, dur_s, dir_rsw (3,)
        self._t_end_prev: float | None = None

    # -- targets from the natural drift ----------------------------------------------------------------------
    def inc_target(self, t_s: float) -> np.ndarray:
        """The periodic natural inclination-vector motion P(t) (daily mean, secular trend removed) [rad]."""
        return np.array([np.interp(t_s, self._drift_t, self._inc_per[:, j]) for j in range(2)])

    def ecc_natural_at(self, t_s: float) -> np.ndarray:
        return np.array([np.interp(t_s, self._drift_t, self._e_nat[:, j]) for j in range(2)])

    # -- planning ----------------------------------------------------------------------------------------------
    def mean_elements(self, t0: float, r: np.ndarray, v: np.ndarray, m: float) -> dict[str, Any]:
        """Fit of one sidereal day of predicted free motion from (t0, r, v, m) (module docstring)."""
        ts = t0 + np.arange(0.0, SIDEREAL_DAY_S + 1e-6, self.cfg.sample_s)
        traj = self.prop.propagate(r, v, m, t_out=ts)
        # the env's own frame table (what its observations use), not the ~100× slower ERFA reference path
        lon, lat, _ = lon_lat_radius_table(self.prop.frame_table, ts, traj.r_eme2000_m)
        lon = np.radians((lon - self.env_config.station_lon_deg + 180.0) % 360.0 - 180.0)
        lat = np.radians(lat - self.env_config.station_lat_deg)
        ra = np.unwrap(np.arctan2(traj.r_eme2000_m[:, 1], traj.r_eme2000_m[:, 0]))
        t_mid = 0.5 * (ts[0] + ts[-1])
        tau = ts - t_mid
        c, s = np.cos(ra), np.sin(ra)
        # no λ̈ column: over one revolution a quadratic leaks into the daily e terms (measured: 50× the true λ̈);
        # λ̈ comes from the secular along-track acceleration of the natural drift instead
        a_lon = np.column_stack([np.ones_like(tau), tau, c, s])
        k_lon, *_ = np.linalg.lstsq(a_lon, lon, rcond=None)
        a_lat = np.column_stack([np.ones_like(tau), c, s, tau * c, tau * s])
        k_lat, *_ = np.linalg.lstsq(a_lat, lat, rcond=None)
        return {"t": ts, "ra": ra, "t_mid": t_mid, "lon": k_lon[0], "drift": k_lon[1], "lon_acc": self.lon_acc,
                "e": np.array([k_lon[3] / 2.0, -k_lon[2] / 2.0]), "i": -k_lat[1:3], "i_rate": -k_lat[3:5]}

    def _passage(self, el: dict[str, Any], node: float, t_after: float) -> float:
        """First time ≥ t_after when the predicted right ascension passes ``node`` (mod 2π)."""
        ra, ts = el["ra"], el["t"]
        base = ra[0] + ((node - ra[0]) % (2.0 * math.pi))
        for k in range(3):
            target = base + 2.0 * math.pi * k
            if target > ra[-1]:  # beyond the window: extrapolate at the mean rate
                tc = ts[-1] + (target - ra[-1]) / EARTH_ROTATION_RATE
            else:
                tc = float(np.interp(target, ra, ts))
            if tc >= t_after:
                return tc
        return tc

    def plan(self, t0: float, r: np.ndarray, v: np.ndarray, m: float) -> None:
        """Two arcs from the true state at t0 (module docstring); appends them to the pending arcs."""
        el = self.mean_elements(t0, r, v, m)
        v0, a0 = self.v_mps, self.a_m
        t_end = t0 + SIDEREAL_DAY_S
        span = t_end - (self._t_end_prev if self._t_end_prev is not None else t0)
        # inclination: secular feed-forward plus a rate-limited correction toward the periodic target
        i_free = el["i"] + el["i_rate"] * (t_end - el["t_mid"])
        secular = -self.inc_fit.rate * span
        d_i = secular + _clip_norm(self.cfg.inc_gain * (self.inc_target(t_end) - i_free - secular),
                                   math.radians(self.cfg.inc_step_deg))
        # eccentricity: toward the (shrunk) natural SRP ellipse
        ratio = self.ecc_held / self.ecc_natural if self.ecc_natural > 0 else 0.0
        e_step_nat = self.ecc_natural_at(t_end) - self.ecc_natural_at(el["t_mid"])
        e_free = el["e"] + e_step_nat
        ff = -(1.0 - ratio) * (self.ecc_natural_at(t_end) - self.ecc_natural_at(t_end - span))  # shrink the ellipse
        d_e = ff + _clip_norm(self.cfg.ecc_gain * (ratio * self.ecc_natural_at(t_end) - e_free - ff), self.cfg.ecc_step)
        # mean longitude / drift
        tau = self.cfg.lon_time_days * DAY_S
        dt_e = t_end - el["t_mid"]
        lon_e = el["lon"] + el["drift"] * dt_e + 0.5 * el["lon_acc"] * dt_e ** 2
        drift_e = el["drift"] + el["lon_acc"] * dt_e
        d_drift = (-lon_e / tau - 0.5 * el["lon_acc"] * tau) - drift_e
        # burns at the nodes
        u = _unit(d_i)
        node = math.atan2(u[0], -u[1]) if np.any(u) else 0.0
        c_hat = np.array([math.cos(node), math.sin(node)])
        s_hat = np.array([math.sin(node), -math.cos(node)])
        n_b = 0.5 * v0 * float(np.linalg.norm(d_i))
        t_sum = -a0 * d_drift / 3.0
        t_diff = 0.5 * v0 * float(d_e @ c_hat)
        r_b = 0.5 * v0 * float(d_e @ s_hat)
        thrust_acc = self.thrust_n / m
        start_fix = None
        # First plan: the injected state may drift fast (the station point is not a synchronous orbit) and the first
        # node may be half a day away; if the free longitude (mean + 2e) would pass 80 % of the target before it, fix
        # the drift now with a separate along-track arc (at most a·|ΔD|/3, once) instead of folding it into the burns.
        half_arc = 0.5 * math.hypot(n_b, 0.5 * t_sum) / thrust_acc  # an arc is centred on its node: it needs this lead
        t_first = min(self._passage(el, node, t0 + half_arc), self._passage(el, node + math.pi, t0 + half_arc))
        lon_first = max(abs(el["lon"] + el["drift"] * (t - el["t_mid"])) for t in (t0, t_first))
        if (self._t_end_prev is None and abs(t_sum) > 0.0
                and lon_first + 2.0 * float(np.linalg.norm(el["e"])) > 0.8 * math.radians(self.cfg.error_target_deg)):
            # two halves half a revolution apart: the drift changes, the e-vector does not (Δe ∝ T (cos L, sin L))
            dur = 0.5 * abs(t_sum) / thrust_acc
            d = np.array([0.0, math.copysign(1.0, t_sum), 0.0])
            start_fix = [{"tc_s": t0 + 0.5 * dur + k * 0.5 * SIDEREAL_DAY_S, "dur_s": dur, "dir_rsw": d,
                          "dv_mps": 0.5 * abs(t_sum)} for k in (0, 1)]
            t0_arcs = t0 + dur
            t_sum = 0.0
        else:
            t0_arcs = t0
        arcs = []
        for k, sgn in enumerate((1.0, -1.0)):
            eff = 1.0
            for _ in range(4):  # arc length from the burn, efficiency from the arc length
                vec = np.array([sgn * r_b / eff, 0.5 * (t_sum + sgn * t_diff / eff), sgn * n_b / eff])
                dur = float(np.linalg.norm(vec)) / thrust_acc
                eff = sinc_half(EARTH_ROTATION_RATE * dur)
            tc = self._passage(el, node + (0.0 if k == 0 else math.pi), t0_arcs + 0.5 * dur)
            arcs.append({"tc_s": tc, "dur_s": dur, "dir_rsw": _unit(vec), "dv_mps": float(np.linalg.norm(vec))})
        if start_fix is not None:  # the start-up drift fix: its first half flies now
            arcs.extend(start_fix)
        arcs.sort(key=lambda x: x["tc_s"])
        t_free = t0  # the next arc starts at a step start, not before this (no overlap, not in the past)
        for arc in arcs:
            k_start = max(int(round((arc["tc_s"] - 0.5 * arc["dur_s"]) / self.dt_s)),
                          int(math.ceil((t_free - 1e-6) / self.dt_s)))
            arc["start_s"] = k_start * self.dt_s
            arc["centre_err_s"] = arc["start_s"] + 0.5 * arc["dur_s"] - arc["tc_s"]
            t_free = arc["start_s"] + arc["dur_s"]
        self._arcs = arcs
        self._t_end_prev = t_end
        self.plans.append({"t_s": t0, "node_deg": math.degrees(node) % 360.0, "d_i_deg": np.degrees(d_i).tolist(),
                           "d_e": d_e.tolist(), "d_drift_deg_per_day": math.degrees(d_drift) * DAY_S,
                           "lon_deg": math.degrees(el["lon"]), "i_deg": np.degrees(el["i"]).tolist(),
                           "e": el["e"].tolist(), "arcs": [dict(a, dir_rsw=a["dir_rsw"].tolist()) for a in arcs]})

    # -- acting ------------------------------------------------------------------------------------------------
    def _act(self, obs: np.ndarray, state: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        if obs.shape[0] != 1:
            raise ValueError(f"the oracle controls one satellite (one observation row), got {obs.shape[0]}")
        if self._truth is None:
            raise RuntimeError("the oracle reads the true state: call observe_truth(info) before predict "
                               "(agents.benchmark.episodes.run_episode does for policies with uses_true_state)")
        t, r, v, m = self._truth
        if not self._arcs:
            self.plan(t, r, v, m)
        action = np.zeros((1, 3))
        while self._arcs and self._arcs[0]["start_s"] + self._arcs[0]["dur_s"] <= t + 1e-6:
            self._arcs.pop(0)
        if self._arcs:
            arc = self._arcs[0]
            if arc["start_s"] <= t + 1e-6:
                remaining = arc["start_s"] + arc["dur_s"] - t
                action[0] = arc["dir_rsw"] * min(1.0, remaining / self.dt_s)
                if remaining <= self.dt_s + 1e-6:
                    self._arcs.pop(0)
        return action, state
