#!/usr/bin/env python
"""Mandı & Salamcı (Mandı & Salamcı) reproduced: the LQR brings Eutelsat 115 West B from 0.4 km to the station point.

    python scripts/analysis/seed002_lqr.py --days 7

Scenario ``configs/eutelsat_115wb.yaml`` (2205 kg, 0.165 N, Isp 3500 s, 115°W, start 0.4 km along-track from the
station point, at rest in the station frame) with the LQR ``configs/lqr_seed002.yaml`` (hold the station point,
observer with bias estimate, luni-solar feed-forward), in three settings: two-body and noise-free (the seed's
linear setting), the full Table-1 force model noise-free, and the full model with the Ikenaga et al. (2017) GPS noise.
Prints the distance to the station point over time, when it first stays within 50 m and 5 m, the thrust
on-time ("burn duration") until then and over the run, ΔV and propellant, beside the seed's 141.6 h, 4.7 m and
7.5e-4 kg. (The seed's numbers do not agree with each other: 141.6 h at 0.165 N on 2205 kg is 38 m/s of ΔV and
1.1 kg of propellant at 3500 s, not 7.5e-4 kg.)
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

ZERO_NOISE = {"radial_m": 0.0, "along_m": 0.0, "cross_m": 0.0, "radial_mps": 0.0, "along_mps": 0.0, "cross_mps": 0.0}
SETTINGS = {
    "two-body, noise-free": {"force_model": "two-body", "gps_noise": ZERO_NOISE},
    "full model, noise-free": {"gps_noise": ZERO_NOISE},
    "full model, GPS noise": {},
}


def first_stay_within(t_s: np.ndarray, dist: np.ndarray, tol_m: float) -> float:
    """First time after which the distance stays below tol (NaN if never)."""
    above = np.nonzero(dist >= tol_m)[0]
    if above.size == 0:
        return float(t_s[0])
    k = above[-1] + 1
    return float(t_s[k]) if k < t_s.size else float("nan")


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--days", type=float, default=7.0)
    p.add_argument("--seed", type=int, default=0)
    a = p.parse_args(argv)
    from agents.benchmark.episodes import evaluation_config, run_episode
    from agents.policies.lqr import LQRPolicy
    from geosk_env.config import GeoSKConfig

    base = GeoSKConfig.from_yaml(ROOT / "configs" / "eutelsat_115wb.yaml")
    print(f"Mandı & Salamcı: Eutelsat 115 West B from 0.4 km, LQR configs/lqr_seed002.yaml, {a.days:g} days, seed {a.seed}")
    print("paper: burn 141.6 h, final distance 4.7 m, propellant 7.5e-4 kg")
    for label, over in SETTINGS.items():
        cfg = evaluation_config(base, a.days, **over)
        pol = LQRPolicy(cfg, ROOT / "configs" / "lqr_seed002.yaml")
        tr = run_episode(pol, cfg, a.seed, name="lqr")
        dist = np.linalg.norm(tr.rsw_dev_m, axis=1)
        on_cum = np.cumsum(tr.thrust_on_time_s)
        t50, t5 = first_stay_within(tr.t_s, dist, 50.0), first_stay_within(tr.t_s, dist, 5.0)
        last_day = tr.t_s >= tr.t_s[-1] - 86400.0

        def burn_h(t):
            return float("nan") if not np.isfinite(t) else on_cum[np.searchsorted(tr.t_s, t)] / 3600.0

        print(f"\n{label}: start {dist[0]:.1f} m; after 1 d {dist[np.searchsorted(tr.t_s, 86400.0)]:.1f} m; "
              f"last day mean {dist[last_day].mean():.2f} m, max {dist[last_day].max():.2f} m; final {dist[-1]:.2f} m")
        print(f"  stays within 50 m after {t50 / 3600:.1f} h (burn so far {burn_h(t50):.1f} h), within 5 m after "
              f"{t5 / 3600:.1f} h (burn {burn_h(t5):.1f} h)")
        print(f"  over {a.days:g} d: burn {on_cum[-1] / 3600:.1f} h, dV {tr.dv_total_mps[-1]:.3f} m/s, propellant "
              f"{tr.mass_kg[0] - tr.mass_kg[-1]:.4f} kg")
    return 0


if __name__ == "__main__":
    sys.exit(main())
