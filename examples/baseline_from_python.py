"""A built-in baseline flown from Python: the same policy object the benchmark flies, in your own loop.

    python examples/baseline_from_python.py                      # the target point method behind the filter, 5 days
    python examples/baseline_from_python.py --policy mpc --days 2
"""
from __future__ import annotations

import argparse

from agents.benchmark.registry import make_policy
from geosk_env.config import GeoSKConfig
from geosk_env.env import GeoSKEnv


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--policy", default="tpm-case2b+nav", help="a built-in name: mpc, lqr, tpm-case1, ... (+nav)")
    p.add_argument("--days", type=float, default=5.0)
    p.add_argument("--seed", type=int, default=0)
    a = p.parse_args()

    scenario = GeoSKConfig(episode_days=a.days)          # the default station, spacecraft and window
    policy, env_config = make_policy(a.policy, scenario)  # env_config: the scenario + the policy's action mode
    env = GeoSKEnv(config=env_config)
    obs, info = env.reset(seed=a.seed)
    policy.reset()
    state, done, max_err = None, False, 0.0
    while not done:
        action, state = policy.predict(obs, state)        # the one interface every policy shares
        obs, reward, terminated, truncated, info = env.step(action)
        max_err = max(max_err, abs(info["lon_err_deg"]), abs(info["lat_err_deg"]))
        done = terminated or truncated
    env.close()
    print(f"{a.policy}: {info['dv_total_mps']:.3f} m/s in {a.days:g} days, largest window error {max_err:.4f} deg"
          f"{' (left the window)' if terminated else ''}")


if __name__ == "__main__":
    main()
