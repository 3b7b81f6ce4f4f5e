#!/usr/bin/env python
"""Why every policy has to thrust along-track in the first hours: the GeoSK-v0 start state drifts.

    python scripts/analysis/start_drift.py                      # default scenario (143°E, Next-ETS)
    python scripts/analysis/start_drift.py --scenario val-115w-2026-eutelsat --hours 48

Each episode starts at the station point, at rest in ITRF (plus the injection error). The station radius
(42 165.75 km by default) is not the synchronous radius of the force model: with the central term and J₂ the
synchronous orbit lies x_eq = −f/(3n²) below it (f: the modelled radial acceleration of a body resting at the
station point, :class:`agents.policies.relmotion.StationAccel`; 1.06 km for the default). On the Clohessy–Wiltshire
model of the relative motion about the synchronous orbit (Vallado, *Fundamentals of Astrodynamics*, §6.8) a
body starting at x = 0 with no rotating-frame velocity has the mean semi-major-axis offset δa = 4(x − x_eq) + 2ẏ/n
= −4·x_eq, so it drifts west at λ̇ = −(3/2)·n·δa/a, librates daily by ±2e with a·e = 3·|x_eq|, and comes back to
the synchronous orbit only with an along-track ΔV of |2n·x_eq| (retrograde). tests/test_start_drift.py checks
the drift and the libration against the propagator (two-body and J₂ models). The script prints these figures and, side by side, the longitude error of a coasting
(zero-thrust) run of the full model without the injection error, every ``--every`` hours.
"""
from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from agents.benchmark.episodes import evaluation_config  # noqa: E402
from agents.benchmark.suites import load_scenario  # noqa: E402
from agents.policies.relmotion import OMEGA_STATION, StationAccel  # noqa: E402
from geosk_env.env import GeoSKEnv  # noqa: E402


def cw_start_prediction(config) -> dict[str, float]:
    """The CW figures of the start state of ``config`` (module docstring): x_eq [m], δa [m], drift [°/day],
    libration amplitude 2e [°], the along-track ΔV that stops the drift [m/s]."""
    accel = StationAccel.build(config.force_model_resolved, config.station_radius_m,
                               spacecraft=config.spacecraft_model)
    n, a = OMEGA_STATION, config.station_radius_m
    x_eq = -accel.radial / (3.0 * n * n)
    da = -4.0 * x_eq
    return {"radial_accel_mps2": accel.radial, "x_eq_m": x_eq, "delta_a_m": da,
            "drift_deg_per_day": math.degrees(-1.5 * n * da / a) * 86400.0,
            "libration_deg": math.degrees(2.0 * 3.0 * abs(x_eq) / a), "dv_stop_mps": abs(2.0 * n * x_eq)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--scenario", default="default", help="a suite scenario name, or 'default' (GeoSK-v0)")
    ap.add_argument("--hours", type=float, default=48.0, help="length of the coasting run [h]")
    ap.add_argument("--every", type=float, default=4.0, help="print interval [h]")
    args = ap.parse_args(argv)
    if args.hours <= 0 or args.every <= 0:
        ap.error(f"--hours and --every must be > 0, got {args.hours} and {args.every}")

    try:
        base = None if args.scenario == "default" else load_scenario(args.scenario).config
    except ValueError as exc:  # names the bad scenario and lists the valid ones
        ap.error(str(exc))
    env = GeoSKEnv(evaluation_config(base, args.hours / 24.0 + 0.1, injection="none"))
    c = env.config
    p = cw_start_prediction(c)
    print(f"scenario {args.scenario}: station {c.station_lon_deg:g}°, radius {c.station_radius_m:.1f} m, "
          f"spacecraft {c.spacecraft}")
    print(f"  modelled radial acceleration at rest at the station point: {p['radial_accel_mps2']:.3e} m/s²")
    print(f"  synchronous orbit x_eq = {p['x_eq_m']:.1f} m; start δa = {p['delta_a_m']:.1f} m; CW drift "
          f"{p['drift_deg_per_day']:.4f} °/day, daily libration ±{p['libration_deg']:.4f}°")
    print(f"  along-track ΔV that stops the drift: {p['dv_stop_mps']:.3f} m/s "
          f"({p['dv_stop_mps'] / (c.spacecraft_model.thrust_n / c.spacecraft_model.mass_kg) / 3600.0:.1f} h "
          "of full thrust)")
    env.reset(seed=0)
    steps = int(round(args.hours * 3600.0 / c.control_interval_s))
    every = max(1, int(round(args.every * 3600.0 / c.control_interval_s)))
    print("  coasting, full model, no injection error:  hour  lon error (°)  lat error (°)")
    for k in range(1, steps + 1):
        _, _, _, _, info = env.step(np.zeros(3, np.float32))
        if k % every == 0:
            print(f"  {k * c.control_interval_s / 3600.0:43.1f}  {info['lon_err_deg']:+13.4f}  "
                  f"{info['lat_err_deg']:+13.4f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
