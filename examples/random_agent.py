"""A random agent on GeoSK-v0: the Gymnasium loop, the reward terms and what the episode cost.

    python examples/random_agent.py                # a 10-day episode
    python examples/random_agent.py --days 1       # shorter
"""
from __future__ import annotations

import argparse

import gymnasium as gym
import numpy as np

import geosk_env  # noqa: F401  (registers GeoSK-v0)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--days", type=float, default=10.0, help="episode length [days]")
    p.add_argument("--seed", type=int, default=0)
    a = p.parse_args()

    env = gym.make("GeoSK-v0", episode_days=a.days)
    env.action_space.seed(a.seed)
    obs, info = env.reset(seed=a.seed)
    total, terms = 0.0, {}
    max_lon = max_lat = 0.0
    done = False
    while not done:
        obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        total += reward
        for k, v in info["reward_terms"].items():  # the signed terms that sum to the reward
            terms[k] = terms.get(k, 0.0) + v
        max_lon, max_lat = max(max_lon, abs(info["lon_err_deg"])), max(max_lat, abs(info["lat_err_deg"]))
        done = terminated or truncated
    env.close()
    print(f"return {total:.2f} over {a.days:g} days ({'left the window' if terminated else 'stayed in the window'})")
    print("reward terms: " + ", ".join(f"{k} {v:.2f}" for k, v in terms.items()))
    print(f"dv {info['dv_total_mps']:.3f} m/s, max |lon err| {max_lon:.4f} deg, max |lat err| {max_lat:.4f} deg")
    assert np.isfinite(total)


if __name__ == "__main__":
    main()
