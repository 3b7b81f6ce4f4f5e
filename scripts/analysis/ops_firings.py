"""The MPC's firings on the orbit under GeoSK-Ops-v0: each thruster's firings against the orbit angle from the
anti-Sun direction, day by day, with the time without power shaded (docs/operations.md shows the figure).

    python scripts/analysis/ops_firings.py --days 30 --out docs/figures/ops_firings.png    # ~30 s

The scenario is GeoSK-Ops-v0 from 2024-03-21 (the March eclipse season: a shadow of up to ~70 min a day around
midnight, orbit angle 0 here), noise seed 0. Each firing is a bar from its start to its end (the step's start plus
its on-time) at the satellite's angle, one colour per thruster; grey: where the arrays give less than the
scenario's ``min_power_fraction`` (the conical shadow on the station's path, 60 s grid), where no thrust is allowed.
"""
from __future__ import annotations

import argparse
import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from agents.benchmark.registry import resolve_policy
from agents.policies.mpc import lit_fraction_nb
from geosk_env.config import GeoSKConfig
from geosk_env.dynamics.constants import R_EARTH_EQUATORIAL_WGS84, R_SUN
from geosk_env.dynamics.ideal_dv import sun_unit_eme2000
from geosk_env.dynamics.timescales import Epoch
from geosk_env.env import GeoSKEnv
from geosk_env.ops.preset import GEOSK_OPS_V0

OMEGA_EARTH = 7.2921150e-5  # rad/s: the station's angle moves at the Earth's rate (the Sun's ~1°/day aside)


def fly(days: float):
    cfg = GeoSKConfig(episode_days=days, terminate_on_exit=False).with_overrides(**GEOSK_OPS_V0)
    r = resolve_policy("mpc", cfg)
    env = GeoSKEnv(r.env_config)
    obs, _ = env.reset(seed=0)
    r.policy.reset()
    rows = []
    for _ in range(env.engine.max_steps):
        a, _ = r.policy.predict(obs)
        obs, _, _, _, info = env.step(a)
        rows.append((info["t_s"] - cfg.control_interval_s, np.array(info["r_eme2000_m"]),
                     np.array(info["thruster_on_time_s"]), _dark_s(r.policy.policy, info["t_s"] - cfg.control_interval_s,
                                                                  cfg)))
    names = [u.name for u in cfg.thrusters.resolve(cfg.spacecraft_model.thrust_n)]
    return cfg, rows, names


def _dark_s(mpc, t0: float, cfg: GeoSKConfig) -> list[tuple[float, float]]:
    """The [start, end) seconds after ``t0`` of the step without power (the station's path, 60 s grid)."""
    ts = t0 + np.arange(0.0, cfg.control_interval_s + 1.0, 60.0)
    u, d = sun_unit_eme2000(mpc._epoch, ts)
    lit = np.empty(ts.size)
    lit_fraction_nb(np.ascontiguousarray(mpc.station_state(ts)[:, :3]), np.ascontiguousarray(u * d[:, None]),
                    R_EARTH_EQUATORIAL_WGS84, R_SUN, lit)
    dark = lit <= cfg.eclipse_no_fire.min_power_fraction
    return [(ts[i] - t0, ts[i] - t0 + 60.0) for i in np.flatnonzero(dark[:-1])]


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--days", type=float, default=30.0)
    p.add_argument("--out", type=Path, default=Path("docs/figures/ops_firings.png"))
    a = p.parse_args()
    cfg, rows, names = fly(a.days)
    epoch = Epoch.from_utc_iso(str(cfg.epoch))
    t_end = np.array([t + cfg.control_interval_s for t, *_ in rows])
    r_end = np.array([r for _, r, *_ in rows])
    u, _ = sun_unit_eme2000(epoch, t_end)
    # the satellite's angle from the anti-Sun direction at the step's end, taken back to the step's start
    ang_end = np.degrees(np.arctan2(r_end[:, 1], r_end[:, 0]) - np.arctan2(-u[:, 1], -u[:, 0]))
    colours = ["tab:blue", "tab:orange", "tab:green", "tab:red"]
    fig, ax = plt.subplots(figsize=(9.5, 6.0))
    deg_per_s = math.degrees(OMEGA_EARTH)
    for k, (t0, _, on, dark) in enumerate(rows):
        day = t0 / 86400.0
        start = ang_end[k] - cfg.control_interval_s * deg_per_s
        for s0, s1 in dark:
            _bar(ax, start + s0 * deg_per_s, (s1 - s0) * deg_per_s, day, "0.75", 0.9, 6)
        for j, tau in enumerate(on):
            if tau > 0.0:
                _bar(ax, start, tau * deg_per_s, day + 0.12 * (j - 1.5), colours[j % 4], 0.95, 2.5)
    for j, n in enumerate(names):
        ax.plot([], [], color=colours[j % 4], lw=4, label=f"thruster {n}")
    ax.plot([], [], color="0.75", lw=6, label="no power (eclipse_no_fire)")
    ax.set_xlim(-180, 180)
    ax.set_xticks(range(-180, 181, 45))
    ax.set_ylim(a.days, -0.5)
    ax.set_xlabel("orbit angle from the anti-Sun direction (deg; 0: local midnight)")
    ax.set_ylabel("day from 2024-03-21 12:00 UTC")
    ax.set_title(f"GeoSK-Ops-v0, MPC: firings of each thruster over {a.days:g} days (noise seed 0)")
    ax.grid(alpha=0.3)
    ax.legend(loc="lower right", fontsize=9, framealpha=0.9)
    fig.tight_layout()
    a.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(a.out, dpi=120)
    on_total = np.sum([on for *_, on, _ in rows], axis=0)
    print(f"wrote {a.out}: {len(rows)} steps, on-time per thruster (h) {np.round(on_total / 3600.0, 2)}, "
          f"time without power {sum(s1 - s0 for *_, d in rows for s0, s1 in d) / 3600.0:.2f} h")


def _bar(ax, start_deg: float, length_deg: float, y: float, colour, alpha: float, lw: float) -> None:
    """A bar from ``start_deg`` over ``length_deg`` at height ``y``, wrapped into [-180, 180)."""
    s = (start_deg + 180.0) % 360.0 - 180.0
    e = s + length_deg
    ax.plot([s, min(e, 180.0)], [y, y], color=colour, alpha=alpha, lw=lw, solid_capstyle="butt")
    if e > 180.0:
        ax.plot([-180.0, e - 360.0], [y, y], color=colour, alpha=alpha, lw=lw, solid_capstyle="butt")


if __name__ == "__main__":
    main()
