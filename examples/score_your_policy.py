"""Your own policy on the benchmark's leaderboard, beside a baseline, without editing the package.

    python examples/score_your_policy.py                  # 5 days of the test suite, seed 0 (not a benchmark result)
    python examples/score_your_policy.py --full           # the benchmark: every test scenario, one year, seeds 0-2
"""
from __future__ import annotations

import argparse
import math

import numpy as np

from agents.benchmark import evaluate
from geosk_env.config import GeoSKConfig
from geosk_env.observe import OBS_FIX_DR


class HoldRadius:
    """A toy policy: thrust along-track against the radial error of the GPS fix, nothing else.

    A class is built once per scenario with that scenario's GeoSKConfig; ``predict`` has SB3's signature."""

    def __init__(self, cfg: GeoSKConfig):
        # the observation scales the fix's position error by the window's half-width at the station radius
        self.pos_scale_m = cfg.station_radius_m * math.radians(cfg.window.lon_halfwidth_deg)
        self.gain = 1.0 / 2000.0  # full throttle at 2 km radial error

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        obs = np.asarray(obs, dtype=np.float64)
        dr_m = obs[..., OBS_FIX_DR.start] * self.pos_scale_m  # radial component of fix − station [m]
        action = np.zeros(obs.shape[:-1] + (3,), dtype=np.float32)
        action[..., 1] = np.clip(-self.gain * dr_m, -1.0, 1.0)  # S: along-track raises or lowers the orbit
        return action, state


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--full", action="store_true", help="the whole protocol (about half an hour on 2 cores)")
    p.add_argument("--days", type=float, default=5.0)
    p.add_argument("--scenario", default=None, help="one scenario name instead of the test suite")
    p.add_argument("--out", default="reports/example-score")
    a = p.parse_args()

    where = {"scenarios": [a.scenario]} if a.scenario else {"suite": "test"}
    kw = {} if a.full else {"days": a.days, "seeds": [0]}
    result = evaluate([HoldRadius, "tpm-case2b+nav"], out=a.out, **where, **kw)
    print(result.label or "a benchmark result")
    for name in ("HoldRadius", "tpm-case2b+nav"):
        runs = result.runs(name)
        print(f"{name}: dv/ideal {np.mean([r.dv_over_ideal for r in runs]):.2f}, largest lon error "
              f"{max(r.max_abs_lon_err_deg for r in runs):.3f} deg, violations {sum(r.violations for r in runs)}")
    print(f"report: {a.out}/report.html")


if __name__ == "__main__":
    main()
