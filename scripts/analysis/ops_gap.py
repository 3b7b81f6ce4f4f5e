"""What each of GeoSK-Ops-v0's constraints costs the MPC: one year of the default scenario (143°E from 2024-03-21,
noise seed 0, ±0.05° targets) with the options added one at a time, against the track's physical limit (prints
figures; docs/operations.md cites them).

    python scripts/analysis/ops_gap.py            # ~6 min on 2 cores

Rows, each the previous plus one option: the thrusters in pulse mode with no rules (the relaxation: any on-time
from 0 to the step); the firing rules (min on 600 s, min off 1800 s, 4 a day: the relaxation's rounding,
agents/policies/mpc.py); ``eclipse_no_fire`` at half power (the shadow ahead as zero bounds); execution errors
(2 %, 0.5°); model uncertainty (thrust ±5 %, SRP ±10 %): the last row is GeoSK-Ops-v0. The gap of the rounding is
the second row over the first.
"""
from __future__ import annotations

import sys
from pathlib import Path

from geosk_env.config import GeoSKConfig
from geosk_env.dynamics.ideal_dv import natural_drift
from geosk_env.ops.limit import ops_physical_limit
from geosk_env.ops.preset import GEOSK_OPS_V0

sys.path.insert(0, str(Path(__file__).resolve().parent))
from ops_year import fly_year

DAYS = 365.25
STEPS = (("thrusters, pulse, no rules (the relaxation)", ("thrusters", "action_mode")),
         ("+ firing rules (rounded)", ("firing",)),
         ("+ eclipse_no_fire", ("eclipse_no_fire",)),
         ("+ execution errors", ("execution_errors",)),
         ("+ model uncertainty = GeoSK-Ops-v0", ("model_uncertainty",)))


def main() -> None:
    base = GeoSKConfig(episode_days=DAYS, terminate_on_exit=False)
    drift = natural_drift(base, DAYS)
    lim = ops_physical_limit(base.with_overrides(thrusters=GEOSK_OPS_V0["thrusters"]), DAYS, 0.05,
                             drift=drift).limit_mps
    print(f"the track's physical limit (anti-nadir-4, cant 45°, slew 10°): {lim:.2f} m/s/yr")
    kw: dict = {}
    prev = None
    for label, keys in STEPS:
        kw.update({k: GEOSK_OPS_V0[k] for k in keys})
        dv, lon, lat, viol, refused, wall = fly_year("mpc", base.with_overrides(**kw))
        step = "" if prev is None else f", {dv / prev:.3f}x the row above"
        print(f"{label:42s} {dv:7.2f} m/s/yr = {dv / lim:.3f}x the limit{step}; max|lon| {lon:.4f}°, max|lat| "
              f"{lat:.4f}°, {viol} violations, {refused} refused firings ({wall:.0f} s)")
        prev = dv


if __name__ == "__main__":
    main()
