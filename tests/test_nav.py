"""The navigation filter behind any policy (agents/policies/nav.py) and the ``+nav`` / ``lqr-raw`` registry names.

Truth for the filter checks is the env's ``info`` (true RSW deviation and inertial velocity difference, station
RSW axes); the filter runs on the observations only. Scripted thrust arcs in ``pulse`` / ``EME2000`` mode (the
TPM's) exercise the exact arc discretization and the frame rotation.
"""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg as sla

from agents.policies.base import Policy
from agents.benchmark.episodes import evaluation_config
from agents.policies.lqr import LQRPolicy
from agents.policies.nav import (NavFilter, NavFilteredPolicy, arc_input_coefficients, arc_input_matrix,
                                 arc_input_matrix_expm, frame_rotation_generator)
from agents.policies.relmotion import OMEGA_STATION, cw_matrices, discretize_zoh, inertial_velocity_difference
from agents.benchmark.registry import BASELINES, NO_NAV, baseline_names, make_policy
from agents.policies.tpm import TargetPointPolicy
from geosk_env.config import GeoSKConfig
from geosk_env.env import GeoSKEnv
from geosk_env.observe import OBS_DIM

REPO = Path(__file__).resolve().parents[1]
ZERO_NOISE = dict(radial_m=0.0, along_m=0.0, cross_m=0.0, radial_mps=0.0, along_mps=0.0, cross_mps=0.0)
DT = 1800.0
PULSE_EME = dict(action_mode="pulse", action_frame="EME2000", terminate_on_exit=False)


def arc_action(k: int) -> np.ndarray:
    """A scripted arc schedule: inertial directions turning from step to step; full, partial and no-thrust steps
    (1.0 then 0.6: an arc over 1.6 steps; 0.3: a short front-loaded pulse), ~0.35 m/s a day."""
    ph = 0.3 * k
    d = np.array([np.cos(ph), np.sin(ph), 0.3])
    return d / np.linalg.norm(d) * (0.0, 0.0, 1.0, 0.6, 0.0, 0.0, 0.3, 0.0)[k % 8]


class ScriptedPolicy(Policy):
    """Plays :func:`arc_action` by step index and records the observations it is handed."""

    def __init__(self, env_config):
        super().__init__(env_config)
        self.seen: list[np.ndarray] = []

    def initial_state(self, n: int) -> np.ndarray:
        return np.zeros((n, 1))

    def _act(self, obs, state):
        self.seen.append(obs.copy())
        acts = np.array([arc_action(int(k)) for k in state[:, 0]])
        return acts, state + 1.0


def run_filters(cfg: GeoSKConfig, filters: dict[str, NavFilter], steps: int, seed: int = 1) -> dict[str, np.ndarray]:
    """Filtered − true (position [m], inertial velocity difference [m/s]) per step (steps, 6) of each filter."""
    env = GeoSKEnv(cfg)
    obs, info = env.reset(seed=seed)
    states = {k: f.initial_state(1) for k, f in filters.items()}
    errs: dict[str, list] = {k: [] for k in filters}
    for k in range(steps):
        truth = np.concatenate([info["rsw_deviation_m"], info["rsw_velocity_deviation_mps"]])
        for lab, f in filters.items():
            z, states[lab] = f.update(obs[None], states[lab])
            errs[lab].append(np.concatenate([z[0, :3], inertial_velocity_difference(z)[0]]) - truth)
        obs, _, _, _, info = env.step(arc_action(k))
    return {k: np.array(v) for k, v in errs.items()}


# ----------------------------------------------------------------------------------------------------------------
# the arc discretization
# ----------------------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("lat_deg", [0.0, 25.0])
@pytest.mark.parametrize("inertial", [False, True])
def test_arc_input_matrix_equals_matrix_exponentials(inertial: bool, lat_deg: float):
    a, b = cw_matrices(OMEGA_STATION)
    rot = frame_rotation_generator(OMEGA_STATION, lat_deg) if inertial else np.zeros((3, 3))
    coefs = arc_input_coefficients(a, b, rot, DT)
    s = np.array([1e-6, 0.05, 0.3, 0.6, 0.999, 1.0])
    got = arc_input_matrix(coefs, s)
    for k, sk in enumerate(s):
        ref = arc_input_matrix_expm(a, b, rot, DT, sk * DT)
        for blk in (slice(0, 3), slice(3, 6)):  # position [s²] and velocity [s] rows, each to its own scale
            assert np.abs(got[k, blk] - ref[blk]).max() <= 1e-13 * np.abs(ref[blk]).max()
    if not inertial:  # a whole step held in the model frame is the zero-order hold
        _, bd = discretize_zoh(a, b, DT)
        assert np.allclose(got[-1], bd, rtol=1e-14, atol=1e-14 * np.abs(bd).max())


@pytest.mark.parametrize("lat_deg", [0.0, 20.0])
def test_frame_rotation_generator_turns_like_the_station_frame(lat_deg: float):
    """A vector fixed in EME2000, seen in the station RSW frame of the env's table, evolves as e^{Ωt} u₀ over a step
    (measured 1.1e-7 after a step: 1e-6 of the 0.11-rad turn; tolerance 2e-7)."""
    cfg = GeoSKConfig(episode_days=1.0, station_lat_deg=lat_deg, geostationary=lat_deg == 0.0, **PULSE_EME)
    f = NavFilter(cfg)
    rot = frame_rotation_generator(OMEGA_STATION, lat_deg)
    u_eme = np.array([0.3, -0.8, 0.52])
    t0 = 7 * DT
    u0 = f.station_basis(np.array([t0]))[0] @ u_eme
    for s in (600.0, 1800.0):
        u = f.station_basis(np.array([t0 + s]))[0] @ u_eme
        assert np.linalg.norm(sla.expm(rot * s) @ u0 - u) < 2e-7, s


# ----------------------------------------------------------------------------------------------------------------
# the filter under known pulse arcs
# ----------------------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("mode, frame", [("pulse", "EME2000"), ("pulse", "RSW"), ("throttle", "EME2000"),
                                         ("throttle", "RSW")])
def test_filter_tracks_truth_noise_free(mode: str, frame: str):
    """No GPS noise, scripted arcs: the filter follows the truth to < 1 m and < 1 mm/s in every action mode and
    frame. It cannot be exact: its gain comes from the floored sigmas (1 m, 1 mm/s), and its CW prediction misses
    the nonlinear and unmodelled natural accelerations (~1e-7 m/s²); measured max 0.65 m / 0.87 mm/s over two days
    in all four cases (the thrust itself is modelled exactly, so the mode and frame do not show)."""
    cfg = GeoSKConfig(episode_days=2.0, gps_noise=ZERO_NOISE, action_mode=mode, action_frame=frame,
                      terminate_on_exit=False)
    e = np.abs(run_filters(cfg, {"nav": NavFilter(cfg)}, 96)["nav"][12:])  # after the 6-h start-up transient
    assert e[:, :3].max() < 1.0 and e[:, 3:].max() < 1e-3, (e[:, :3].max(0), e[:, 3:].max(0))


def test_exact_pulse_discretization_beats_zoh():
    """The same filter reading each pulse as a throttle command (the ZOH Γ over the whole step, same ΔV) is 3×
    worse noise-free (max 2.2 m, 2.2 mm/s against 0.65 m, 0.87 mm/s): a front-loaded arc of τ = 0.6 Δt moves the
    position by u τ (Δt − τ)/2 ≈ 6 m more than the spread one before the fix pulls it back."""
    cfg = GeoSKConfig(episode_days=2.0, gps_noise=ZERO_NOISE, **PULSE_EME)
    zoh = NavFilter(cfg)
    zoh.throttle = True  # the approximation: |a|·F over the whole step
    errs = run_filters(cfg, {"exact": NavFilter(cfg), "zoh": zoh}, 96)
    e, z = np.abs(errs["exact"][12:]), np.abs(errs["zoh"][12:])
    assert z[:, :3].max() > 2.0 * e[:, :3].max() and z[:, 3:].max() > 2.0 * e[:, 3:].max()
    rms = lambda x: float(np.sqrt(np.mean(x ** 2)))  # noqa: E731
    assert rms(z[:, :3]) > 1.5 * rms(e[:, :3]) and rms(z[:, 3:]) > 1.5 * rms(e[:, 3:])


def test_filter_removes_most_of_the_gps_velocity_noise():
    """Table 3 noise (0.05 m/s per axis): after a day, the filtered velocity error is measured at 5.6, 2.3 and
    0.8 mm/s rms (radial, along-track, cross-track) with scripted pulse arcs, against 50 mm/s for the fix. The
    positions stay at the fix's level (measured 16, 2.7, 2.0 m rms against 15, 2.5, 2.5 m): the process noise that
    the model errors need (5e-7 m/s²; 2e-7 already triples the velocity error) lets the estimate follow the fixes."""
    cfg = GeoSKConfig(episode_days=3.0, **PULSE_EME)
    errs = run_filters(cfg, {"nav": NavFilter(cfg)}, 144, seed=4)["nav"][48:]
    rms = np.sqrt(np.mean(errs ** 2, axis=0))
    assert np.all(rms[3:] < 0.01), rms  # ≥ 5× below the raw 0.05 m/s on every axis
    assert np.sqrt(np.mean(rms[3:] ** 2)) < 0.005, rms
    assert rms[0] < 20.0 and rms[1] < 3.5 and rms[2] < 3.0, rms


def test_throttle_rsw_path_is_the_zoh_of_the_rl_filter():
    """throttle/RSW keeps the original arithmetic (what the RL agents were trained with): z⁻ = Φ z + Γ (u + a_nat).

    To rounding: the compiled step (agents/policies/_nav_nb.py) sums the products in its own order (measured
    ≤ 1 ulp, 4.7e-16 relative, here); every mode against the NumPy formulas: tests/test_nav_compiled.py."""
    cfg = GeoSKConfig(episode_days=1.0, terminate_on_exit=False)
    f = NavFilter(cfg)
    assert f.zoh_exact and f.arc_coefs is None
    env = GeoSKEnv(cfg)
    obs, _ = env.reset(seed=0)
    st = f.initial_state(1)
    _, st = f.update(obs[None], st)
    obs, *_ = env.step(np.array([0.2, -0.5, 0.1]))
    obs = obs.astype(float)
    z, _ = f.update(obs[None], st)
    mass = f.mass0_kg * (1.0 - obs[14] / 100.0)
    o = obs[None]
    pred = st[:, :9] @ f.phi.T + (o[:, 16:19] * (f.thrust_n / mass) + f.natural_accel(o)) @ f.gam.T
    y = np.concatenate([o[:, :3] * f.pos_scale_m, o[:, 3:6]], axis=1)
    y[:, 3] += OMEGA_STATION * y[:, 1]
    y[:, 4] -= OMEGA_STATION * y[:, 0]
    np.testing.assert_allclose(z, pred + (y - pred[:, :6]) @ f.gain.T, rtol=1e-14, atol=0.0)


# ----------------------------------------------------------------------------------------------------------------
# the wrapper
# ----------------------------------------------------------------------------------------------------------------
def test_wrapper_hands_the_policy_an_env_format_observation():
    """Noise-free: what the wrapped policy sees equals the raw observation to the filter's tracking error (1 m on
    the position, 1 mm/s on the inertial velocity difference, the longitude/latitude errors to the same 1 m over
    r₀·λ_w), and every other entry exactly."""
    cfg = GeoSKConfig(episode_days=1.0, gps_noise=ZERO_NOISE, **PULSE_EME)
    inner = ScriptedPolicy(cfg)
    policy = NavFilteredPolicy(inner, cfg)
    env = GeoSKEnv(cfg)
    obs, _ = env.reset(seed=2)
    policy.reset()
    raws = []
    for k in range(48):
        raws.append(obs.astype(float))
        a, st = policy.predict(obs, episode_start=k == 0)
        assert a.shape == (3,) and a.dtype == np.float32 and st.shape == (NavFilter.STATE_DIM + 1,)
        assert np.array_equal(a, arc_action(k).astype(np.float32))  # the wrapped policy's action, unchanged
        obs, *_ = env.step(a)
    seen, raw = np.concatenate(inner.seen), np.array(raws)
    assert seen.shape == (48, OBS_DIM)
    pos_scale = policy.pos_scale_m
    assert np.abs(seen[:, 0:3] - raw[:, 0:3]).max() * pos_scale < 1.0
    assert np.abs(seen[:, 3:6] - raw[:, 3:6]).max() < 1e-3
    lonlat_tol = 1.0 / (cfg.station_radius_m * np.radians(0.1))
    assert np.abs(seen[:, 6:8] - raw[:, 6:8]).max() < lonlat_tol
    assert np.array_equal(seen[:, 8:], raw[:, 8:])
    assert np.array_equal(seen[0], raw[0])  # the first fix initializes the filter
    # the moved longitude error is that of the filtered position: λ ≈ atan2(ΔS, r₀ + ΔR)
    k = 30
    dlon = (np.arctan2(seen[k, 1] * pos_scale, cfg.station_radius_m + seen[k, 0] * pos_scale)
            - np.arctan2(raw[k, 1] * pos_scale, cfg.station_radius_m + raw[k, 0] * pos_scale))
    assert seen[k, 6] - raw[k, 6] == pytest.approx(dlon / np.radians(0.1), rel=1e-6, abs=1e-15)


def test_wrapper_state_batch_and_bad_input():
    cfg = GeoSKConfig(episode_days=1.0, **PULSE_EME)
    policy = NavFilteredPolicy(ScriptedPolicy(cfg), cfg)
    env = GeoSKEnv(cfg)
    obs, _ = env.reset(seed=0)
    acts, st = policy.predict(np.stack([obs, obs, obs]))
    assert acts.shape == (3, 3) and st.shape == (3, NavFilter.STATE_DIM + 1)
    assert np.allclose(st[:, :3], obs[:3] * policy.pos_scale_m)  # the first fix initializes each row
    assert policy.seen  # attribute access falls through to the wrapped policy
    with pytest.raises(ValueError, match=r"shape \(19,\) or \(N, 19\), got \(18,\)"):
        policy.predict(obs[:18])
    bad = obs.copy()
    bad[4] = np.nan
    with pytest.raises(ValueError, match=r"non-finite value nan \(row 0, index 4 'fix_dv_S'\)"):
        policy.predict(bad)
    f = NavFilter(cfg)
    with pytest.raises(ValueError, match=r"state must have shape \(1, 11\).*got \(1, 10\)"):
        f.update(obs[None], np.zeros((1, 10)))
    with pytest.raises(ValueError, match=r"non-finite observation inf \(row 0, index 15 'time_frac'\)"):
        f.update(np.where(np.arange(OBS_DIM) == 15, np.inf, obs)[None], f.initial_state(1))
    with pytest.raises(ValueError, match="epoch_range_days = 0, got 5.0"):
        NavFilter(cfg.with_overrides(epoch_range_days=5.0))
    with pytest.raises(ValueError, match=r"step time 2000000.0 s is outside the episode \[0, 90000.0\] s"):
        f.station_basis(np.array([0.0, 2.0e6]))
    with pytest.raises(ValueError, match=r"differs from the wrapped policy's in \['action_mode'\]"):
        NavFilteredPolicy(ScriptedPolicy(cfg), cfg.with_overrides(action_mode="throttle"))
    with pytest.raises(TypeError, match="wraps an agents.policies.base.Policy"):
        NavFilteredPolicy(object(), cfg)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="filter_bias_walk_mps2"):
        NavFilteredPolicy(ScriptedPolicy(cfg), cfg, {"filter_bias_walk_mps2": -1.0})


# ----------------------------------------------------------------------------------------------------------------
# registry
# ----------------------------------------------------------------------------------------------------------------
def test_registry_nav_and_raw_names():
    base = evaluation_config(None, 1.0)
    tpm, cfg = make_policy("tpm-case2b+nav", base)
    assert isinstance(tpm, NavFilteredPolicy) and isinstance(tpm.policy, TargetPointPolicy)
    assert (cfg.action_mode, cfg.action_frame) == ("pulse", "EME2000") and not tpm.filter.zoh_exact
    assert tpm.policy.cfg.dt_int1_days == 0.10 and tpm.burns() == []
    variants = {n: make_policy(n, base)[0] for n in ("lqr", "lqr-raw", "lqr+nav", "lqr-ss+nav")}
    assert variants["lqr"].cfg.observer and not variants["lqr-raw"].cfg.observer
    for n in ("lqr+nav", "lqr-ss+nav"):  # the filter replaces the LQR's own observer
        assert isinstance(variants[n], NavFilteredPolicy) and isinstance(variants[n].policy, LQRPolicy)
        assert not variants[n].policy.cfg.observer and variants[n].filter.zoh_exact
    assert variants["lqr-ss+nav"].policy.cfg.model == "ss"
    assert set(baseline_names()) == set(BASELINES) | {n + "+nav" for n in BASELINES if n not in NO_NAV}
    with pytest.raises(ValueError, match=r"unknown policy suffix '\+kf' in 'tpm-case2\+kf'; valid: '\+nav'"):
        make_policy("tpm-case2+kf", base)
    with pytest.raises(ValueError, match=r"'ppo' is not one .*own filter"):
        make_policy("ppo+nav", base)


def test_evaluate_cli_runs_nav_variants(tmp_path: Path):
    out = tmp_path / "ev"
    r = subprocess.run([sys.executable, str(REPO / "evaluate.py"), "--policy", "tpm-case2b+nav,lqr+nav,lqr-raw",
                        "--days", "0.5", "--seeds", "0", "--out", str(out), "--workers", "1", "--quiet",
                        "--no-report"], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    runs = json.loads((out / "metrics.json").read_text())["runs"]
    assert [x["policy"] for x in runs] == ["tpm-case2b+nav", "lqr+nav", "lqr-raw"]
    assert all(x["days"] == pytest.approx(0.5) and x["dv_mps"] > 0.0 for x in runs)
    assert (out / "traces" / "tpm-case2b+nav_seed0.npz").exists()
