"""The compiled navigation-filter step (agents/policies/_nav_nb.py) against the NumPy formulas it replaced.

:class:`NumpyNav` below is the NumPy implementation of ``NavFilter.update``, ``NavFilter.thrust_response``,
``relmotion.StationAccel.__call__`` and ``NavFilteredPolicy.filtered_observation`` as they were before the
compiled kernels (agents/policies/nav.py and relmotion.py at 9fa525d), kept here as the reference (and imported
by benchmarks/bench_nav.py). It reads the filter's matrices (Φ, Γ, L, the arc coefficients), its station basis
(the env's table and RSW kernel through ``NavFilter.station_basis``) and the StationAccel constants, so the two
differ only in the per-step arithmetic. The compiled step sums the products in its own order: agreement is to
rounding, REL_TOL relative to each quantity's scale. Measured: one step from the same state ≤ 3.4e-16; a 40-step
run of each on its own state ≤ 2.6e-13 (the filter carries the rounding differences along); the natural
acceleration bit-identical.
"""
from __future__ import annotations

import numpy as np
import pytest

from agents.policies.base import Policy
from agents.policies.nav import ACTION_ON, PULSE_MIN_S, NavConfig, NavFilter, NavFilteredPolicy, arc_input_matrix
from agents.policies.relmotion import OMEGA_STATION, StationAccel, tidal_accel_rsw
from geosk_env.config import FORCE_MODEL_PRESETS, GeoSKConfig
from geosk_env.env import GeoSKEnv
from geosk_env.observe import (OBS_DIM, OBS_FIX_DR, OBS_FIX_DV, OBS_LAT_ERR, OBS_LON_ERR, OBS_MOON,
                               OBS_PREV_ACTION, OBS_PROPELLANT, OBS_SUN, VEL_SCALE_MPS)

REL_TOL = 1e-12
MODES = [("throttle", "RSW"), ("pulse", "RSW"), ("throttle", "EME2000"), ("pulse", "EME2000")]


# ----------------------------------------------------------------------------------------------------------------
# the NumPy reference (the pre-compiled code, verbatim up to names)
# ----------------------------------------------------------------------------------------------------------------
def station_accel_numpy(sa: StationAccel, obs: np.ndarray) -> np.ndarray:
    a = np.zeros((obs.shape[0], 3))
    a[:, 0] = sa.radial
    for gm, dist, sl in sa.tides:
        a += tidal_accel_rsw(obs[:, sl], gm, dist, sa.r0_m)
    if sa.srp_per_mass:
        a -= sa.srp_per_mass * obs[:, OBS_SUN]
    return a


class NumpyNav:
    """The NumPy filter step on the matrices of a :class:`NavFilter` ``f`` (reads its mode flags at each call)."""

    def __init__(self, f: NavFilter):
        self.f = f

    def natural_accel(self, obs):
        f = self.f
        return np.zeros((obs.shape[0], 3)) if f._natural is None else station_accel_numpy(f._natural, obs)

    def thrust_response(self, obs, fixes, mass_kg):
        f = self.f
        n = obs.shape[0]
        dz = np.zeros((n, 6))
        a = obs[:, OBS_PREV_ACTION].astype(float)
        level = np.linalg.norm(a, axis=1)
        on = (level > ACTION_ON) & (fixes > 0)
        if not on.any():
            return dz
        a, level, f_over_m = a[on], level[on], f.thrust_n / mass_kg[on]
        a = a / np.maximum(level, 1.0)[:, None]
        level = np.minimum(level, 1.0)
        if f.throttle:
            u = a * f_over_m[:, None]
            s = np.ones(level.size)
        else:
            u = a / level[:, None] * f_over_m[:, None]
            s = np.maximum(level * f.dt_s, PULSE_MIN_S) / f.dt_s
        if f.inertial:
            t_start = (fixes[on] - 1.0) * f.dt_s
            u = np.einsum("nij,nj->ni", f.station_basis(t_start), u)
        gamma_full = f.gam[:6] if f.zoh_exact else f.gamma_full  # (zoh_exact: the ZOH Γ; not defined before)
        gamma = (np.broadcast_to(gamma_full, (u.shape[0], 6, 3)) if f.throttle
                 else arc_input_matrix(f.arc_coefs, s))
        dz[on] = np.einsum("nij,nj->ni", gamma, u)
        return dz

    def update(self, obs, state):
        f = self.f
        obs, state = np.asarray(obs, dtype=float), np.asarray(state, dtype=float)
        y = np.concatenate([obs[:, OBS_FIX_DR] * f.pos_scale_m, obs[:, OBS_FIX_DV] * VEL_SCALE_MPS], axis=1)
        y[:, 3] += OMEGA_STATION * y[:, 1]
        y[:, 4] -= OMEGA_STATION * y[:, 0]
        mass = f.mass0_kg * (1.0 - obs[:, OBS_PROPELLANT] / 100.0)
        fresh = state[:, f.C_INIT] == 0.0
        fixes = np.where(fresh, 0.0, state[:, f.C_FIXES])
        if f.zoh_exact:
            u = obs[:, OBS_PREV_ACTION] * (f.thrust_n / mass)[:, None]
            z = state[:, :9] @ f.phi.T + (u + self.natural_accel(obs)) @ f.gam.T
        else:
            z = state[:, :9] @ f.phi.T + self.natural_accel(obs) @ f.gam.T
            z[:, :6] += self.thrust_response(obs, fixes, mass)
        z = z + (y - z[:, :6]) @ f.gain.T
        z[fresh] = 0.0
        z[fresh, :6] = y[fresh]
        new_state = np.concatenate([z, np.ones((obs.shape[0], 1)), fixes[:, None] + 1.0], axis=1)
        return z, new_state


def _lon_lat_numpy(p, r0):
    x = r0 + p[:, 0]
    return np.arctan2(p[:, 1], x), np.arctan2(p[:, 2], np.hypot(x, p[:, 1]))


def filtered_observation_numpy(w: NavFilteredPolicy, obs, z):
    out = np.array(obs, dtype=float)
    p_raw = obs[:, OBS_FIX_DR] * w.pos_scale_m
    out[:, OBS_FIX_DR] = z[:, 0:3] / w.pos_scale_m
    dv = z[:, 3:6].copy()
    dv[:, 0] -= OMEGA_STATION * z[:, 1]
    dv[:, 1] += OMEGA_STATION * z[:, 0]
    out[:, OBS_FIX_DV] = dv / w.vel_scale_mps
    lon_f, lat_f = _lon_lat_numpy(z[:, 0:3], w.station_radius_m)
    lon_r, lat_r = _lon_lat_numpy(p_raw, w.station_radius_m)
    out[:, OBS_LON_ERR] += (lon_f - lon_r) / w.lon_hw_rad
    out[:, OBS_LAT_ERR] += (lat_f - lat_r) / w.lat_hw_rad
    return out


# ----------------------------------------------------------------------------------------------------------------
# helpers
# ----------------------------------------------------------------------------------------------------------------
class _Hold(Policy):
    """A memoryless policy (the wrapper needs one)."""

    def _act(self, obs, state):
        return np.zeros((obs.shape[0], 3)), state


def rel_diff(got: np.ndarray, ref: np.ndarray) -> float:
    """max |got − ref| per column over that column's scale (max |ref| in it; columns all 0 must match exactly)."""
    scale = np.abs(ref).max(axis=0)
    d = np.abs(got - ref)
    if np.any(d[:, scale == 0.0] > 0.0):
        return np.inf
    return float((d[:, scale > 0] / scale[scale > 0]).max(initial=0.0))


def arc_action(k: int) -> np.ndarray:
    """Turning directions; full, partial, short, none and above-norm-1 commands (the env clips the last)."""
    ph = 0.37 * k
    d = np.array([np.cos(ph), np.sin(ph), 0.3])
    return d / np.linalg.norm(d) * (0.0, 1.0, 0.6, 0.0, 0.3, 1.4, 0.02, 0.0)[k % 8]


_REAL_CACHE: dict = {}


def real_observations(mode: str, frame: str, steps: int = 40) -> np.ndarray:
    """(steps, 19) observations of a GPS-noisy env run in that action mode and frame, scripted arcs."""
    key = (mode, frame, steps)
    if key not in _REAL_CACHE:
        env = GeoSKEnv(env_config(mode, frame, "full"))
        obs, _ = env.reset(seed=3)
        rows = []
        for k in range(steps):
            rows.append(obs.astype(float))
            obs, *_ = env.step(arc_action(k))
        _REAL_CACHE[key] = np.array(rows)
    return _REAL_CACHE[key]


def env_config(mode: str, frame: str, force: str) -> GeoSKConfig:
    return GeoSKConfig(episode_days=1.0, action_mode=mode, action_frame=frame, terminate_on_exit=False,
                       force_model=force)


def random_batch(rng: np.random.Generator, n: int, f: NavFilter) -> tuple[np.ndarray, np.ndarray]:
    """Random observations (n, 19) (unit Sun/Moon directions; commands of norm 0, 1e-9, < 1, > 1) and states
    (the first row fresh with a stale fix count, the others initialized, 1..40 fixes)."""
    obs = rng.normal(size=(n, OBS_DIM)) * 0.5
    for sl in (OBS_SUN, OBS_MOON):
        v = rng.normal(size=(n, 3))
        obs[:, sl] = v / np.linalg.norm(v, axis=1, keepdims=True)
    obs[:, OBS_PROPELLANT] = rng.uniform(0.0, 20.0, n)
    a = rng.normal(size=(n, 3))
    a *= (rng.uniform(0.0, 1.6, n) / np.linalg.norm(a, axis=1))[:, None]
    a[0] = 0.0
    if n > 2:
        a[1] = [1e-9, 0.0, 0.0]  # exactly the threshold: no thrust
        a[2] *= 1.5 / np.linalg.norm(a[2])
    obs[:, OBS_PREV_ACTION] = a
    state = np.zeros((n, f.STATE_DIM))
    state[:, :3] = rng.normal(size=(n, 3)) * 2e4
    state[:, 3:6] = rng.normal(size=(n, 3)) * 1.0
    state[:, 6:9] = rng.normal(size=(n, 3)) * 1e-6
    state[:, f.C_INIT] = 1.0
    state[:, f.C_FIXES] = rng.integers(1, 40, n)
    state[0, f.C_INIT], state[0, f.C_FIXES] = 0.0, 17.0  # fresh, stale count
    return obs, state


def filters(mode: str, frame: str):
    """(label, NavFilter) in that mode/frame: natural acceleration from the full model (tides, SRP), from J2 only
    (no tides, no SRP), none; and (pulse only) the filter read as a throttle (the flag set after construction, as
    tests/test_nav.py's ZOH comparison does)."""
    out = []
    for force, natural in (("full", True), ("j2", True), ("full", False)):
        out.append((f"{force}/nat={natural}", NavFilter(env_config(mode, frame, force),
                                                         NavConfig(filter_natural_accel=natural))))
    if mode == "pulse":
        f = NavFilter(env_config(mode, frame, "full"))
        f.throttle = True
        out.append(("pulse-as-throttle", f))
    return out


# ----------------------------------------------------------------------------------------------------------------
# tests
# ----------------------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("mode, frame", MODES)
def test_update_equals_numpy_on_real_observations(mode, frame):
    """A 40-step run (N = 1) of each filter on its own state, and the same steps as one (5, ·) batch from
    shifted states: z, the new state and the filtered observation agree with the NumPy step."""
    raw = real_observations(mode, frame)
    worst = 0.0
    for label, f in filters(mode, frame):
        ref = NumpyNav(f)
        cfg = env_config(mode, frame, "full")
        w = NavFilteredPolicy(_Hold(cfg), cfg)
        assert f.zoh_exact == (mode == "throttle" and frame == "RSW")
        st_c, st_r = f.initial_state(1), f.initial_state(1)
        got, want, states = [], [], []
        for k in range(raw.shape[0]):
            z_c, st_c = f.update(raw[k][None], st_c)
            z_r, st_r = ref.update(raw[k][None], st_r)
            states.append(st_r)
            got.append(np.concatenate([z_c, st_c, w.filtered_observation(raw[k][None], z_c)], axis=1))
            want.append(np.concatenate([z_r, st_r, filtered_observation_numpy(w, raw[k][None], z_r)], axis=1))
        # each quantity to its scale over the run (a component passing through 0 has no relative error of its own)
        worst = max(worst, rel_diff(np.concatenate(got), np.concatenate(want)))
        assert worst <= REL_TOL, (label, worst)
        # N = 5: rows from different steps of the run, with the reference's states before them
        idx = np.array([0, 7, 13, 22, 38])
        obs5 = raw[idx]
        st5 = np.concatenate([f.initial_state(1)] + [states[i - 1] for i in idx[1:]])
        z_c, s_c = f.update(obs5, st5)
        z_r, s_r = ref.update(obs5, st5)
        worst = max(worst, rel_diff(z_c, z_r), rel_diff(s_c, s_r),
                    rel_diff(w.filtered_observation(obs5, z_c), filtered_observation_numpy(w, obs5, z_r)))
        assert worst <= REL_TOL, (label, worst)
        # and each batch row is what the row alone gives
        for i in range(5):
            z1, s1 = f.update(obs5[[i]], st5[[i]])
            assert np.array_equal(z1[0], z_c[i]) and np.array_equal(s1[0], s_c[i])


@pytest.mark.parametrize("mode, frame", MODES)
def test_update_and_thrust_response_equal_numpy_on_random_rows(mode, frame):
    """Random observations and states, N = 1 and N = 5: update, thrust_response, natural_accel and
    filtered_observation agree with the NumPy formulas."""
    rng = np.random.default_rng(MODES.index((mode, frame)))
    for label, f in filters(mode, frame):
        ref = NumpyNav(f)
        w = NavFilteredPolicy(_Hold(env_config(mode, frame, "full")), env_config(mode, frame, "full"))
        for n in (1, 5, 5):
            obs, state = random_batch(rng, n, f)
            z_c, s_c = f.update(obs, state)
            z_r, s_r = ref.update(obs, state)
            assert rel_diff(z_c, z_r) <= REL_TOL and rel_diff(s_c, s_r) <= REL_TOL, label
            assert np.array_equal(s_c[:, 9:], s_r[:, 9:])  # the flag and the fix count exactly
            fixes = np.where(state[:, f.C_INIT] == 0.0, 0.0, state[:, f.C_FIXES])
            mass = f.mass0_kg * (1.0 - obs[:, OBS_PROPELLANT] / 100.0)
            dz_c, dz_r = f.thrust_response(obs, fixes, mass), ref.thrust_response(obs, fixes, mass)
            assert rel_diff(dz_c, dz_r) <= REL_TOL, label
            if n > 2:
                assert not dz_c[:2].any() and np.abs(dz_c[2:]).max() > 0.0  # fresh / threshold rows: none
            assert rel_diff(f.natural_accel(obs), ref.natural_accel(obs)) <= REL_TOL, label
            assert rel_diff(w.filtered_observation(obs, z_c), filtered_observation_numpy(w, obs, z_c)) <= REL_TOL


def test_station_accel_equals_numpy_for_every_force_model():
    rng = np.random.default_rng(5)
    obs = np.zeros((6, OBS_DIM))
    for sl in (OBS_SUN, OBS_MOON):
        v = rng.normal(size=(6, 3))
        obs[:, sl] = v / np.linalg.norm(v, axis=1, keepdims=True)
    cfg = GeoSKConfig()
    for name, fm in FORCE_MODEL_PRESETS.items():
        sa = StationAccel.build(fm, cfg.station_radius_m, spacecraft=cfg.spacecraft_model)
        got, ref = sa(obs), station_accel_numpy(sa, obs)
        assert rel_diff(got, ref) <= REL_TOL, name
        assert np.array_equal(sa(obs[2:3]), got[2:3])  # batch-independent
        # a non-contiguous view gives the same
        assert np.array_equal(sa(np.asfortranarray(obs)), got)


def test_out_of_span_step_time_and_non_contiguous_input():
    """An EME2000 thrust step past the frame table names the time (as station_basis does); non-contiguous inputs
    (a Fortran-order observation array, a column slice of a wider state) give the contiguous inputs' result."""
    cfg = env_config("pulse", "EME2000", "full")
    f = NavFilter(cfg)
    obs = real_observations("pulse", "EME2000")[5:7].copy()
    obs[:, OBS_PREV_ACTION] = [0.5, 0.0, 0.0]
    st = np.zeros((2, f.STATE_DIM))
    st[:, f.C_INIT] = 1.0
    st[:, f.C_FIXES] = [3.0, 60.0]  # 59 · 1 800 s = 106 200 s > 90 000 s
    with pytest.raises(ValueError, match=r"step time 106200.0 s is outside the episode \[0, 90000.0\] s"):
        f.update(obs, st)
    with pytest.raises(ValueError, match=r"step time 106200.0 s is outside the episode"):
        f.thrust_response(obs, st[:, f.C_FIXES], np.full(2, f.mass0_kg))
    st[1, f.C_FIXES] = 9.0
    z, s = f.update(obs, st)
    big = np.zeros((2, 30))
    big[:, 3:3 + f.STATE_DIM] = st
    z2, s2 = f.update(np.asfortranarray(obs), big[:, 3:3 + f.STATE_DIM])
    assert np.array_equal(z, z2) and np.array_equal(s, s2)
    w = NavFilteredPolicy(_Hold(cfg), cfg)
    with pytest.raises(ValueError, match=r"filtered_observation: needs observations \(N, 19\) and states"):
        w.filtered_observation(obs, z[:1])
    # the kernels read their columns unchecked: the Python side checks the shapes
    with pytest.raises(ValueError, match=r"thrust_response: needs .*got \(2, 19\), \(2,\) and \(1,\)"):
        f.thrust_response(obs, st[:, f.C_FIXES], np.full(1, f.mass0_kg))
    with pytest.raises(ValueError, match=r"StationAccel: observations must have shape \(N, >= 14\), got \(2, 12\)"):
        f._natural(obs[:, :12])
