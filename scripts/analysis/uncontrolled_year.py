#!/usr/bin/env python
"""One uncontrolled year from the 143°E station point under several force models (Ikenaga et al. 2017 §2.1, Figs. 1–4).

    .venv/bin/python scripts/analysis/uncontrolled_year.py --days 365 --out docs/figures

Initial state: the station point (0°N, 143°E, 42 165.75 km, at rest in ITRF) at 2024-03-21T12:00:00Z;
Next-ETS spacecraft (4500 kg, 100 m², Cr 1.3). Models, cumulative like the seed's figures:
  (a) EGM96 36×36 only                      ForceModel(bodies=(), srp=False)
  (b) + Sun & Moon                          ForceModel(bodies=("sun", "moon"), srp=False)
  (c) + SRP (conical shadow)                FORCE_MODEL_PRESETS["sun-moon"]
  (d) full seed Table 1 (+ planets, Pluto)  ForceModel()
  (e) EGM96 + SRP only, no third bodies     ForceModel(bodies=(), srp=True) — isolates the SRP e-vector circle
Outputs every ``--step-days`` over the span (the figures), plus every 10 min over the first
``--dense-days`` days (the semi-major-axis daily oscillation, which 6-h samples alias).
Writes uncontrolled_{sma,ecc_vector,inc_vector,inc_vector_zoom,longitude}.png and uncontrolled_summary.txt.
Inclination/inclination vector are w.r.t. the EME2000 equator (the seed's frame); the summary also
gives the inclination w.r.t. the Earth's true equator of date (the ITRF equator).
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from agents.policies.relmotion import J2_EGM96, natural_radius  # noqa: E402
from geosk_env.dynamics.constants import EARTH_ROTATION_RATE, GM_EARTH_EGM96, R_EARTH_EGM96, SRP_P_REF  # noqa: E402
from geosk_env.dynamics.elements import geo_elements  # noqa: E402
from geosk_env.dynamics.frames import itrf_to_eme2000_matrix  # noqa: E402
from geosk_env.dynamics.propagator import FORCE_MODEL_PRESETS, ForceModel, Propagator, Spacecraft  # noqa: E402
from geosk_env.dynamics.station import StationPoint, lon_lat_radius  # noqa: E402

DAY = 86400.0
YEAR_DAYS = 365.25
EPOCH = "2024-03-21T12:00:00Z"

MODELS = {  # key: (label, force model, colour, line style)
    "a": ("(a) EGM96 36×36", ForceModel(bodies=(), srp=False), "tab:blue", "-"),
    "b": ("(b) EGM96 + Sun & Moon", ForceModel(bodies=("sun", "moon"), srp=False), "tab:orange", "-"),
    "c": ("(c) EGM96 + Sun & Moon + SRP", FORCE_MODEL_PRESETS["sun-moon"], "tab:green", "-"),
    "d": ("(d) full Table 1 (+ planets, Pluto)", ForceModel(), "tab:red", "--"),
    "e": ("(e) EGM96 + SRP (no third bodies)", ForceModel(bodies=(), srp=True), "tab:purple", "-"),
}


def parse_args(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--days", type=float, default=365.0, help="propagation span [days] (default 365)")
    p.add_argument("--out", type=Path, default=ROOT / "docs" / "figures", help="output directory")
    p.add_argument("--step-days", type=float, default=0.25, help="output step of the yearly series [days]")
    p.add_argument("--dense-days", type=float, default=5.0, help="days sampled every 10 min (a oscillation)")
    p.add_argument("--models", default="abcde", help="subset of model keys a–e (default: all)")
    p.add_argument("--epoch", default=EPOCH, help="UTC epoch (ISO)")
    p.add_argument("--dpi", type=int, default=100)
    args = p.parse_args(argv)
    if not (args.days > 0 and 0 < args.step_days <= args.days and args.dense_days >= 0):
        p.error("need days > 0, 0 < step-days <= days, dense-days >= 0")
    bad = set(args.models) - set(MODELS)
    if bad or not args.models:
        p.error(f"unknown model key(s) {sorted(bad)}; valid: {''.join(MODELS)}")
    return args


def daily_mean(t_s, x, step_s):
    """Centred one-day trapezoid mean (removes the daily and half-daily osculating terms); (t, mean)."""
    n = int(round(DAY / step_s))
    if n < 2 or abs(n * step_s - DAY) > 1e-6 * DAY or len(x) <= n:
        return t_s, x
    w = np.ones(n + 1)
    w[0] = w[-1] = 0.5
    w /= w.sum()
    return t_s[n // 2: len(t_s) - n + n // 2], np.convolve(x, w, mode="valid")


def circle_fit(x, y):
    """Algebraic (Kåsa) least-squares circle: centre (xc, yc), radius."""
    a = np.column_stack([x, y, np.ones_like(x)])
    sol, *_ = np.linalg.lstsq(a, x * x + y * y, rcond=None)
    xc, yc = sol[0] / 2, sol[1] / 2
    return xc, yc, float(np.sqrt(sol[2] + xc * xc + yc * yc))


def daily_half_range(t_s, a_m):
    """Median over whole days of (max − min)/2 of a, after removing a linear trend (m)."""
    if t_s[-1] - t_s[0] < DAY:
        return float("nan")
    res = a_m - np.polyval(np.polyfit(t_s, a_m, 1), t_s)
    k = np.floor((t_s - t_s[0]) / DAY).astype(int)
    full = [j for j in np.unique(k) if t_s[0] + (j + 1) * DAY <= t_s[-1] + 1.0]
    return float(np.median([np.ptp(res[k == j]) / 2 for j in full]))


def run_model(key, epoch, span_s, t_year, t_dense, r0, v0, sc):
    label, fm, *_ = MODELS[key]
    t0 = time.perf_counter()
    prop = Propagator(epoch, (0.0, span_s), fm, sc)
    t1 = time.perf_counter()
    t_all = np.union1d(t_year, t_dense)
    traj = prop.propagate(r0, v0, sc.mass_kg, t_all)
    t2 = time.perf_counter()
    g = geo_elements(traj.r_eme2000_m, traj.v_eme2000_mps)
    year = np.isin(t_all, t_year)
    dense = np.isin(t_all, t_dense)
    lon, _, _ = lon_lat_radius(prop.epoch, t_all[year], traj.r_eme2000_m[year])
    # Inclination w.r.t. the true equator of date: orbit pole rotated into ITRF (polar motion < 1e-6 rad).
    h = np.cross(traj.r_eme2000_m[year], traj.v_eme2000_mps[year])
    w = h / np.linalg.norm(h, axis=1, keepdims=True)
    w_itrf = np.einsum("nji,nj->ni", itrf_to_eme2000_matrix(prop.epoch, t_all[year]), w)
    inc_tod = np.degrees(np.arccos(np.clip(w_itrf[:, 2], -1, 1)))
    return dict(key=key, label=label, t=t_all[year], a=g.a[year], ex=g.ex[year], ey=g.ey[year],
                ix=np.degrees(g.ix[year]), iy=np.degrees(g.iy[year]), lon=np.unwrap(lon, period=360.0),
                inc_tod=inc_tod, t_dense=t_all[dense], a_dense=g.a[dense], build_s=t1 - t0, prop_s=t2 - t1,
                steps=traj.accepted_steps, rhs=traj.rhs_calls)


def value_at(t, x, day):
    return float(np.interp(day * DAY, t, x)) if day * DAY <= t[-1] + 1e-6 else float("nan")


def srp_circle_radius(sc: Spacecraft) -> float:
    """First-order SRP e-vector circle radius 3 P Cr A/m / (2 V ω_sun) (equatorial Sun, no shadow)."""
    v_geo = (GM_EARTH_EGM96 * EARTH_ROTATION_RATE) ** (1.0 / 3.0)
    w_sun = 2.0 * np.pi / (365.2422 * DAY)
    return 1.5 * SRP_P_REF * sc.cr * sc.area_m2 / sc.mass_kg / (v_geo * w_sun)


def j2_synchronous_osculating_a() -> float:
    """Osculating (energy) a of the circular equatorial orbit whose angular rate is ω_E under J2 (EGM96 J2)."""
    mu, w = GM_EARTH_EGM96, EARTH_ROTATION_RATE
    r = natural_radius(w, J2_EGM96, R_EARTH_EGM96, mu)  # ω² r = μ/r² (1 + 1.5 J2 (R/r)²)
    return 1.0 / (2.0 / r - (w * r) ** 2 / mu)


def summarize(res, days, step_s):
    t_yr = res["t"] / (YEAR_DAYS * DAY)
    inc = np.hypot(res["ix"], res["iy"])
    sx, sy = np.polyfit(t_yr, res["ix"], 1)[0], np.polyfit(t_yr, res["iy"], 1)[0]
    s = dict(inc0=inc[0], inc1=inc[-1], inc_vec_rate=float(np.hypot(sx, sy)),
             inc_vec_dir=float(np.degrees(np.arctan2(sy, sx))), inc_mag_rate=(inc[-1] - inc[0]) / t_yr[-1],
             tod0=res["inc_tod"][0], tod1=res["inc_tod"][-1],
             tod_rate=(res["inc_tod"][-1] - res["inc_tod"][0]) / t_yr[-1])
    lon0 = res["lon"][0]
    s["dlon"] = {d: value_at(res["t"], res["lon"], d) - lon0 for d in (30, 90, 365) if d <= days + 1e-9}
    s["dlon_end"] = res["lon"][-1] - lon0
    s["lon_min"] = float(res["lon"].min())
    s["a0"], s["a1"] = res["a"][0], res["a"][-1]
    tm, am = daily_mean(res["t"], res["a"], step_s)
    s["am_max"], s["am_max_day"] = float(am.max()), float(tm[np.argmax(am)] / DAY)
    s["a_daily"] = daily_half_range(res["t_dense"], res["a_dense"]) if res["t_dense"].size > 3 else float("nan")
    # e-vector: circle fit on the daily means (the osculating J2 term is a 3.7e-5 circle per sidereal day).
    _, exm = daily_mean(res["t"], res["ex"], step_s)
    tm, eym = daily_mean(res["t"], res["ey"], step_s)
    xc, yc, rad = circle_fit(exm, eym)
    ang = np.unwrap(np.arctan2(eym - yc, exm - xc))
    rate = np.polyfit(tm, ang, 1)[0]  # rad/s
    s["ecc_circle"] = (xc, yc, rad, 2 * np.pi / abs(rate) / DAY, np.sign(rate))
    s["e_max"] = float(np.hypot(res["ex"], res["ey"]).max())
    return s


def make_figures(results, out: Path, dpi: int, epoch: str, step_s: float):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    sub = f"uncontrolled from 143°E, epoch {epoch}"
    paths = []

    def style(k, label=True):
        d = dict(color=MODELS[k][2], ls=MODELS[k][3])
        if label:
            d["label"] = MODELS[k][0]
        return d

    def title(ax, main, note=""):
        ax.set_title(f"{main}\n{sub}" + (f"\n{note}" if note else ""), fontsize=10)

    # Fig. 1: osculating semi-major axis: year (6-h samples + daily mean) and first days at 10 min.
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(8, 7.5))
    for r in results:
        ax1.plot(r["t"] / DAY, r["a"] / 1e3, lw=0.4, alpha=0.35, **style(r["key"], False))
        tm, am = daily_mean(r["t"], r["a"], step_s)
        ax1.plot(tm / DAY, am / 1e3, lw=1.4, **style(r["key"]))
        if r["t_dense"].size:
            ax2.plot(r["t_dense"] / DAY, r["a_dense"] / 1e3, lw=1.0, **style(r["key"]))
    ax1.set(xlabel="time since epoch [day]", ylabel="semi-major axis [km]")
    title(ax1, "Osculating semi-major axis", "thin: osculating, 6-h samples (aliased); bold: 1-day mean")
    ax2.set(xlabel="time since epoch [day]", ylabel="semi-major axis [km]")
    ax2.set_title("first days, osculating, 10-min samples (luni-solar half-daily, SRP daily terms)", fontsize=10)
    ax1.legend(fontsize=8, loc="lower center")
    for ax in (ax1, ax2):
        ax.ticklabel_format(axis="y", useOffset=False)
        ax.grid(alpha=0.3)
    paths.append(_save(fig, out / "uncontrolled_sma.png", dpi))

    # Fig. 2: eccentricity vector.
    fig, ax = plt.subplots(figsize=(7, 8))
    for r in results:
        _, exm = daily_mean(r["t"], r["ex"], step_s)
        _, eym = daily_mean(r["t"], r["ey"], step_s)
        ax.plot(exm * 1e4, eym * 1e4, lw=1.3, **style(r["key"]))
        ax.plot(exm[-1] * 1e4, eym[-1] * 1e4, "s", color=MODELS[r["key"]][2], ms=5)
    ax.plot(results[0]["ex"][0] * 1e4, results[0]["ey"][0] * 1e4, "ko", ms=5, label="start (osculating)")
    ax.set(xlabel=r"$e_x = e\,\cos(\Omega+\omega)$  [$10^{-4}$]",
           ylabel=r"$e_y = e\,\sin(\Omega+\omega)$  [$10^{-4}$]")
    title(ax, "Eccentricity vector (EME2000), 1-day mean of the osculating vector; squares: end",
          "(osculating: + a 3.7e-5 J2 circle per sidereal day, luni-solar half-daily terms)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.1), ncol=2)
    paths.append(_save(fig, out / "uncontrolled_ecc_vector.png", dpi))

    # Figs. 3 and 4: inclination vector, full and enlarged around the start.
    for zoom in (False, True):
        fig, ax = plt.subplots(figsize=(7, 6.5))
        for r in results:
            ax.plot(r["ix"], r["iy"], lw=1.0, **style(r["key"]))
            ax.plot(r["ix"][-1], r["iy"][-1], "s", color=MODELS[r["key"]][2], ms=5)
        ax.plot(results[0]["ix"][0], results[0]["iy"][0], "ko", ms=5, label="start")
        note = "Soop (1994) convention, squares: end"
        if zoom:
            small = [r for r in results if r["key"] in ("a", "e")] or results
            xs = np.concatenate([r["ix"] for r in small])
            ys = np.concatenate([r["iy"] for r in small])
            pad = max(np.ptp(xs), np.ptp(ys), 4e-3) * 0.6
            cx, cy = 0.5 * (xs.min() + xs.max()), 0.5 * (ys.min() + ys.max())
            ax.set_xlim(cx - pad, cx + pad)
            ax.set_ylim(cy - pad, cy + pad)
            ax.set_aspect("equal", adjustable="box")
            title(ax, "Osculating inclination vector (EME2000 equator), enlarged", note)
        else:
            ax.set_aspect("equal", adjustable="datalim")
            title(ax, "Osculating inclination vector (EME2000 equator)", note)
        ax.set(xlabel=r"$i_x = i\,\sin\Omega$  [deg]", ylabel=r"$i_y = -i\,\cos\Omega$  [deg]")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, loc="upper left" if zoom else "best")
        paths.append(_save(fig, out / ("uncontrolled_inc_vector_zoom.png" if zoom else "uncontrolled_inc_vector.png"),
                           dpi))

    # Longitude.
    fig, ax = plt.subplots(figsize=(8, 5))
    for r in results:
        ax.plot(r["t"] / DAY, r["lon"], lw=1.0, **style(r["key"]))
    ax.axhline(75.0, color="k", lw=0.8, ls=":", label="≈75°E stable point")
    ax.axhline(143.0, color="gray", lw=0.8, ls="--", label="143°E station")
    ax.set(xlabel="time since epoch [day]", ylabel="geocentric east longitude (ITRF) [deg]")
    title(ax, "Geocentric longitude")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="lower left")
    paths.append(_save(fig, out / "uncontrolled_longitude.png", dpi))
    return paths


def _save(fig, path, dpi):
    import matplotlib.pyplot as plt
    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path


def main(argv=None) -> int:
    args = parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    span = args.days * DAY
    step_s = args.step_days * DAY
    t_year = np.arange(0.0, span + 1e-6, step_s)
    if t_year[-1] < span - 1e-6:
        t_year = np.append(t_year, span)
    t_dense = np.arange(0.0, min(args.dense_days, args.days) * DAY + 1e-6, 600.0)
    sc = Spacecraft(mass_kg=4500.0, area_m2=100.0, cr=1.3)
    epoch = Propagator(args.epoch, (0.0, 1.0), FORCE_MODEL_PRESETS["two-body"]).epoch
    r0, v0 = StationPoint().state_eme2000(epoch, 0.0)
    g0 = geo_elements(r0, v0)
    a_j2 = j2_synchronous_osculating_a()

    results = []
    for k in args.models:
        results.append(run_model(k, epoch, span, t_year, t_dense, r0, v0, sc))
        print(f"  ran {MODELS[k][0]}: {results[-1]['prop_s']:.2f} s", file=sys.stderr)

    lines = [f"Uncontrolled GEO from the 143°E station point, epoch {args.epoch}, {args.days:g} days, "
             f"4500 kg / 100 m² / Cr 1.3, output every {args.step_days:g} d",
             f"initial state EME2000: r = {np.round(r0, 1).tolist()} m, v = {np.round(v0, 4).tolist()} m/s",
             f"initial osculating a = {g0.a / 1e3:.3f} km, |e| = {np.hypot(g0.ex, g0.ey):.2e}, "
             f"i = {np.degrees(np.hypot(g0.ix, g0.iy)):.4f}° (EME2000). Note: this ITRF-at-rest state is "
             f"{(g0.a - a_j2) / 1e3:.2f} km in a above the J2-synchronous osculating a ({a_j2 / 1e3:.3f} km), "
             f"i.e. an initial drift of {-1.5 * np.degrees(EARTH_ROTATION_RATE) * DAY * (g0.a - a_j2) / a_j2:+.4f}°/day "
             f"on top of the 143°E longitude acceleration.",
             f"analytic SRP e-vector circle radius 3 P Cr (A/m) / (2 V ω_sun) = {srp_circle_radius(sc):.3e}", ""]
    for r in results:
        s = summarize(r, args.days, step_s)
        xc, yc, rad, per, sense = s["ecc_circle"]
        dl = ", ".join(f"{d} d: {v:+.2f}°" for d, v in s["dlon"].items())
        srp = MODELS[r["key"]][1].srp
        lines += [
            r["label"],
            f"  run time: build {r['build_s']:.2f} s, propagate {r['prop_s']:.2f} s "
            f"({r['steps']} steps, {r['rhs']} force calls)",
            f"  inclination (EME2000 equator): {s['inc0']:.4f}° -> {s['inc1']:.4f}° at end; i-vector rate "
            f"{s['inc_vec_rate']:.4f}°/yr toward {s['inc_vec_dir']:.1f}° in (i_x, i_y) [Soop, i.e. node at "
            f"RA {(s['inc_vec_dir'] + 90) % 360:.1f}°]; d|i|/dt {s['inc_mag_rate']:+.4f}°/yr",
            f"  inclination (true equator of date): {s['tod0']:.4f}° -> {s['tod1']:.4f}°, {s['tod_rate']:+.4f}°/yr",
            f"  longitude drift from {r['lon'][0]:.3f}°E: {dl}; end {s['dlon_end']:+.2f}° "
            f"({'WEST' if s['dlon_end'] < 0 else 'EAST'}), westmost {s['lon_min']:.2f}°E",
            (f"  e-vector: max osculating |e| {s['e_max']:.2e}; circle fit (1-day means) radius {rad:.3e}, centre "
             f"({xc:.2e}, {yc:.2e}), period {per:.0f} d ({'counter-clockwise' if sense > 0 else 'clockwise'})"
             if srp and args.days >= 300 else f"  e-vector: max osculating |e| {s['e_max']:.2e} "
             f"({'no SRP: no yearly circle' if not srp else 'span too short for the yearly circle fit'})"),
            f"  semi-major axis: {s['a0'] / 1e3:.3f} -> {s['a1'] / 1e3:.3f} km; 1-day-mean maximum "
            f"{s['am_max'] / 1e3:.3f} km at day {s['am_max_day']:.0f}; daily oscillation half-range "
            f"{s['a_daily']:.0f} m (first {min(args.dense_days, args.days):g} d, 10-min samples)",
            ""]
    text = "\n".join(lines)
    print(text)
    (args.out / "uncontrolled_summary.txt").write_text(text + "\n")
    for p in make_figures(results, args.out, args.dpi, args.epoch, step_s):
        print(f"wrote {p.relative_to(ROOT) if p.is_relative_to(ROOT) else p} ({p.stat().st_size // 1024} KB)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
