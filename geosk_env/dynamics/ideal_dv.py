"""Ideal station-keeping ΔV of a scenario and its physical limit, from the scenario's force model.

The perturbing acceleration a_p = a_total − (−μ r/r³) of the scenario's force model is sampled along the
station point's trajectory (at rest in ITRF) over the span (:func:`natural_drift`). Its secular effects are
cancelled at the least cost (Soop, *Handbook of Geostationary Orbits*, 1994, §4–5; the impulsive minimum for a
drift of fixed direction).

Today's ideal (:func:`ideal_delta_v`, kept with its numbers and names)
---------------------------------------------------------------------
* **north–south** — the change of the orbit-normal direction. With h = r × v, ḣ = r × a_p, and for a circular
  equatorial orbit Δn_xy = Δh_xy / h, so cancelling it costs v·|Δn_xy| = |∫ (r × a_p)_xy dt| / r, with the
  xy axes of **EME2000** (the J2000 mean equator);
* **east–west** — the along-track component drives the semi-major axis (ȧ = 2 a_S / n); cancelling its net part
  costs |∫ a_p·Ŝ dt| (Ŝ the along-track unit vector). At 143°E this is the tesseral (mostly J₂₂) term:
  the classical 1.74·|sin 2(λ − λ₂₂)| m/s/yr with λ₂₂ = −14.9° gives 1.21 m/s/yr; the sum is ns + ew.

The physical limit (:func:`physical_limit`)
-------------------------------------------
1. **N–S against the true equator of date.** The latitude of the benchmark is geocentric, from ITRF, so the
   inclination that matters is the angle between the orbit normal n and the ITRF pole p(t) (the CIP to 0.3″ of
   polar motion), i = n_xy − p_xy to first order (tilt² ~ 5e-6 relative). Its drift is ṅ − ṗ: the luni-solar
   torque minus the precession–nutation of the pole (p from :func:`geosk_env.dynamics.frames.itrf_to_eme2000_matrix`,
   ~20″/yr). Only the **secular** part has to be paid for: the inclination vector's periodic terms (solar
   semi-annual ~0.02°, lunar fortnightly ~0.004°) are left to librate if they fit in the latitude target. The
   secular rate b is the linear term of a least-squares fit of the cumulative drift with the annual, semi-annual,
   monthly and fortnightly harmonics (:func:`secular_fit`) over max(span, 1 year); ns_true = v·|b|·span.
2. **E–W folded into the N–S arcs.** Two burns a day at the nodes L₁, L₁+π that are optimal for the N–S job
   (centred where the cross-track thrust turns the inclination vector against b). With cross-track N, along-track
   T and radial R components at those nodes, Gauss's equations for a near-circular equatorial orbit (Soop §3.3;
   Vallado §9.3) give

       Δn_xy = (N₁ − N₂)/v (sin L₁, −cos L₁),   Δλ̇ = −3 (T₁ + T₂)/a,
       Δe = [2 (T₁ − T₂) (cos L₁, sin L₁) + (R₁ − R₂) (sin L₁, −cos L₁)] / v,

   so the secular E–W job T_d per day is split T₁ = T₂ = T_d/2 (no e change), and one thrust vector per burn
   costs √(N² + T²) instead of N + T: Σ 2√(N² + (T_d/2)²) − Σ 2N ≈ Σ T_d²/(4N) per day — second order (~0.01 m/s/yr
   at 143°E against 1.2 separately).
3. **Finite arcs.** A constant RSW-direction arc of angular length φ centred on the node delivers the periodic
   (i, e) components with efficiency sinc(φ/2) = sin(φ/2)/(φ/2) (∫cos over ±φ/2); the drift (T sum) at 1. The arc's
   length follows from the thrust: φ = ω_E·|ΔV_burn|·m/F, m the mass on that day (rocket equation), solved by
   fixed-point iteration. Next-ETS: 0.069 m/s per burn at 1.67e-5 m/s² → 69 min, φ ≈ 17°, loss 0.38 %.
4. **Holding the errors within the target** (Soop §4–5). SRP (a_srp = P·Cr·A/m at 1 au) turns the eccentricity
   vector, ė = (3/2)(a_srp/v)(−ŝ_y, ŝ_x)(au/d)², ŝ the Sun's unit vector: the natural "sun-pointing" ellipse of
   radius e_r ≈ (3/2) a_srp/(v n_sun) (3.2e-4 for Next-ETS), a daily longitude libration ±2e. The periodic
   luni-solar along-track terms add a mean-longitude libration (the "drift share" d_s, from the harmonic part of
   ∫a_S dt, λ̈ = −3 a_S/a). If 2e_r > target − d_s, the e-vector is held on the shrunk ellipse
   e_c = (target − d_s)/2 (sun-pointing perigee strategy): the daily correction Δe_d = −(1 − e_c/e_r)·Δe_nat is
   folded into the same two burns (T₁ − T₂ = v Δe∥/2, R₁ − R₂ = v Δe⊥, with ∥ along the node line), also at
   efficiency sinc(φ/2). Done separately with tangential burns it would cost (v/2)|Δe| (``ecc_separate_mps``).

A finite episode that starts at i = 0 (the station) and ends on the periodic path P(T) pays
v·|bT − P(t0)| ≈ ns_true − v P(t0)·b̂ instead (``ns_start_offset_mps``, up to ~v·0.03° = 1.6 m/s either way): the
limit is the steady state; a controller may beat it over one episode by at most that end effect.

Limit per day = Σ_k |(R_k, T_k, N_k)| over the two burns with every term above; ``ideal_true`` = ns_true + the
folded E–W (impulsive). Within the family "two burns a day at the N–S nodes" it is a lower bound of what a
true-state controller holding the target spends; not included: the eclipse seasons' SRP gap (shrinks the e
circle, lowers the cost), the Earth–Sun distance in e_r (±3.4 % over the year, ~0 net), and navigation.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from .constants import (EARTH_ROTATION_RATE, G0_STANDARD, GM_EARTH_EGM96, JULIAN_YEAR_S, SECONDS_PER_DAY, SRP_D_REF,
                        SRP_P_REF)

YEAR_S = JULIAN_YEAR_S  # kept: the public name of this module
DAY_S = SECONDS_PER_DAY
# Periods of the harmonics fitted beside the secular trend [days]: Sun (semi-annual), Moon (tropical month and its
# half: the fortnightly term of the lunar torque). The 18.6-yr nodal term is secular over a year. No annual term:
# over a one-year window it is degenerate with the trend (measured: adding it moves the N–S trend by 0.09 m/s/yr and
# the E–W one by 4 %, and puts a spurious 0.02° annual mean-longitude term in); the physical annual terms (the Sun's
# distance, ±5 % of its torque) are ~0.001° in i, below that.
HARMONIC_PERIODS_DAYS = (182.6211, 27.321582, 13.660791)
FIT_MIN_DAYS = 365.25  # the secular fit needs a year to separate the annual terms from the trend


@dataclass
class IdealDeltaV:
    """Ideal ΔV over the span and per year [m/s]; ``inclination_drift_deg`` the uncancelled |Δi_vec|."""

    days: float
    ns_mps: float
    ew_mps: float
    ns_mps_per_year: float
    ew_mps_per_year: float
    inclination_drift_deg: float

    @property
    def total_mps_per_year(self) -> float:
        return self.ns_mps_per_year + self.ew_mps_per_year

    def to_dict(self) -> dict[str, float]:
        return {"days": self.days, "ns_mps": self.ns_mps, "ew_mps": self.ew_mps,
                "ns_mps_per_year": self.ns_mps_per_year, "ew_mps_per_year": self.ew_mps_per_year,
                "total_mps_per_year": self.total_mps_per_year, "inclination_drift_deg": self.inclination_drift_deg}


@dataclass
class NaturalDrift:
    """Cumulative secular-effect integrals of the force model along the station point's trajectory.

    ``inc_eme2000`` (K, 2): ∫ ṅ_xy dt [rad] (EME2000 axes; ṅ = (r × a_p)/(r v), r, v the station's); ``pole`` (K, 2):
    p(t)_xy − p(0)_xy [rad], p the ITRF pole in EME2000; ``along_mps`` (K,): ∫ a_p·Ŝ dt [m/s].
    """

    t_s: np.ndarray
    inc_eme2000: np.ndarray
    pole: np.ndarray
    along_mps: np.ndarray
    torque_over_r_mps: np.ndarray  # (2,) |∫(r × a_p)_xy dt| / r over the whole sampled span: the old ns term [m/s]
    ecc: np.ndarray                # (K, 2) ∫ ė dt, Gauss: ė = (R sin L + 2T cos L, −R cos L + 2T sin L)/v (EME2000 xy)
    v_mps: float
    r_m: float

    @property
    def inc_true(self) -> np.ndarray:
        """∫ (ṅ − ṗ)_xy dt [rad]: the inclination-vector drift relative to the true equator of date."""
        return self.inc_eme2000 - self.pole


def natural_drift(config, days: float, step_s: float = 1800.0) -> NaturalDrift:
    """Sample a_p along the station point over [0, days] every ``step_s`` and integrate (trapezoid).

    1800 s resolves the daily and half-daily luni-solar terms (halving it changes the result by < 0.1 %).
    """
    from .propagator import Propagator
    from .station import StationPoint, station_pv_pole_batch_nb

    days = float(days)
    if not (days > 0.0 and math.isfinite(days)):
        raise ValueError(f"days must be > 0, got {days}")
    if not (step_s > 0.0 and math.isfinite(step_s)):
        raise ValueError(f"step_s must be > 0, got {step_s}")
    span = days * DAY_S
    prop = Propagator(config.epoch, (0.0, span + 1.0), config.force_model_resolved, config.spacecraft_model,
                      config.integrator)
    station = StationPoint(config.station_lon_deg, config.station_lat_deg, config.station_radius_m)
    t = np.linspace(0.0, span, int(round(span / step_s)) + 1)
    # the station state and the ITRF pole through the propagator's frame table (the env's own frames; the ERFA
    # path agrees within 1e-3 m at GEO, tests/test_ideal_dv.py, and took 90 % of this function's time)
    ft = prop.frame_table
    x, pole = np.empty((t.size, 6)), np.empty((t.size, 2))
    station_pv_pole_batch_nb(ft.meta, ft.values, np.ascontiguousarray(station.r_itrf_m), t, x, pole)
    r, v = x[:, :3], x[:, 3:]
    mass = float(config.spacecraft_model.mass_kg)
    rn = np.linalg.norm(r, axis=1, keepdims=True)
    a_p = prop.accelerations(t, r, v, mass) + GM_EARTH_EGM96 * r / rn ** 3
    torque_xy = np.cross(r, a_p)[:, :2] / rn  # = v·ṅ_xy [m/s²]
    s_hat = np.cross(np.cross(r, v), r)
    a_s = np.sum(a_p * s_hat / np.linalg.norm(s_hat, axis=1, keepdims=True), axis=1)
    v_mean = float(np.mean(np.linalg.norm(v, axis=1)))
    dt = np.diff(t)
    cum_torque = np.vstack([np.zeros(2), np.cumsum(0.5 * (torque_xy[1:] + torque_xy[:-1]) * dt[:, None], axis=0)])
    along = np.concatenate([[0.0], np.cumsum(0.5 * (a_s[1:] + a_s[:-1]) * dt)])
    # eccentricity vector (Gauss's equations for a near-circular equatorial orbit, L the station's right ascension)
    a_r = np.sum(a_p * r / rn, axis=1)
    lam = np.arctan2(r[:, 1], r[:, 0])
    e_rate = np.column_stack([a_r * np.sin(lam) + 2.0 * a_s * np.cos(lam),
                              -a_r * np.cos(lam) + 2.0 * a_s * np.sin(lam)]) / v_mean
    ecc = np.vstack([np.zeros(2), np.cumsum(0.5 * (e_rate[1:] + e_rate[:-1]) * dt[:, None], axis=0)])
    return NaturalDrift(t, cum_torque / v_mean, pole - pole[0], along, cum_torque[-1], ecc, v_mean,
                        float(np.mean(rn)))


def ideal_delta_v(config, days: float | None = None, step_s: float = 1800.0) -> IdealDeltaV:
    """Ideal N–S (EME2000 equator) and E–W ΔV of a :class:`geosk_env.config.GeoSKConfig` scenario over ``days``.

    ``days`` defaults to the episode. Kept as before (the numbers of every existing report); see
    :func:`physical_limit` for the corrected ideal and the limit.
    """
    days = float(config.episode_days if days is None else days)
    if not days > 0.0:
        raise ValueError(f"days must be > 0, got {days}")
    nd = natural_drift(config, days, step_s)
    span = days * DAY_S
    ns = float(np.linalg.norm(nd.torque_over_r_mps))
    ew = float(abs(nd.along_mps[-1]))
    scale = YEAR_S / span
    return IdealDeltaV(days, ns, ew, ns * scale, ew * scale, float(np.degrees(ns / nd.v_mps)))


# ---------------------------------------------------------------------------------------------------------
# secular / periodic split
@dataclass
class SecularFit:
    """y(t) ≈ y0 + rate·t + Σ_k c_k cos(ω_k t) + s_k sin(ω_k t) per column; t in s."""

    y0: np.ndarray        # (m,)
    rate: np.ndarray      # (m,) per second
    omega: np.ndarray     # (K,) rad/s
    cos: np.ndarray       # (K, m)
    sin: np.ndarray       # (K, m)

    def periodic(self, t_s) -> np.ndarray:
        """The harmonic part at t (N,) → (N, m)."""
        wt = np.multiply.outer(np.asarray(t_s, float), self.omega)
        return np.cos(wt) @ self.cos + np.sin(wt) @ self.sin

    def periodic_integral(self, t_s) -> np.ndarray:
        """∫ of the harmonic part (the antiderivative without constant) at t (N,) → (N, m)."""
        wt = np.multiply.outer(np.asarray(t_s, float), self.omega)
        return (np.sin(wt) / self.omega) @ self.cos - (np.cos(wt) / self.omega) @ self.sin


def secular_fit(t_s: np.ndarray, y: np.ndarray, periods_days=HARMONIC_PERIODS_DAYS) -> SecularFit:
    """Least-squares trend + harmonics of ``y`` (N,) or (N, m) sampled at ``t_s`` (N,) [s] (numpy lstsq)."""
    t = np.asarray(t_s, float)
    yy = np.asarray(y, float)
    yy = yy[:, None] if yy.ndim == 1 else yy
    omega = 2.0 * np.pi / (np.asarray(periods_days, float) * DAY_S)
    wt = np.multiply.outer(t, omega)
    a = np.column_stack([np.ones_like(t), t, np.cos(wt), np.sin(wt)])
    coef, *_ = np.linalg.lstsq(a, yy, rcond=None)
    k = omega.size
    return SecularFit(coef[0], coef[1], omega, coef[2:2 + k], coef[2 + k:2 + 2 * k])


def sun_unit_eme2000(epoch, t_s) -> tuple[np.ndarray, np.ndarray]:
    """Geocentric unit vector to the Sun (N, 3) and distance [m] (N,) at TT seconds ``t_s`` (ERFA epv00).

    epv00's BCRS axes are the GCRS's to 23 mas (the frame bias), below anything the e-vector model resolves; TDB − TT
    (< 2 ms) is ignored.
    """
    import erfa

    t = np.atleast_1d(np.asarray(t_s, float))
    tt1, tt2 = epoch.tt_jd(t)
    pvh, _ = erfa.epv00(tt1, tt2)
    r_sun = -pvh["p"] * SRP_D_REF if pvh.dtype.names else -pvh[..., 0, :] * SRP_D_REF
    d = np.linalg.norm(r_sun, axis=1)
    return r_sun / d[:, None], d


def srp_eccentricity_path(config, t_s: np.ndarray) -> np.ndarray:
    """The natural SRP eccentricity vector (N, 2) at ``t_s``: ∫ (3/2)(a_srp/v)(−ŝ_y, ŝ_x)(au/d)² dt, centred so its
    mean over the samples is 0 (the sun-pointing ellipse; Soop §5.2). No shadow."""
    from .elements import synchronous_radius
    from .timescales import Epoch

    sc = config.spacecraft_model
    epoch = Epoch.from_utc_iso(str(config.epoch))
    t = np.asarray(t_s, float)
    s, d = sun_unit_eme2000(epoch, t)
    a_srp = SRP_P_REF * sc.cr * sc.area_m2 / sc.mass_kg
    v = EARTH_ROTATION_RATE * synchronous_radius()
    rate = 1.5 * a_srp / v * (SRP_D_REF / d)[:, None] ** 2 * np.column_stack([-s[:, 1], s[:, 0]])
    e = np.vstack([np.zeros(2), np.cumsum(0.5 * (rate[1:] + rate[:-1]) * np.diff(t)[:, None], axis=0)])
    return e - e.mean(axis=0)


def srp_eccentricity_radius(config) -> float:
    """Classical radius of the natural SRP eccentricity circle, e_r = (3/2)·P·Cr·(A/m)/(v·n_sun) (Soop eq. 5.2.5)."""
    from .elements import synchronous_radius

    sc = config.spacecraft_model
    a_srp = SRP_P_REF * sc.cr * sc.area_m2 / sc.mass_kg
    n_sun = 2.0 * math.pi / (365.2422 * DAY_S)
    return 1.5 * a_srp / (EARTH_ROTATION_RATE * synchronous_radius() * n_sun)


def sinc_half(phi: float) -> float:
    """sin(φ/2)/(φ/2): the efficiency of an arc of angular length φ centred on the optimal point."""
    x = 0.5 * phi
    return 1.0 if x < 1e-8 else math.sin(x) / x


# ---------------------------------------------------------------------------------------------------------
@dataclass
class PhysicalLimit:
    """The terms of the physical limit over ``days`` [m/s] (``*_per_year``: × 365.25 d / span); module docstring.

    ``ideal_true_mps`` = ns_true + ew_combined (impulsive); ``limit_mps`` = ideal_true + arc_loss + ecc_control.
    The old ideal (EME2000 equator, E–W separate) is ``ideal_old_mps`` = ns_eme2000_net + ew_separate.
    """

    days: float
    error_target_deg: float
    ns_eme2000_net_mps: float       # old N–S: |net ∫ṅ_xy| vs the EME2000 equator (= IdealDeltaV.ns_mps)
    ns_true_net_mps: float          # the same vs the true equator of date (net vector over the span)
    ns_true_mps: float              # secular N–S vs the true equator (what is paid): v·|b|·span
    ew_separate_mps: float          # old E–W: |net ∫a_S dt| (= IdealDeltaV.ew_mps)
    ew_secular_mps: float           # secular E–W: |fitted rate of ∫a_S|·span
    ew_combined_mps: float          # extra cost of the E–W folded into the N–S burns (impulsive)
    arc_loss_mps: float             # finite-arc loss (sinc) at the scenario's F/m
    ecc_control_mps: float          # extra cost of holding e on the shrunk ellipse, folded into the burns
    ecc_separate_mps: float         # the same e control by separate tangential impulses, for comparison
    inclination_rate_deg_per_year: float   # |b| (true equator)
    pole_rate_arcsec_per_year: float       # |ṗ| (precession–nutation of the true pole vs EME2000), secular fit
    node_ra_deg: float              # right ascension L₁ of the first burn (the second at L₁ + 180°)
    inc_libration_deg: float        # radius of the periodic inclination-vector motion left uncorrected
    ns_start_offset_mps: float      # v·P(t0)·b̂: what an episode from i = 0 ending on the periodic path saves (± end effect)
    ecc_natural: float              # max |natural SRP e-vector| (the ellipse's semi-major axis)
    ecc_held: float                 # e radius held (= ecc_natural if it fits the target)
    drift_share_deg: float          # half-range of the periodic mean-longitude motion (+ the daily parabola)
    arc_duration_s: float           # mean arc duration
    arc_angle_deg: float            # mean arc angular length φ
    ns_box_credit_mps: float = 0.0  # v·(target − libration): the secular inclination an episode that starts at i = 0
    #                                 may leave uncorrected at its end (it ends at the target's edge); one-off, not a rate
    granularity_mps: float = 0.0    # extra arc loss of burns no shorter than min_arc_s
    min_arc_s: float = 0.0          # the shortest burn allowed (a firing rule's minimum on-time; 0: no such rule)

    @property
    def ideal_old_mps(self) -> float:
        return self.ns_eme2000_net_mps + self.ew_separate_mps

    @property
    def ideal_true_mps(self) -> float:
        return self.ns_true_mps + self.ew_combined_mps

    @property
    def limit_mps(self) -> float:
        return self.ideal_true_mps + self.arc_loss_mps + self.ecc_control_mps + self.granularity_mps

    @property
    def episode_bound_mps(self) -> float:
        """The least any controller can spend over THIS episode: the limit less the start offset and the box credit.

        A controller that lets the inclination drift from 0 to the edge of the error target without paying for it
        (a minimum-fuel MPC does) spends less than the steady-state ``limit_mps`` over one finite episode; this
        bound accounts for it, so that an episode's ΔV is compared with what is physically possible in it.
        """
        return max(self.limit_mps - self.ns_start_offset_mps - self.ns_box_credit_mps, 0.0)

    def per_year(self, value_mps: float) -> float:
        return value_mps * YEAR_S / (self.days * DAY_S)

    @property
    def ideal_true_mps_per_year(self) -> float:
        return self.per_year(self.ideal_true_mps)

    @property
    def limit_mps_per_year(self) -> float:
        return self.per_year(self.limit_mps)

    def to_dict(self) -> dict[str, float]:
        d = asdict(self)
        if self.min_arc_s == 0.0:  # no minimum burn: the record of a scenario without firing rules, as before them
            del d["granularity_mps"], d["min_arc_s"]
        for k in ("ideal_old_mps", "ideal_true_mps", "limit_mps", "episode_bound_mps"):
            d[k] = getattr(self, k)
        for k in [k for k in d if k.endswith("_mps")]:
            d[k + "_per_year"] = self.per_year(d[k])
        return d


def physical_limit(config, days: float | None = None, error_target_deg: float = 0.05, step_s: float = 1800.0,
                   drift: NaturalDrift | None = None, burn_cost=None,
                   arc_thrust_n: float | None = None, arc_efficiency=None, min_arc_s: float = 0.0) -> PhysicalLimit:
    """The physical limit of a scenario over ``days`` (default the episode) holding |errors| ≤ ``error_target_deg``.

    The secular rates are fitted over max(days, 1 year) from the epoch (``drift``: a precomputed
    :func:`natural_drift` over at least that). See the module docstring for the derivation. ``burn_cost(R, T, N)``
    is the propellant ΔV of one burn (None: a freely pointed thrust vector, the norm;
    :func:`geosk_env.ops.limit.thruster_burn_cost` for fixed thrusters), ``arc_thrust_n`` the thrust at which a burn's propellant ΔV accumulates (the arc's length;
    default the spacecraft's thrust), ``arc_efficiency(day, burn, φ, node_ra)`` the efficiency of burn 0 (at the node
    ``node_ra`` [rad]) or 1 (at node_ra + π) of an arc of angular length φ on ``day`` (None: sinc(φ/2) for both;
    :func:`geosk_env.ops.limit.eclipse_arc_efficiency` moves burns out of the Earth's shadow). ``min_arc_s``: the
    shortest burn the thrusters may fire (a firing rule's minimum on-time); a day whose arc would be shorter pays the
    efficiency of an arc that long (``granularity_mps``; :mod:`geosk_env.ops.limit`), 0 for none.
    """
    min_arc_s = float(min_arc_s)
    if not (min_arc_s >= 0.0 and math.isfinite(min_arc_s)):
        raise ValueError(f"min_arc_s must be >= 0, got {min_arc_s}")
    days = float(config.episode_days if days is None else days)
    if not (days > 0.0 and math.isfinite(days)):
        raise ValueError(f"days must be > 0, got {days}")
    target = float(error_target_deg)
    if not (target > 0.0 and math.isfinite(target)):
        raise ValueError(f"error_target_deg must be > 0, got {error_target_deg}")
    fit_days = max(days, FIT_MIN_DAYS)
    if drift is None or drift.t_s[-1] < fit_days * DAY_S - 1.0:
        drift = natural_drift(config, fit_days, step_s)
    t = drift.t_s
    span = days * DAY_S
    k_end = int(np.searchsorted(t, span - 1e-6))
    v, a = drift.v_mps, drift.r_m
    sc = config.spacecraft_model

    inc_true = drift.inc_true
    fit_i = secular_fit(t, inc_true)
    fit_p = secular_fit(t, drift.pole)
    fit_a = secular_fit(t, drift.along_mps)
    b = fit_i.rate  # rad/s
    b_norm = float(np.linalg.norm(b))
    inc_per = fit_i.periodic(t[:k_end + 1])
    inc_lib = 0.5 * float(np.max(np.ptp(inc_per, axis=0))) if k_end > 0 else 0.0
    # node of the first burn: its cross-track thrust moves n_xy along (sin L1, -cos L1) = -b/|b|
    node = math.atan2(-b[0], b[1]) if b_norm > 0 else 0.0
    c_hat = np.array([math.cos(node), math.sin(node)])
    s_hat = np.array([math.sin(node), -math.cos(node)])

    # mean-longitude libration of the periodic along-track terms: λ = -(3/a) ∫ A dt, A = ∫ a_S dt
    lam_per = -3.0 / a * fit_a.periodic_integral(t[:k_end + 1])[:, 0]
    lam_ddot = abs(3.0 * float(fit_a.rate[0]) / a)
    drift_share = 0.5 * float(np.ptp(lam_per)) + lam_ddot * DAY_S ** 2 / 8.0  # + the daily-correction parabola

    # eccentricity: natural SRP ellipse and the radius the target allows
    e_nat = srp_eccentricity_path(config, t)
    e_r = float(np.max(np.linalg.norm(e_nat[:k_end + 1], axis=1)))
    e_allow = max(0.5 * (math.radians(target) - drift_share), 0.0)
    e_c = min(e_r, e_allow)
    shrink = 1.0 - e_c / e_r if e_r > 0 else 0.0

    n_days = int(math.ceil(days - 1e-9))
    day_edges = np.minimum(np.arange(n_days + 1) * DAY_S, span)
    e_at = np.column_stack([np.interp(day_edges, t, e_nat[:, j]) for j in range(2)])
    isp_g0 = sc.isp_s * G0_STANDARD
    acc_per_kg = sc.thrust_n if arc_thrust_n is None else float(arc_thrust_n)
    tot = {"imp_ns": 0.0, "imp_ew": 0.0, "arc": 0.0, "full": 0.0, "ecc_sep": 0.0, "gran": 0.0}
    efficiency = arc_efficiency if arc_efficiency is not None else (lambda day, burn, phi, node_ra: sinc_half(phi))
    dv_cum = 0.0
    durations, angles = [], []
    for d in range(n_days):
        dt_d = day_edges[d + 1] - day_edges[d]
        n_burn = 0.5 * v * b_norm * dt_d             # N per burn
        t_burn = 0.5 * abs(float(fit_a.rate[0])) * dt_d  # T per burn (drift)
        de = -shrink * (e_at[d + 1] - e_at[d])
        de_par, de_perp = float(de @ c_hat), float(de @ s_hat)
        if burn_cost is None:
            tot["imp_ns"] += 2.0 * n_burn
            tot["imp_ew"] += 2.0 * math.hypot(n_burn, t_burn)
        else:  # burn 1 pushes north, burn 2 south (module docstring, 2.)
            tot["imp_ns"] += burn_cost(0.0, 0.0, n_burn) + burn_cost(0.0, 0.0, -n_burn)
            tot["imp_ew"] += burn_cost(0.0, t_burn, n_burn) + burn_cost(0.0, t_burn, -n_burn)
        tot["ecc_sep"] += 0.5 * v * float(np.linalg.norm(de))
        mass = sc.mass_kg * math.exp(-dv_cum / isp_g0)

        def day_cost(with_e: bool, min_phi: float = 0.0) -> tuple[float, float]:
            # fixed point: the arc length from the burn size, each burn's efficiency from its arc length (no shorter
            # than min_phi)
            effs = [1.0, 1.0]
            for _ in range(8):
                comps = []
                for k_burn, sgn in enumerate((1.0, -1.0)):
                    eff = effs[k_burn]
                    tp = sgn * v * de_par / 4.0 if with_e else 0.0
                    rp = sgn * v * de_perp / 2.0 if with_e else 0.0
                    if burn_cost is None:
                        comps.append(math.sqrt((n_burn / eff) ** 2 + (t_burn + tp / eff) ** 2 + (rp / eff) ** 2))
                    else:
                        comps.append(burn_cost(rp / eff, t_burn + tp / eff, sgn * n_burn / eff))
                phi = EARTH_ROTATION_RATE * (sum(comps) / 2.0) * mass / acc_per_kg
                effs = [efficiency(d, k_burn, max(phi, min_phi), node) for k_burn in (0, 1)]
            return sum(comps), phi

        c_arc, _ = day_cost(False)
        c_full, phi = day_cost(True)
        tot["arc"] += c_arc
        tot["full"] += c_full
        if min_arc_s > 0.0:
            tot["gran"] += day_cost(True, EARTH_ROTATION_RATE * min_arc_s)[0] - c_full
        durations.append(phi / EARTH_ROTATION_RATE)
        angles.append(math.degrees(phi))
        dv_cum += c_full

    ns_true = v * b_norm * span
    if burn_cost is not None:
        ns_true = 0.5 * (burn_cost(0.0, 0.0, ns_true) + burn_cost(0.0, 0.0, -ns_true))
    return PhysicalLimit(
        days=days, error_target_deg=target,
        ns_eme2000_net_mps=float(np.linalg.norm(drift.inc_eme2000[k_end] * v)),
        ns_true_net_mps=float(np.linalg.norm(inc_true[k_end] * v)),
        ns_true_mps=ns_true,
        ew_separate_mps=float(abs(drift.along_mps[k_end])),
        ew_secular_mps=abs(float(fit_a.rate[0])) * span,
        ew_combined_mps=tot["imp_ew"] - tot["imp_ns"],
        arc_loss_mps=tot["arc"] - tot["imp_ew"],
        ecc_control_mps=tot["full"] - tot["arc"],
        ecc_separate_mps=tot["ecc_sep"],
        inclination_rate_deg_per_year=math.degrees(b_norm) * YEAR_S,
        pole_rate_arcsec_per_year=math.degrees(float(np.linalg.norm(fit_p.rate))) * 3600.0 * YEAR_S,
        node_ra_deg=math.degrees(node) % 360.0,
        inc_libration_deg=math.degrees(inc_lib),
        ns_start_offset_mps=float(v * inc_per[0] @ (b / b_norm)) if b_norm > 0 else 0.0,
        ecc_natural=e_r, ecc_held=e_c,
        drift_share_deg=math.degrees(drift_share),
        arc_duration_s=float(np.mean(durations)), arc_angle_deg=float(np.mean(angles)),
        ns_box_credit_mps=min(v * max(math.radians(target) - inc_lib, 0.0), ns_true),
        granularity_mps=tot["gran"], min_arc_s=min_arc_s,
    )


def scenario_yardstick(config, days: float, error_target_deg: float | None = None, limit=None,
                       track: str | None = None) -> dict:
    """The record every evaluation stores as ``ideal_dv``: :func:`ideal_delta_v` (the old ideal, its keys unchanged)
    plus ``physical_limit`` (:func:`physical_limit`, or ``limit`` with its signature: every term,
    ``total_mps_per_year`` = the steady-state limit, ``episode_bound_mps_per_year`` = the least this episode allows;
    ``track``, when given, names the limit's track). The evaluations call
    :func:`geosk_env.ops.limit.track_yardstick`, which picks the operations track's limit for a scenario with
    thrusters.

    ``error_target_deg`` defaults to half the smaller window half-width (±0.05° in the default ±0.1° window: the
    error bound the benchmark's targets are stated at).
    """
    if error_target_deg is None:
        w = config.window
        error_target_deg = 0.5 * min(w.lon_halfwidth_deg, w.lat_halfwidth_deg)
    record = ideal_delta_v(config, days).to_dict()
    lim = (physical_limit if limit is None else limit)(config, days, error_target_deg)
    record["physical_limit"] = {**lim.to_dict(), "total_mps_per_year": lim.limit_mps_per_year,
                                "episode_bound_mps_per_year": lim.per_year(lim.episode_bound_mps)}
    if track is not None:
        record["physical_limit"]["track"] = track
    return record
