"""End-to-end checks of the compiled integrator (geosk_env/dynamics/kernel.py) against closed forms, fast enough to
run with NUMBA_DISABLE_JIT=1 (pure Python, a few seconds): the mutation-testing command of docs/reliability.md
("Mutation testing") for kernel.py. Kepler's equation for free flight, the rocket equation for thrust arcs, the dry
mass cut-off, the arc edges and the dense output, and the failure statuses."""
from __future__ import annotations

import math

import numpy as np
import pytest

from geosk_env.dynamics import kernel as K
from geosk_env.dynamics.constants import G0_STANDARD, GM_EARTH_EGM96
from geosk_env.dynamics.propagator import (FORCE_MODEL_PRESETS, IntegratorSettings, Propagator, Spacecraft,
                                           ThrustArc)

EPOCH = "2024-03-21T00:00:00"
TIGHT = IntegratorSettings(rtol=1e-12, atol_position_m=1e-5, atol_velocity_mps=1e-9, atol_mass_kg=1e-9)
SC = Spacecraft(mass_kg=2000.0, area_m2=20.0, cr=1.2, thrust_n=0.5, isp_s=1500.0, propellant_kg=100.0)


def _prop(span=86400.0, sc=SC, integ=TIGHT, fm="two-body"):
    return Propagator(EPOCH, (0.0, span), FORCE_MODEL_PRESETS[fm], sc, integ)


def kepler_state(a, e, inc, m0, t, mu=GM_EARTH_EGM96):
    """Position and velocity at t of the orbit (a, e, i, ω = Ω = 0) with mean anomaly m0 at t = 0 (Newton on
    Kepler's equation; perifocal frame rotated by i about x)."""
    n = math.sqrt(mu / a ** 3)
    m = m0 + n * t
    ea = m
    for _ in range(50):
        ea -= (ea - e * math.sin(ea) - m) / (1.0 - e * math.cos(ea))
    c, s = math.cos(ea), math.sin(ea)
    r_pf = np.array([a * (c - e), a * math.sqrt(1 - e * e) * s, 0.0])
    v_pf = math.sqrt(mu * a) / (a * (1 - e * c)) * np.array([-s, math.sqrt(1 - e * e) * c, 0.0])
    rot = np.array([[1.0, 0.0, 0.0], [0.0, math.cos(inc), -math.sin(inc)], [0.0, math.sin(inc), math.cos(inc)]])
    return rot @ r_pf, rot @ v_pf


@pytest.mark.parametrize("a, e", [(42164.0e3, 0.0), (26000.0e3, 0.4)])
def test_free_flight_follows_kepler_with_dense_output(a, e):
    """Two-body: the integrated state at output times between and at the integrator's own steps equals Kepler's
    (to 1 mm, 1e-6 m/s over 6 h); the mass stays constant; the step statistics are counted."""
    r0, v0 = kepler_state(a, e, 0.3, 0.5, 0.0)
    t_out = np.array([0.0, 1.0, 777.0, 3600.0, 10000.0, 21600.0])
    p = _prop()
    tr = p.propagate(r0, v0, 1500.0, t_out)
    for k, t in enumerate(t_out):
        r, v = kepler_state(a, e, 0.3, 0.5, t)
        assert np.linalg.norm(tr.r_eme2000_m[k] - r) < 1e-3, (t, np.linalg.norm(tr.r_eme2000_m[k] - r))
        assert np.linalg.norm(tr.v_eme2000_mps[k] - v) < 1e-6, t
    assert np.all(tr.mass_kg == 1500.0)
    assert tr.accepted_steps > 5 and tr.rhs_calls >= 12 * tr.accepted_steps and tr.rejected_steps >= 0
    # starting later than 0 and a single output at the end
    out, stats = p.propagate_batch(np.concatenate([r0, v0, [1500.0]])[None], np.array([1000.0]), np.array([5000.0]))
    r, v = kepler_state(a, e, 0.3, 0.5, 4000.0)
    assert out.shape == (1, 1, 7) and np.linalg.norm(out[0, 0, :3] - r) < 1e-3
    assert stats[0, K.ST_ACCEPTED] > 0 and 0.0 < stats[0, K.ST_H_LAST] <= 4000.0


def test_batch_rows_are_independent():
    ra, va = kepler_state(42164.0e3, 0.0, 0.0, 0.0, 0.0)
    rb, vb = kepler_state(30000.0e3, 0.2, 1.0, 2.0, 0.0)
    y0 = np.array([np.r_[ra, va, 1000.0], np.r_[rb, vb, 1200.0]])
    out, _ = _prop().propagate_batch(y0, np.array([0.0, 0.0]), np.array([7200.0, 3600.0]))
    for row, (a, e, i, m) in enumerate([(42164.0e3, 0.0, 0.0, 0.0), (30000.0e3, 0.2, 1.0, 2.0)]):
        r, _ = kepler_state(a, e, i, m, [7200.0, 3600.0][row])
        assert np.linalg.norm(out[row, 0, :3] - r) < 1e-3
    assert out[:, 0, 6].tolist() == [1000.0, 1200.0]


@pytest.mark.parametrize("frame", ["EME2000", "RSW"])
def test_short_arc_gives_the_rocket_equation_delta_v(frame):
    """A 60-s arc mid-flight: the mass falls by ṁτ exactly (ṁ = F/(Isp g0)); the velocity change against free flight
    is Isp g0 ln(m0/m1) along the arc direction (inertial, or radial at the arc in RSW) to the gravity-gradient
    term over the arc (~(ωτ)² ≪ 1e-4); before the arc the trajectory is the free one."""
    a = 42164.0e3
    r0, v0 = kepler_state(a, 0.0, 0.0, 0.0, 0.0)
    p = _prop()
    t_out = np.array([0.0, 500.0, 1000.0, 1060.0])
    d = (0.6, 0.0, 0.8)
    arc = ThrustArc(1000.0, 1060.0, SC.thrust_n, frame, d)
    burn = p.propagate(r0, v0, 1980.0, t_out, [arc])
    free = p.propagate(r0, v0, 1980.0, t_out)
    # (the step sequence differs: the integrator stops at the arc start; rounding only)
    assert np.allclose(burn.r_eme2000_m[:3], free.r_eme2000_m[:3], rtol=0, atol=1e-6)
    assert np.all(burn.mass_kg[:3] == 1980.0)
    mdot = SC.thrust_n / (SC.isp_s * G0_STANDARD)
    m1 = 1980.0 - mdot * 60.0
    assert burn.mass_kg[3] == pytest.approx(m1, rel=1e-12)
    dv = burn.v_eme2000_mps[3] - free.v_eme2000_mps[3]
    mag = SC.isp_s * G0_STANDARD * math.log(1980.0 / m1)
    if frame == "EME2000":
        want = mag * np.array(d)
    else:  # RSW at the arc: radial, along-track, cross-track of the (circular, equatorial) state
        r, v = kepler_state(a, 0.0, 0.0, 0.0, 1030.0)
        rh = r / np.linalg.norm(r)
        wh = np.cross(r, v) / np.linalg.norm(np.cross(r, v))
        want = mag * (d[0] * rh + d[2] * wh)
    assert np.linalg.norm(dv - want) < 1e-4 * mag, (dv, want)


def test_thrust_stops_at_the_dry_mass():
    """A 2-h arc on 0.2 kg of propellant: the mass ends at the dry mass exactly, and the ΔV is the rocket equation's
    for the propellant only (against free flight)."""
    sc = Spacecraft(mass_kg=1000.2, area_m2=20.0, cr=1.2, thrust_n=0.5, isp_s=1500.0, propellant_kg=0.2)
    p = _prop(sc=sc)
    r0, v0 = kepler_state(42164.0e3, 0.0, 0.0, 0.0, 0.0)
    t_out = np.array([0.0, 7200.0])
    burn = p.propagate(r0, v0, sc.mass_kg, t_out, [ThrustArc(0.0, 7200.0, sc.thrust_n, "EME2000", (0.0, 0.0, 1.0))])
    free = p.propagate(r0, v0, sc.mass_kg, t_out)
    assert burn.mass_kg[-1] == pytest.approx(1000.0, abs=1e-9)
    mdot = sc.thrust_n / (sc.isp_s * G0_STANDARD)
    t_burn = 0.2 / mdot  # ~5900 s
    assert t_burn < 7200.0
    # cross-track burn on an equatorial circular orbit: the out-of-plane motion is harmonic at the orbit rate n,
    # so after the cut-off |v_z + i n z| = |∫₀^{t_b} F/m(t) e^{in(t_end − t)} dt|, m(t) = m0 − ṁt
    n = math.sqrt(GM_EARTH_EGM96 / 42164.0e3 ** 3)
    dz, dvz = burn.r_eme2000_m[-1, 2] - free.r_eme2000_m[-1, 2], burn.v_eme2000_mps[-1, 2] - free.v_eme2000_mps[-1, 2]
    ts = np.linspace(0.0, t_burn, 20001)
    acc = sc.thrust_n / (sc.mass_kg - mdot * ts) * np.exp(1j * n * ts)
    want = abs(np.sum((acc[1:] + acc[:-1]) * 0.5 * np.diff(ts)))
    assert math.hypot(dvz, n * dz) == pytest.approx(want, rel=1e-4)
    # burning to the end instead (no dry-mass limit) would give F/m·7200 s: far more
    assert want < 0.9 * sc.thrust_n / 1000.0 * 7200.0


def test_failures_return_their_status():
    p = _prop(integ=IntegratorSettings(max_steps=3))
    r0, v0 = kepler_state(42164.0e3, 0.0, 0.0, 0.0, 0.0)
    with pytest.raises(RuntimeError, match="step limit"):
        p.propagate(r0, v0, 1000.0, np.array([0.0, 86400.0]))
    # a radial plunge: the orbit falls through the Earth's centre, the step collapses or the state blows up
    p = _prop()
    with pytest.raises(RuntimeError):
        p.propagate(np.array([7.0e6, 0.0, 0.0]), np.zeros(3), 1000.0, np.array([0.0, 3000.0]))
    assert K.status_message(K.ERR_STEP_UNDERFLOW).startswith("the integration step size collapsed")


def test_steps_through_an_eclipse_land_on_the_shadow_contacts():
    """Two-body + SRP with the conical shadow, through a 70-min equinox eclipse of a GEO satellite: the integrator
    shortens its steps to land on the penumbra/umbra contacts (where the lighting ratio has (t − t_c)^{3/2} ends).
    Its end state equals a brute-force run with steps of at most 10 s to < 1 mm, and the SRP acceleration is zero in
    the umbra and F_SRP = P·C_r·A/m in sunlight along the way."""
    from geosk_env.dynamics.propagator import ForceModel

    fm = ForceModel(degree=0, order=0, bodies=(), srp=True, shadow="conical")
    sc = Spacecraft(mass_kg=2000.0, area_m2=60.0, cr=1.3, thrust_n=0.1, isp_s=1500.0, propellant_kg=100.0)
    # the Sun at the March equinox is near the vernal equinox direction (+x): start 12° before the anti-Sun point
    # of the equatorial GEO orbit (low-precision solar longitude ~1°, enough to place the eclipse in the window)
    a = 42164.0e3
    lon0 = math.radians(180.0 + 1.0 - 12.0)
    v = math.sqrt(GM_EARTH_EGM96 / a)
    r0 = a * np.array([math.cos(lon0), math.sin(lon0), 0.0])
    v0 = v * np.array([-math.sin(lon0), math.cos(lon0), 0.0])
    t_out = np.linspace(0.0, 5400.0, 91)
    fast = Propagator("2024-03-21T12:00:00Z", (0.0, 6000.0), fm, sc, TIGHT).propagate(r0, v0, 2000.0, t_out)
    fine_int = IntegratorSettings(rtol=1e-12, atol_position_m=1e-5, atol_velocity_mps=1e-9, atol_mass_kg=1e-9,
                                  max_step_s=10.0)
    fine_p = Propagator("2024-03-21T12:00:00Z", (0.0, 6000.0), fm, sc, fine_int)
    fine = fine_p.propagate(r0, v0, 2000.0, t_out)
    assert np.linalg.norm(fast.r_eme2000_m[-1] - fine.r_eme2000_m[-1]) < 1e-3
    assert fast.accepted_steps < fine.accepted_steps / 5  # the contacts cost a few steps, not a fine grid
    # the eclipse is inside the window: SRP vanishes in the umbra and has its full size outside
    srp = np.array([np.linalg.norm(fine_p.acceleration(t, r, vv, 2000.0)
                                   + GM_EARTH_EGM96 * r / np.linalg.norm(r) ** 3)
                    for t, r, vv in zip(t_out, fine.r_eme2000_m, fine.v_eme2000_mps)])
    full = 4.56e-6 * sc.cr * sc.area_m2 / sc.mass_kg
    assert srp[0] == pytest.approx(full, rel=0.03) and srp[-1] == pytest.approx(full, rel=0.03)
    assert np.sum(srp < 1e-6 * full) >= 30  # ≥ 30 min of umbra at one-minute samples (rounding of the sum only)


def test_j2_acceleration_of_the_equations_of_motion():
    """The zonal degree-2 term inside the equations of motion (ITRF → EME2000 rotation of the geopotential
    acceleration) against the closed form a = −(3/2)J₂μR²/r⁴ [(1 − 5s²) r̂ + 2s ẑ], s = r̂·ẑ, with the pole ẑ
    from the erfa path (a point at latitude 90° of StationPoint), J₂ = −√5 C̄₂₀ (EGM96)."""
    from geosk_env.dynamics.constants import R_EARTH_EGM96
    from geosk_env.dynamics.propagator import ForceModel
    from geosk_env.dynamics.station import StationPoint

    fm = ForceModel(degree=2, order=0, bodies=(), srp=False)
    p = Propagator(EPOCH, (0.0, 86400.0), fm, SC, TIGHT)
    j2 = math.sqrt(5.0) * 0.484165371736e-3
    for t, r in ((0.0, np.array([7.0e6, 1.0e6, 3.0e6])), (40000.0, np.array([-2.0e7, 3.0e7, -1.5e7]))):
        zh = StationPoint(0.0, 90.0, 4.2e7).state_eme2000(p.epoch, t)[0]
        zh = zh / np.linalg.norm(zh)
        rn = np.linalg.norm(r)
        rh, s = r / rn, (r / rn) @ zh
        want = -GM_EARTH_EGM96 * r / rn ** 3 - 1.5 * j2 * GM_EARTH_EGM96 * R_EARTH_EGM96 ** 2 / rn ** 4 * (
            (1.0 - 5.0 * s * s) * rh + 2.0 * s * zh)
        got = p.acceleration(t, r, np.zeros(3), 1000.0)
        j2_size = 1.5 * j2 * GM_EARTH_EGM96 * R_EARTH_EGM96 ** 2 / rn ** 4
        assert np.linalg.norm(got - want) < 1e-6 * j2_size, (t, got - want)


def test_held_planets_are_the_planets_at_the_hold_time():
    """``hold_planets``: the planets' positions are evaluated once per step (at its middle) instead of at every
    stage. At the hold instant itself (what ``Propagator.acceleration`` evaluates) the held and the per-stage model
    give the same acceleration; the planets' tidal terms are there (the model without them differs)."""
    from geosk_env.dynamics.propagator import ForceModel

    bodies = ("venus", "mars", "jupiter", "saturn")
    r, v = np.array([4.2e7, 3.0e6, 1.0e6]), np.array([-200.0, 3070.0, 10.0])
    acc = {}
    for key, fm in (("held", ForceModel(degree=0, order=0, bodies=bodies, srp=False, hold_planets=True)),
                    ("stages", ForceModel(degree=0, order=0, bodies=bodies, srp=False, hold_planets=False)),
                    ("none", ForceModel(degree=0, order=0, bodies=(), srp=False))):
        acc[key] = Propagator(EPOCH, (0.0, 86400.0), fm, SC, TIGHT).acceleration(3600.0, r, v, 1000.0)
    planets = acc["stages"] - acc["none"]
    assert np.linalg.norm(planets) > 1e-14  # Venus and Jupiter: ~1e-13 m/s² at GEO
    assert np.linalg.norm(acc["held"] - acc["stages"]) <= 1e-9 * np.linalg.norm(planets)


@pytest.mark.parametrize("lead_s", [300.0, 1100.0])
def test_shadow_contact_prediction_against_the_kepler_path(lead_s):
    """The integrator's contact predictor (Taylor path over the step, bisection on the conical shadow functions):
    for a circular GEO orbit entering the shadow of a fixed Sun, the predicted penumbra entry within a 1500-s step
    equals the root of the same shadow function along the exact Kepler circle (brentq) to 0.3 s (the docstring's
    τ⁴ bound), in the first and in the second half of the step."""
    from scipy.optimize import brentq

    from geosk_env.dynamics.forces import shadow_boundaries_nb

    a, r_occ, r_sunr = 42164.0e3, 6378137.0, 6.957e8
    sun = np.array([1.496e11, 0.0, 0.0])
    n = math.sqrt(GM_EARTH_EGM96 / a ** 3)
    # the penumbra entry angle on the circle (anti-Sun point at 180°), then start lead_s before it
    g = lambda ang: shadow_boundaries_nb(a * np.array([math.cos(ang), math.sin(ang), 0.0]), sun, r_occ,  # noqa
                                         r_sunr)[0]
    ang_c = brentq(g, math.radians(150.0), math.radians(180.0), xtol=1e-13)
    ang0 = ang_c - n * lead_s
    y = np.array([a * math.cos(ang0), a * math.sin(ang0), 0.0, -a * n * math.sin(ang0), a * n * math.cos(ang0), 0.0,
                  1000.0])
    f = np.zeros(7)
    f[0:3] = y[3:6]
    f[3:6] = -GM_EARTH_EGM96 * y[0:3] / a ** 3
    tau, in_pen = K.shadow_contact_nb(y, f, sun, sun, 1500.0, GM_EARTH_EGM96, r_occ, r_sunr, np.zeros((2, 3)))
    assert not in_pen and tau == pytest.approx(lead_s, abs=0.3), (tau, lead_s)
    # a step that ends before the contact predicts none
    tau, _ = K.shadow_contact_nb(y, f, sun, sun, 0.5 * lead_s, GM_EARTH_EGM96, r_occ, r_sunr, np.zeros((2, 3)))
    assert tau < 0.0
