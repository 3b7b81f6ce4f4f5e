"""Failure modes of GeoSK-v0 under misuse and hostile input (docs/reliability.md): each test fails on the code
before the fix (stated per test).

* no step beyond the episode's span: before reset, after the episode ended, two threads at once, vector rows;
* arithmetic edge cases: huge action / thrust-direction components, kernel failures as sentences;
* finite propellant: the thrust stops at the dry mass and the env says so.
"""
from __future__ import annotations

import math
import threading

import numpy as np
import pytest
from gymnasium.error import ResetNeeded

from geosk_env import engine as E
from geosk_env.dynamics import kernel as K
from geosk_env.dynamics.constants import G0_STANDARD
from geosk_env.dynamics.propagator import (SPACECRAFT_PRESETS, ForceModel, IntegratorSettings, Propagator,
                                           Spacecraft, ThrustArc)
from geosk_env.dynamics.station import StationPoint
from geosk_env.env import GeoSKEnv
from geosk_env.vector import GeoSKVectorEnv

DT = 1800.0
FIVE_STEPS_DAYS = 5 * DT / 86400.0
FAST = dict(force_model="two-body", episode_days=FIVE_STEPS_DAYS)  # the guards do not depend on the forces


# ---------------------------------------------------------------------------------------------------------
# item 5: no step beyond the episode's span
# ---------------------------------------------------------------------------------------------------------
def test_step_before_reset_says_so():
    """Before: ZeroDivisionError from the rocket equation on a zero mass."""
    env = GeoSKEnv(**FAST)
    with pytest.raises(ResetNeeded, match=r"before reset\(\)"):
        env.step(np.zeros(3, np.float32))


@pytest.mark.parametrize("terminate", [False, True])
def test_step_after_the_episode_ended_raises(terminate):
    """Before: the episode went on past truncation, extrapolating the ephemeris and frame tables."""
    kw = dict(FAST, terminate_on_exit=terminate)
    if terminate:  # start 100 km along-track: outside the ±0.1° window, so the first step terminates
        kw.update(injection="offset", injection_offset=(0.0, 1e5, 0.0, 0.0, 0.0, 0.0))
    env = GeoSKEnv(**kw)
    env.reset(seed=0)
    done = False
    n = 0
    while not done:
        _, _, term, trunc, _ = env.step(np.zeros(3, np.float32))
        done = term or trunc
        n += 1
    assert term == terminate and n == (1 if terminate else 5)
    with pytest.raises(ResetNeeded, match="terminated: left the window" if terminate else "truncated after 5 steps"):
        env.step(np.zeros(3, np.float32))
    env.reset(seed=1)  # a reset makes it steppable again
    env.step(np.zeros(3, np.float32))


def test_vector_step_before_reset_raises():
    venv = GeoSKVectorEnv(num_envs=2, parallel=False, **FAST)
    with pytest.raises(ResetNeeded, match=r"before reset\(\)"):
        venv.step(np.zeros((2, 3), np.float32))


def test_vector_env_stepped_from_two_threads_raises():
    """Before: both steps ran on the same state arrays (the kernel releases the GIL) and silently diverged."""
    venv = GeoSKVectorEnv(num_envs=2, parallel=False, **FAST)
    venv.reset(seed=0)
    inside, release = threading.Event(), threading.Event()
    orig = venv.engine._run_kernel

    def slow_kernel(a, sl):  # hold the first step inside the kernel until the second one has been tried
        inside.set()
        release.wait(60.0)
        orig(a, sl)

    venv.engine._run_kernel = slow_kernel
    first: list = []
    t = threading.Thread(target=lambda: first.append(venv.step(np.zeros((2, 3), np.float32))))
    t.start()
    assert inside.wait(60.0)
    try:
        with pytest.raises(RuntimeError, match="another thread"):
            venv.step(np.zeros((2, 3), np.float32))
        with pytest.raises(RuntimeError, match="another thread"):
            venv.reset(seed=1)
    finally:
        release.set()
        t.join(60.0)
    assert len(first) == 1  # the first step completed normally
    venv.engine._run_kernel = orig
    venv.step(np.zeros((2, 3), np.float32))  # and the env is usable afterwards


@pytest.mark.parametrize("mode", ["NextStep", "SameStep"])
def test_vector_rows_never_step_beyond_their_span(mode):
    """Every satellite the kernel integrates ends its step inside its episode (start + max_steps·Δt).

    Before: in NextStep mode a row that had truncated was integrated one more step (beyond its span) and then
    reset, the result thrown away.
    """
    n = 3
    venv = GeoSKVectorEnv(num_envs=n, parallel=False, autoreset_mode=mode, max_episode_steps=4,
                          **dict(FAST, episode_days=4 * DT / 86400.0))
    eng = venv.engine
    orig = eng._run_kernel
    stepped_ends: list[float] = []

    def checked(a, sl):
        st = eng.state[sl]
        skip = st[:, E.S_SKIP] != 0.0 if hasattr(E, "S_SKIP") else np.zeros(len(st), bool)
        for row in st[~skip]:
            end = row[E.S_T_START] + eng.max_steps * eng.dt
            assert row[E.S_T] + eng.dt <= end + 1e-6, "a satellite is stepped beyond its episode"
            stepped_ends.append(row[E.S_T] + eng.dt)
        orig(a, sl)

    eng._run_kernel = checked
    venv.reset(seed=3)
    n_trunc = 0
    for _ in range(13):
        _, _, term, trunc, _ = venv.step(np.zeros((n, 3), np.float32))
        n_trunc += int(trunc.sum())
        assert not term.any()
    assert n_trunc >= 2 * n and stepped_ends


# ---------------------------------------------------------------------------------------------------------
# item 6: arithmetic edge cases
# ---------------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("huge, unit", [
    ([1e300, 1e300, 0.0], [1.0, 1.0, 0.0]),
    ([0.0, -1e200, 0.0], [0.0, -1.0, 0.0]),
    ([1e-200, 0.0, 0.0], [1e-200, 0.0, 0.0]),  # tiny: no thrust (|a| ≤ 1e-9), as for any small action
])
@pytest.mark.parametrize("mode", ["throttle", "pulse"])
def test_huge_action_components_thrust_as_their_direction(huge, unit, mode):
    """Before: |a| overflowed to inf, so the direction became 0/inf = 0: propellant burned, no thrust."""
    states = []
    for a in (huge, unit):
        env = GeoSKEnv(action_mode=mode, **FAST)
        env.reset(seed=0)
        _, _, _, _, info = env.step(np.array(a))
        states.append(info)
    h, u = states
    assert h["dv_mps"] == u["dv_mps"] and h["mass_kg"] == u["mass_kg"]
    assert np.array_equal(h["r_eme2000_m"], u["r_eme2000_m"]) and np.array_equal(h["v_eme2000_mps"], u["v_eme2000_mps"])


@pytest.mark.parametrize("direction, unit", [
    ((1e200, 0.0, 0.0), (1.0, 0.0, 0.0)),
    ((1e300, 1e300, 0.0), (math.sqrt(0.5), math.sqrt(0.5), 0.0)),
    ((0.0, 0.0, -1e-200), (0.0, 0.0, -1.0)),
])
def test_huge_and_tiny_thrust_directions_normalize(direction, unit):
    """Before: (1e200, 0, 0) became (0, 0, 0) (thrust along nothing); (0, 0, -1e-200) was refused as zero."""
    arc = ThrustArc(0.0, 10.0, 0.075, "RSW", direction)
    assert np.allclose(arc.direction, unit, rtol=0, atol=1e-15)
    assert math.isclose(np.linalg.norm(arc.direction), 1.0, rel_tol=1e-15)


def test_every_kernel_status_has_a_message():
    codes = [getattr(K, n) for n in dir(K) if n.startswith("ERR_")]
    assert codes and set(codes) == set(K.STATUS_MESSAGES)
    for c in codes:
        assert f"(kernel status {c})" in K.status_message(c)
    assert K.status_message(K.OK) == "ok"


def test_env_integrator_failure_is_a_sentence():
    """Before: 'propagation failed for satellite 0 near t = 0.0 s (kernel status 1)'."""
    env = GeoSKEnv(integrator={"max_steps": 1}, episode_days=FIVE_STEPS_DAYS)
    env.reset(seed=0)
    with pytest.raises(RuntimeError, match=r"step limit \(integrator max_steps\).*\(kernel status 1\)"):
        env.step(np.zeros(3, np.float32))


def test_start_falling_into_the_earth_is_explained():
    """A state at rest 7 000 km from the centre falls through it: the message says so, not only a number."""
    prop = Propagator("2024-03-21T12:00:00Z", (0.0, 3600.0), ForceModel(degree=0, order=0, bodies=(), srp=False))
    with pytest.raises(RuntimeError, match="Earth"):
        prop.propagate([7.0e6, 0.0, 0.0], [0.0, 0.0, 0.0], 4500.0, np.array([0.0, 3600.0]))


# ---------------------------------------------------------------------------------------------------------
# item 7: finite propellant
# ---------------------------------------------------------------------------------------------------------
def _year_of_full_thrust_kg(sc: Spacecraft) -> float:
    """Propellant of a year of continuous full thrust (rocket equation with ΔV = F/m0 · 1 yr as an upper bound)."""
    return sc.mass_flow_kgps * 365.25 * 86400.0


def test_preset_loads_are_documented_and_large_enough():
    """The loads are the 15-year figures of propagator.py's comment; for Next-ETS no one-year run can reach it."""
    life_dv = 15 * 75.0
    for name, sc in SPACECRAFT_PRESETS.items():
        need = sc.mass_kg * (1.0 - math.exp(-life_dv / (sc.isp_s * G0_STANDARD)))
        assert need <= sc.propellant_kg <= 1.1 * need, name
        assert 0.0 < sc.dry_mass_kg < sc.mass_kg
    assert SPACECRAFT_PRESETS["next-ets"].propellant_kg > _year_of_full_thrust_kg(SPACECRAFT_PRESETS["next-ets"])


def test_bad_propellant_load_is_refused():
    with pytest.raises(ValueError, match="propellant_kg.*below mass_kg"):
        Spacecraft(mass_kg=100.0, propellant_kg=100.0)
    with pytest.raises(ValueError, match="propellant_kg"):
        Spacecraft(propellant_kg=-1.0)


TINY = {"mass_kg": 4500.0, "area_m2": 100.0, "cr": 1.3, "thrust_n": 0.075, "isp_s": 1544.0, "propellant_kg": 0.005}


def test_thrust_stops_at_the_dry_mass_and_the_episode_terminates():
    """5 g of propellant at full thrust lasts 0.005/ṁ = 1 010 s of the 1 800 s step. Before: no propellant_kg."""
    sc = Spacecraft(**TINY)
    env = GeoSKEnv(spacecraft=TINY, force_model="two-body", terminate_on_exit=False, injection="none",
                   episode_days=FIVE_STEPS_DAYS)
    _, info0 = env.reset(seed=0)
    _, reward, term, trunc, info = env.step(np.array([0.0, 1.0, 0.0]))
    assert info["mass_kg"] == sc.dry_mass_kg  # exactly: the kernel never lets the mass below it
    assert info["propellant_remaining_kg"] == 0.0 and info["propellant_exhausted"]
    assert term and not trunc
    assert info["reward_terms"]["exit"] == 0.0  # running dry is not a window exit
    assert info["dv_mps"] == pytest.approx(sc.isp_s * G0_STANDARD * math.log(sc.mass_kg / sc.dry_mass_kg), rel=1e-12)
    # the same as the propagator with an explicit arc that ends when the tank is empty
    t_burn = sc.propellant_kg / sc.mass_flow_kgps
    assert 1000.0 < t_burn < DT
    big = Spacecraft(**dict(TINY, propellant_kg=1000.0))
    prop = Propagator(env.config.epoch, (0.0, DT), ForceModel(degree=0, order=0, bodies=(), srp=False), big,
                      IntegratorSettings())
    ref = prop.propagate(info0["r_eme2000_m"], info0["v_eme2000_mps"], 4500.0, np.array([0.0, DT]),
                         [ThrustArc(0.0, t_burn, sc.thrust_n, "RSW", (0.0, 1.0, 0.0))])
    assert np.abs(ref.r_eme2000_m[-1] - info["r_eme2000_m"]).max() < 1e-6  # m
    assert ref.mass_kg[-1] == pytest.approx(sc.dry_mass_kg, abs=1e-12)
    with pytest.raises(ResetNeeded, match="propellant exhausted"):
        env.step(np.zeros(3))


def test_vector_env_reports_exhaustion_per_row():
    venv = GeoSKVectorEnv(num_envs=2, parallel=False, spacecraft=TINY, force_model="two-body", injection="none",
                          terminate_on_exit=False, episode_days=FIVE_STEPS_DAYS)
    venv.reset(seed=0)
    _, _, term, _, info = venv.step(np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 0.0]]))
    assert list(info["propellant_exhausted"]) == [True, False] and list(term) == [True, False]


def test_propagator_never_burns_below_the_dry_mass():
    sc = Spacecraft(**TINY)
    prop = Propagator("2024-03-21T12:00:00Z", (0.0, DT), ForceModel(degree=0, order=0, bodies=(), srp=False), sc)
    r0, v0 = StationPoint().state_eme2000(prop.epoch, 0.0)
    t = np.linspace(0.0, DT, 10)
    traj = prop.propagate(r0, v0, sc.mass_kg, t, [ThrustArc(0.0, DT, sc.thrust_n, "EME2000", (1.0, 0.0, 0.0))])
    assert traj.mass_kg.min() >= sc.dry_mass_kg - 1e-12
    assert traj.mass_kg[-1] == sc.dry_mass_kg
    with pytest.raises(ValueError, match="below the dry mass"):
        prop.propagate(r0, v0, sc.dry_mass_kg - 1.0, t, [ThrustArc(0.0, DT, sc.thrust_n, "EME2000", (1, 0, 0))])


def test_batched_thread_count_follows_geosk_num_threads(monkeypatch):
    from geosk_env.vector import default_threads

    monkeypatch.setenv("GEOSK_NUM_THREADS", "3")
    assert default_threads() == 3
    for bad in ("0", "-2", "two"):
        monkeypatch.setenv("GEOSK_NUM_THREADS", bad)
        with pytest.raises(ValueError, match="GEOSK_NUM_THREADS"):
            default_threads()
    monkeypatch.delenv("GEOSK_NUM_THREADS")
    assert default_threads() >= 1


def test_envs_pickle_and_deepcopy_and_step_on_as_the_original():
    """The thread guard (a lock) and the thread pool are left out of the pickled state and made anew: a copy taken
    mid-episode steps on bit for bit as the original, single and batched."""
    import copy
    import pickle

    env = GeoSKEnv(episode_days=1.0)
    env.reset(seed=3)
    env.step(np.array([0.1, 0.2, 0.3], dtype=np.float32))
    copies = [pickle.loads(pickle.dumps(env)), copy.deepcopy(env)]
    a = np.array([0.3, 0.0, -0.1], dtype=np.float32)
    ref = env.step(a)
    for c in copies:
        got = c.step(a)
        assert np.array_equal(got[0], ref[0]) and got[1] == ref[1]
        assert got[4]["dv_total_mps"] == ref[4]["dv_total_mps"]
    vec = GeoSKVectorEnv(num_envs=8, episode_days=1.0)  # 8 satellites: the threaded path, with its pool
    vec.reset(seed=1)
    twin = pickle.loads(pickle.dumps(vec))
    acts = np.full((8, 3), 0.2, dtype=np.float32)
    assert np.array_equal(vec.step(acts)[0], twin.step(acts)[0])
