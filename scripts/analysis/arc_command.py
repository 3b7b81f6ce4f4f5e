#!/usr/bin/env python
"""How steady an arc agent's command is: the within-day spread of the w command of an ``act.w_phase`` agent.

    python scripts/analysis/arc_command.py --policy agents/released/ppo --scenario val-143e-2025 --days 30

An ``act.w_phase`` agent (agents/rl/act.py) outputs at every step a 2-vector w, the direction in which to move the
inclination vector in the Sun frame; its cross-track arcs fire +W about the phase of w and −W half a day later.
The N–S efficiency of a day's arcs is the Wallis ratio of the arc shape (0.946 at k = 8) only if w holds still
over the day; a direction that turns between the two arcs, or an amplitude that changes, costs ΔV. The script
flies one episode exactly as ``evaluate.py`` does and prints, over whole days of steps:

* ``|w|``: the mean amplitude of the network's command and its within-day standard deviation (absolute and
  relative to the day's mean);
* the within-day rms of the direction of w about the day's mean (degrees) and the standard deviation of the daily
  mean directions from day to day;
* the network's S output: its mean, its mean magnitude and its within-day standard deviation.

These are the network's raw outputs (before the dead zone, the power and any ``w_smooth_days`` average).
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from agents.benchmark.episodes import evaluation_config  # noqa: E402
from agents.benchmark.registry import resolve_policy  # noqa: E402
from agents.benchmark.suites import load_scenario  # noqa: E402
from geosk_env.config import GeoSKConfig  # noqa: E402


def spread(w_x: np.ndarray, w_y: np.ndarray, s: np.ndarray, steps_per_day: int) -> dict[str, float]:
    """Within-day statistics of the w command (w_x, w_y) and the S output over the whole days of the series."""
    d = len(w_x) // steps_per_day
    if d < 1:
        raise ValueError(f"need at least one day of steps ({steps_per_day}), got {len(w_x)}")
    n = d * steps_per_day
    amp = np.hypot(w_x[:n], w_y[:n]).reshape(d, steps_per_day)
    ang = np.unwrap(np.arctan2(w_y[:n], w_x[:n])).reshape(d, steps_per_day)
    s = np.asarray(s[:n]).reshape(d, steps_per_day)
    return {"days": d, "amp_mean": float(amp.mean()), "amp_std_day": float(amp.std(1).mean()),
            "amp_rel_std_day": float(np.mean(amp.std(1) / np.maximum(amp.mean(1), 1e-12))),
            "dir_rms_day_deg": float(np.degrees(ang.std(1)).mean()),
            "dir_std_days_deg": float(np.degrees(ang.mean(1)).std()),
            "s_mean": float(s.mean()), "s_abs_mean": float(np.abs(s).mean()), "s_std_day": float(s.std(1).mean())}


def fly(name: str, scenario: GeoSKConfig, seed: int) -> dict[str, float]:
    """One episode of an RL arc agent; the spread of its raw network outputs."""
    from geosk_env.env import GeoSKEnv

    r = resolve_policy(name, scenario)
    pol, cfg = r.policy, r.env_config
    if not hasattr(pol, "pipeline") or pol.pipeline.act.config.w_phase == 0.0:
        raise ValueError(f"{name} is not an RL agent with act.w_phase (no w command to measure)")
    env = GeoSKEnv(cfg)
    obs, info = env.reset(seed=int(seed))
    pol.reset()
    state = pol.initial_state(1)
    raws = []
    for _ in range(cfg.steps_per_episode):
        x, _ = pol.network_input(obs[None], state.copy())
        raws.append(pol._network_actions(x)[0])
        a, state = pol._act(obs[None], state)  # the same step as predict(), with the state kept here
        obs, _, terminated, truncated, info = env.step(a[0])
        if terminated or truncated:
            break
    env.close()
    raw = np.asarray(raws, dtype=float)
    return spread(raw[:, 2], raw[:, 0], raw[:, 1], int(round(86400.0 / cfg.control_interval_s)))


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0], formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--policy", required=True, help="comma-separated RL run folders or released agents (w_phase)")
    p.add_argument("--scenario", default=None, help="a configs/scenarios name (default: GeoSK-v0's default year)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--days", type=float, default=30.0, help="episode length (default 30)")
    a = p.parse_args(argv)
    if not (np.isfinite(a.days) and a.days >= 1.0):
        p.error(f"--days must be a number of days >= 1, got {a.days!r}")
    if a.scenario is None:
        label, scen = "GeoSK-v0 default", evaluation_config(GeoSKConfig(), a.days)
    else:
        try:
            s = load_scenario(a.scenario)
        except ValueError as exc:
            p.error(str(exc))
        label, scen = a.scenario, evaluation_config(s.config, a.days)
    names = [n.strip() for n in a.policy.split(",") if n.strip()]
    if not names:
        p.error(f"--policy needs at least one name, got {a.policy!r}")
    print(f"w command on {label}, seed {a.seed}, {a.days:g} days\n")
    print("| policy | \\|w\\| mean | within-day std (rel.) | direction rms within a day | day-to-day std "
          "| S mean / mean \\|S\\| / within-day std |")
    print("|---|---|---|---|---|---|")
    for name in names:
        try:
            r = fly(name, scen, a.seed)
        except (ValueError, FileNotFoundError) as exc:
            p.error(f"--policy {name}: {exc}")
        print(f"| {name} | {r['amp_mean']:.3f} | {r['amp_std_day']:.3f} ({r['amp_rel_std_day']:.2f}) "
              f"| {r['dir_rms_day_deg']:.1f}° | {r['dir_std_days_deg']:.1f}° "
              f"| {r['s_mean']:+.3f} / {r['s_abs_mean']:.3f} / {r['s_std_day']:.3f} |", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
