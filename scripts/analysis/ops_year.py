"""One year of the default scenario (143°E from 2024-03-21, noise seed 0) on the operations options: the track's
physical limit and the MPC, side by side with GeoSK-v0 (prints figures; docs/operations.md cites them).

    python scripts/analysis/ops_year.py            # ~6 min on 2 cores

Rows: the physical limit (GeoSK-v0's, and flown with the anti-nadir thrusters: ``ops_physical_limit``, ±0.05°);
``mpc`` on GeoSK-v0; ``mpc`` on the thrusters (it plans each thruster's Δv); ``mpc+thrusters`` (GeoSK-v0's MPC,
its vector allocated to the thrusters each step); each with and without ``eclipse_no_fire``. Throttle mode, no
firing rules, errors or failures.
"""
from __future__ import annotations

import time

import numpy as np

from agents.benchmark.registry import resolve_policy
from geosk_env.config import GeoSKConfig
from geosk_env.dynamics.ideal_dv import natural_drift, physical_limit
from geosk_env.env import GeoSKEnv
from geosk_env.ops.limit import ops_physical_limit

DAYS = 365.25


def fly_year(name: str, cfg: GeoSKConfig, seed: int = 0) -> tuple[float, float, float, int, int, float]:
    """One episode of the policy ``name`` on ``cfg``: (ΔV per year [m/s/yr], max |lon| and |lat| error [°], steps
    outside the window, refused firings, wall time [s])."""
    r = resolve_policy(name, cfg)
    env = GeoSKEnv(r.env_config)
    obs, info = env.reset(seed=seed)
    r.policy.reset()
    lon = lat = 0.0
    viol = refused = 0
    t0 = time.perf_counter()
    for _ in range(env.engine.max_steps):
        a, _ = r.policy.predict(obs)
        obs, _, _, _, info = env.step(a)
        lon, lat = max(lon, abs(info["lon_err_deg"])), max(lat, abs(info["lat_err_deg"]))
        viol += bool(info["outside_window"])
        refused += int(np.count_nonzero(info.get("firing_refused", 0)))
    return info["dv_total_mps"] * 365.25 / cfg.episode_days, lon, lat, viol, refused, time.perf_counter() - t0


def fly(name: str, cfg: GeoSKConfig) -> str:
    dv, lon, lat, viol, _, wall = fly_year(name, cfg)
    return f"{dv:7.2f} m/s/yr  max|lon| {lon:.4f}°  max|lat| {lat:.4f}°  {viol} violations  ({wall:.0f} s)"


def main() -> None:
    base = GeoSKConfig(episode_days=DAYS, terminate_on_exit=False)
    drift = natural_drift(base, DAYS)
    free = physical_limit(base, DAYS, 0.05, drift=drift).limit_mps
    print(f"physical limit, GeoSK-v0:                     {free:7.2f} m/s/yr")
    for label, kw in (("thrusters", {"thrusters": {}}), ("thrusters, eclipse_no_fire",
                                                         {"thrusters": {}, "eclipse_no_fire": {}})):
        lim = ops_physical_limit(base.with_overrides(**kw), DAYS, 0.05, drift=drift).limit_mps
        print(f"physical limit, {label:29s} {lim:7.2f} m/s/yr ({lim / free:.3f}x GeoSK-v0's)")
    print(f"mpc on GeoSK-v0:                              {fly('mpc', base)}")
    for label, kw in (("", {"thrusters": {}}), (", eclipse_no_fire", {"thrusters": {}, "eclipse_no_fire": {}})):
        cfg = base.with_overrides(**kw)
        print(f"mpc on the thrusters{label:18s}        {fly('mpc', cfg)}")
        print(f"mpc+thrusters (allocation){label:18s}  {fly('mpc+thrusters', cfg)}")


if __name__ == "__main__":
    main()
