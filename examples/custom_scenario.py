"""A scenario of your own — another station, spacecraft and window — flown by the baselines, with its report.

    python examples/custom_scenario.py                 # 10 days at 60°E with Eutelsat 115 West B, window ±0.05°
    python examples/custom_scenario.py --days 2
"""
from __future__ import annotations

import argparse
from pathlib import Path

import gymnasium as gym
import yaml

import geosk_env  # noqa: F401  (registers GeoSK-v0)
from agents.benchmark import evaluate

SCENARIO = {  # any GeoSK-v0 key (docs/environment.md, "Arguments"); unknown keys are refused, naming them
    "station_lon_deg": 60.0,
    "epoch": "2030-09-23T00:00:00Z",
    "episode_days": 365.0,
    "spacecraft": "eutelsat-115wb",
    "window": {"lon_halfwidth_deg": 0.05, "lat_halfwidth_deg": 0.05},
}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--days", type=float, default=10.0)
    p.add_argument("--out", default="reports/example-scenario")
    a = p.parse_args()

    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    path = out.parent / f"{out.name}-scenario.yaml"
    path.write_text(yaml.safe_dump(SCENARIO, sort_keys=False))

    env = gym.make("GeoSK-v0", scenario=str(path))  # the env loads the same file
    print("station", env.unwrapped.config.station_lon_deg, "deg E, window ±",
          env.unwrapped.config.window.lon_halfwidth_deg, "deg")
    env.close()

    result = evaluate(["mpc", "tpm-case2b+nav", "lqr+nav"], scenarios=[str(path)], days=a.days, seeds=[0], out=out)
    print(result.label)
    for row in result.leaderboard:
        print(f"{row.rank or '-'} {row.policy}: dv/ideal {row.dv_over_ideal.mean:.2f}, largest window error "
              f"{row.max_window_err_deg.max:.4f} deg, violations {row.violations} {row.status}")
    print(f"report: {out}/report.html")


if __name__ == "__main__":
    main()
