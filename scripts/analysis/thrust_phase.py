#!/usr/bin/env python
"""Where in the orbit a policy thrusts: the N–S (W-axis) thrust efficiency of one episode.

    python scripts/analysis/thrust_phase.py --policy ppo,mpc --scenario val-143e-2025 --seed 0
    python scripts/analysis/thrust_phase.py --policy runs/try34-pow3 --days 120 --out /tmp/phase.md

A W-axis ΔV δv fired at true longitude l changes the inclination vector by δv/V·(cos l, sin l) up to a fixed
rotation (Gauss's equations for a near-circular, near-equatorial orbit; Soop, *Handbook of Geostationary Orbits*,
§3.4; Vallado, *Fundamentals of Astrodynamics*, §9.3). Over a window of steps, the share of the W ΔV that changes
the inclination vector is therefore

    η = |Σ_k δv_W,k·(cos l_k, sin l_k)| / Σ_k |δv_W,k|          (1 for impulses at the right node, 0 for a thrust
                                                                 that cancels itself around the orbit)

and the N–S ΔV the same correction would cost at η = 1 is η·Σ|δv_W|. The script prints η over windows of one
day (the phase concentration within an orbit: a throttle ∝ cos(l − l*) gives π/4 = 0.785), of 30 days (adds the
corrections that undo each other from day to day) and of the whole episode, each ΔV-weighted, with the summed
|components| of the ΔV on W, S and R, the duty cycle and the mean throttle while thrusting.

Each step's ΔV is the env's ``info["dv_mps"]``, split over R, S, W in proportion to the env action (the thrust
direction in the satellite's RSW frame); l_k is the EME2000 right ascension of the satellite at the middle of the
step (its start plus half a step at the Earth's rotation rate). Runs the policy exactly as ``evaluate.py`` does
(the scenario from its YAML; the policy rebuilt for it; seed = the env seed: GPS noise and injection errors).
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
from geosk_env.dynamics.constants import EARTH_ROTATION_RATE, SECONDS_PER_DAY  # noqa: E402

DAY_S = SECONDS_PER_DAY  # s


def fly(name: str, scenario: GeoSKConfig, seed: int) -> dict[str, np.ndarray]:
    """Per-step env action (K, 3), ΔV (K,), mid-step right ascension (K,) of one episode of ``name``."""
    from geosk_env.env import GeoSKEnv

    r = resolve_policy(name, scenario)
    policy, cfg = r.policy, r.env_config
    env = GeoSKEnv(cfg)
    n = cfg.steps_per_episode
    act, dv, ra = np.zeros((n, 3)), np.zeros(n), np.zeros(n)
    obs, info = env.reset(seed=int(seed))
    policy.reset()
    truth = bool(getattr(policy, "uses_true_state", False))
    if cfg.action_frame not in ("RSW", "EME2000"):
        raise ValueError(f"action_frame {cfg.action_frame!r} of {name} is not handled (RSW or EME2000)")
    pulse = cfg.action_mode == "pulse"  # the thrust fires at the start of the step, for its on-time
    k, start = 0, True
    while True:
        if truth:
            policy.observe_truth(info)
        a, _ = policy.predict(obs, episode_start=start, deterministic=True)
        _raw, start = a, False
        r0, v0 = np.asarray(info["r_eme2000_m"]), np.asarray(info["v_eme2000_mps"])
        a = np.asarray(a, dtype=float).reshape(3)
        if cfg.action_frame == "EME2000":  # into the satellite's RSW frame at the step start
            rh = r0 / np.linalg.norm(r0)
            wh = np.cross(r0, v0) / np.linalg.norm(np.cross(r0, v0))
            a = np.array([a @ rh, a @ np.cross(wh, rh), a @ wh])
        obs, _, terminated, truncated, info = env.step(_raw)
        centre_s = info["thrust_on_time_s"] / 2.0 if pulse else cfg.control_interval_s / 2.0
        ra[k] = np.arctan2(r0[1], r0[0]) + EARTH_ROTATION_RATE * centre_s
        act[k], dv[k] = a, info["dv_mps"]  # the direction and the (norm-clipped) throttle are what count
        k += 1
        if terminated or truncated or k == n:
            break
    env.close()
    return {"act": act[:k], "dv": dv[:k], "ra": ra[:k], "dt": cfg.control_interval_s}


def efficiency(dv_w: np.ndarray, ra: np.ndarray, steps_per_window: int) -> float:
    """ΔV-weighted η over consecutive windows of ``steps_per_window`` steps (the last, partial one included)."""
    num = den = 0.0
    for s in range(0, len(dv_w), steps_per_window):
        w, l = dv_w[s:s + steps_per_window], ra[s:s + steps_per_window]
        num += float(np.hypot(np.sum(w * np.cos(l)), np.sum(w * np.sin(l))))
        den += float(np.sum(np.abs(w)))
    return num / den if den > 0 else float("nan")


def summarize(run: dict[str, np.ndarray]) -> dict[str, float]:
    act, dv, ra, dt = run["act"], run["dv"], run["ra"], float(run["dt"])
    norm = np.linalg.norm(act, axis=1)
    share = np.divide(np.abs(act), norm[:, None], out=np.zeros_like(act), where=norm[:, None] > 0)
    dv_rsw = dv[:, None] * share  # |ΔV| per axis: the ΔV vector's components (their sum exceeds |ΔV|)
    dv_w = dv * np.divide(act[:, 2], norm, out=np.zeros_like(dv), where=norm > 0)  # signed W ΔV
    days = len(dv) * dt / DAY_S
    on = norm > 0
    per_day, per_30 = int(round(DAY_S / dt)), int(round(30 * DAY_S / dt))
    total = float(dv.sum())
    per_yr = 365.25 / days
    return {"days": days, "dv_per_yr": total * per_yr,
            "R_per_yr": float(dv_rsw[:, 0].sum()) * per_yr, "S_per_yr": float(dv_rsw[:, 1].sum()) * per_yr,
            "W_per_yr": float(dv_rsw[:, 2].sum()) * per_yr,
            "eta_day": efficiency(dv_w, ra, per_day), "eta_30d": efficiency(dv_w, ra, per_30),
            "eta_all": efficiency(dv_w, ra, len(dv_w)),
            "duty": float(on.mean()), "throttle_on": float(np.mean(np.minimum(norm[on], 1.0))) if on.any() else 0.0}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0], formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--policy", required=True, help="comma-separated policy names, as evaluate.py --policy takes them")
    p.add_argument("--scenario", default=None, help="a configs/scenarios name (default: GeoSK-v0's default year)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--days", type=float, default=None, help="episode length (default: the scenario's)")
    p.add_argument("--out", type=Path, default=None, help="also write the table to this markdown file")
    a = p.parse_args(argv)
    if a.days is not None and not (np.isfinite(a.days) and a.days > 0):
        p.error(f"--days must be a positive number, got {a.days!r}")
    if a.scenario is None:
        label, scen = "GeoSK-v0 default", evaluation_config(GeoSKConfig(), 365.0 if a.days is None else a.days)
    else:
        try:
            s = load_scenario(a.scenario)
        except ValueError as exc:
            p.error(str(exc))
        label, scen = a.scenario, evaluation_config(s.config, s.days if a.days is None else a.days)
    names = [n.strip() for n in a.policy.split(",") if n.strip()]
    if not names:
        p.error(f"--policy needs at least one name, got {a.policy!r}")
    lines = [f"Thrust phase on {label}, seed {a.seed}, {scen.episode_days:g} days "
             f"(`python scripts/analysis/thrust_phase.py --policy {a.policy}"
             + (f" --scenario {a.scenario}" if a.scenario else "") + f" --seed {a.seed}"
             + (f" --days {a.days:g}" if a.days is not None else "") + "`)", "",
             "| policy | ΔV (m/s/yr) | Σ\\|ΔV_W\\| / Σ\\|ΔV_S\\| / Σ\\|ΔV_R\\| (m/s/yr) | η N–S, 1 day | η 30 days "
             "| η episode | η·Σ\\|ΔV_W\\| (m/s/yr) | duty cycle | mean throttle when on |",
             "|---|---|---|---|---|---|---|---|---|"]
    for name in names:
        try:
            s = summarize(fly(name, scen, a.seed))
        except (ValueError, FileNotFoundError) as exc:
            p.error(f"--policy {name}: {exc}")
        lines.append(f"| {name} | {s['dv_per_yr']:.1f} | {s['W_per_yr']:.1f} / {s['S_per_yr']:.1f} / {s['R_per_yr']:.1f} "
                     f"| {s['eta_day']:.3f} | {s['eta_30d']:.3f} | {s['eta_all']:.3f} "
                     f"| {s['eta_30d'] * s['W_per_yr']:.1f} | {100 * s['duty']:.1f} % "
                     f"| {100 * s['throttle_on']:.0f} % |")
        print(lines[-1], flush=True)
    text = "\n".join(lines) + "\n"
    print(text)
    if a.out is not None:
        a.out.write_text(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
