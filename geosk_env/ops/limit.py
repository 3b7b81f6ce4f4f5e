"""The operations track's yardstick: the physical limit (:func:`geosk_env.dynamics.ideal_dv.physical_limit`) flown
with body-fixed thrusters.

A burn that must deliver along-track T and cross-track N costs, with thrusters of directions d_i (RSW), the least
propellant ΔV Σ x_i (x_i ≥ 0 each thruster's) with Σ x_i (d_i·Ŝ, d_i·Ŵ) = (T, N). Its radial part is left free:
the node-paired burns' radial pushes are equal and cancel in the eccentricity (Anzel, IEPC 1988), and leaving them
free relaxes the problem, so the limit stays a lower bound within the family of two burns a day at the nodes. The
linear programme is solved in closed form by its dual: cost(T, N) = max over the vertices y of the polygon
{y : (d_i·Ŝ, d_i·Ŵ)·y ≤ 1 for all i} of y·(T, N) (bounded because the thrusters reach ±S and ±W,
:func:`geosk_env.ops.thrusters.check_controllable`).

For the anti-nadir-4 layout (cant c, slew s) this is |N| / cos c while |T| ≤ |N|·tan c·sin s (the E–W job rides
free on the N–S pair, fired unequally), the classical cant loss of 1/cos c.

With ``eclipse_no_fire`` a node burn that would fall in the Earth's shadow is moved out of it
(:func:`eclipse_arc_efficiency`): the burn of angular length φ takes the lit orbit angles closest to its node, whose
efficiency is the mean of cos(θ − node) over them (sinc(φ/2) when the shadow is clear). The shadow is the umbra
cylinder of radius R_E − r·(R_☉ − R_E)/d_☉ (6 183 km at GEO) about the anti-Sun line; the satellite is in it when
r²(1 − cos²θ·cos²δ☉) < R_u² (θ the angle from the anti-Sun direction, δ☉ the Sun's declination), so a day's shadow
is the orbit angles within η of the anti-Sun right ascension, cos η = √(1 − (R_u/r)²) / cos δ☉ (no eclipse when
that exceeds 1: outside the eclipse seasons). The umbra is the narrowest shadow any ``min_power_fraction`` forbids,
so the limit stays a lower bound.

With ``firing`` (on/off firings of at least ``min_on_s``) a node burn cannot be shorter than the minimum on-time.
A day whose arc φ would be shorter than ω·min_on_s (ω the Earth's rotation rate) has its ΔV flown in a burn at
least that long, whose efficiency is at most sinc(ω·min_on_s/2): several days' ΔV merged into one burn of length
L ≥ min_on_s pays sinc(L/2) ≤ sinc(ω·min_on_s/2). So each such day is charged the efficiency of an arc
min_on_s long; the extra over the finite-arc term is ``granularity_mps``, a lower bound again. It is zero on the
days whose arcs are longer than the minimum on-time (on the shipped ops scenarios the mean arcs are 9–48 min
against 10 min, and the term is at most 0.001 m/s/yr). The gaps between firings (``min_off_s``) and the firings a day do not bind the two node burns a day of the
limit (12 h apart, two thrusters each: four firings) and are not in it.
"""
from __future__ import annotations

import itertools
import math

import numpy as np

from ..dynamics.constants import R_EARTH_EGM96, R_SUN, SECONDS_PER_DAY
from ..dynamics.ideal_dv import PhysicalLimit, physical_limit, scenario_yardstick, sinc_half, sun_unit_eme2000
from ..dynamics.timescales import Epoch
from .thrusters import Thruster


def dual_vertices(units: tuple[Thruster, ...]) -> np.ndarray:
    """Vertices (M, 2) of {y : A y ≤ 1}, A's rows the thrusters' (S, W) components."""
    a = np.array([u.unit[1:3] for u in units])
    verts = []
    for i, j in itertools.combinations(range(len(a)), 2):
        m = a[[i, j]]
        if abs(np.linalg.det(m)) < 1e-12:
            continue
        y = np.linalg.solve(m, np.ones(2))
        if np.all(a @ y <= 1.0 + 1e-9):
            verts.append(y)
    if not verts:
        raise ValueError("the thrusters' along-track and cross-track components span no polygon: no burn is "
                         "feasible (check_controllable should have refused the layout)")
    return np.array(verts)


def thruster_burn_cost(units: tuple[Thruster, ...]):
    """``cost(R, T, N)`` [m/s]: the least propellant ΔV of a burn (T, N) with ``units`` (R free; module docstring)."""
    verts = dual_vertices(units)

    def cost(r: float, t: float, n: float) -> float:
        return float(np.max(verts @ np.array([t, n])))

    return cost


def lit_arc_efficiency(phi: float, offset: float, eta: float) -> float:
    """Efficiency of a burn of angular length ``phi`` [rad] that takes the lit angles closest to its node, the shadow
    being the angles within ``eta`` of ``offset`` (the anti-Sun direction minus the node, in (−π, π]): the mean of
    cos θ over {|θ| ≤ w} minus the shadow, w such that the set measures φ. sinc(φ/2) when the shadow is clear."""
    if eta <= 0.0 or abs(offset) >= eta + 0.5 * phi:
        return sinc_half(phi)
    lo, hi = offset - eta, offset + eta

    def measure(w: float) -> float:
        return 2.0 * w - max(0.0, min(w, hi) - max(-w, lo))

    a, b = 0.5 * phi, 0.5 * phi + 2.0 * eta
    for _ in range(60):  # measure(w) is continuous and increasing
        m = 0.5 * (a + b)
        a, b = (m, b) if measure(m) < phi else (a, m)
    w = 0.5 * (a + b)
    integral = 2.0 * math.sin(w)
    cut_lo, cut_hi = max(-w, lo), min(w, hi)
    if cut_hi > cut_lo:
        integral -= math.sin(cut_hi) - math.sin(cut_lo)
    return integral / phi


def shadow_half_width(sun_declination: float, r_m: float, sun_distance_m: float) -> float:
    """Half-width η [rad] of the umbra on a circular equatorial orbit of radius ``r_m`` (module docstring); 0 out of
    the eclipse season."""
    r_u = R_EARTH_EGM96 - r_m * (R_SUN - R_EARTH_EGM96) / sun_distance_m
    c = math.sqrt(max(0.0, 1.0 - (r_u / r_m) ** 2)) / math.cos(sun_declination)
    return math.acos(c) if c < 1.0 else 0.0


def eclipse_arc_efficiency(config, days: float, r_m: float):
    """``arc_efficiency(day, burn, φ, node_ra)`` for :func:`physical_limit`: each day's shadow from the Sun at its
    middle (ERFA epv00, EME2000 axes; the orbit plane taken as the equator)."""
    n_days = int(math.ceil(days - 1e-9))
    t_mid = (np.arange(n_days) + 0.5) * SECONDS_PER_DAY
    u, dist = sun_unit_eme2000(Epoch.from_utc_iso(str(config.epoch)), t_mid)
    anti_ra = np.arctan2(-u[:, 1], -u[:, 0])
    dec = np.arcsin(np.clip(u[:, 2], -1.0, 1.0))
    eta = np.array([shadow_half_width(float(dec[i]), r_m, float(dist[i])) for i in range(n_days)])

    def efficiency(day: int, burn: int, phi: float, node_ra: float) -> float:
        node = node_ra + math.pi * burn
        offset = (anti_ra[day] - node + math.pi) % (2.0 * math.pi) - math.pi
        return lit_arc_efficiency(phi, offset, float(eta[day]))

    efficiency.eta = eta  # the shadow half-widths, for reports and tests
    return efficiency


def ops_physical_limit(config, days: float | None = None, error_target_deg: float = 0.05, step_s: float = 1800.0,
                       drift=None) -> PhysicalLimit:
    """The physical limit of ``config`` (a scenario with ``thrusters``) flown with its thrusters (the arcs fire the
    two thrusters of the cheapest pair at full thrust together: arc thrust 2·F of the weaker), with
    ``eclipse_no_fire`` with the node burns moved out of the Earth's shadow, and with ``firing`` with no burn shorter
    than its minimum on-time (module docstring)."""
    if config.thrusters is None:
        raise ValueError("ops_physical_limit needs a scenario with thrusters; physical_limit is GeoSK-v0's")
    units = config.thrusters.resolve(config.spacecraft_model.thrust_n)
    arc_thrust = 2.0 * min(u.thrust_n for u in units)
    span = float(config.episode_days if days is None else days)
    eff = None
    if getattr(config, "eclipse_no_fire", None) is not None:
        r_m = drift.r_m if drift is not None else float(config.station_radius_m)
        eff = eclipse_arc_efficiency(config, span, r_m)
    firing = getattr(config, "firing", None)
    return physical_limit(config, span, error_target_deg, step_s, drift, burn_cost=thruster_burn_cost(units),
                          arc_thrust_n=arc_thrust, arc_efficiency=eff,
                          min_arc_s=0.0 if firing is None else float(firing.min_on_s))


def track_yardstick(config, days: float, error_target_deg: float | None = None) -> dict:
    """The ``ideal_dv`` record of an evaluation (:func:`geosk_env.dynamics.ideal_dv.scenario_yardstick`): on a
    scenario with ``thrusters`` its physical limit is :func:`ops_physical_limit` (marked ``track: ops``), else
    GeoSK-v0's."""
    if getattr(config, "thrusters", None) is None:
        return scenario_yardstick(config, days, error_target_deg)
    return scenario_yardstick(config, days, error_target_deg, limit=ops_physical_limit, track="ops")
