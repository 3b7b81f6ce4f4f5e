"""Property-based fuzzing (Hypothesis) of every user-facing input: env construction (GeoSKConfig keys and values,
``gym.make`` keyword arguments), actions (shapes, dtypes, NaN/inf/huge components; both action modes and frames;
the single and the batched env), thrust schedules and the command lines (``python -m geosk_env.propagate``,
``evaluate.py``, ``train.py``, called in-process through their ``main(argv)``).

The properties: every input either works or raises the documented error type with a non-empty message
(ValueError for bad values, also TypeError/FileNotFoundError where documented; exit status 2 with a message for the
command lines); what works yields no NaN/inf in observations, rewards or ``info``, and observations inside the
declared ``observation_space``.

Budget: the default profile ``ci`` runs a few examples per property (the whole file in well under 60 s on the
2-core CI machine, derandomized so CI is reproducible); ``GEOSK_FUZZ=long`` selects the profile ``long``
(many more, randomized examples; minutes), e.g.::

    GEOSK_FUZZ=long python -m pytest -q tests/test_fuzz.py

Episodes are short and the force model cheap (two-body/J2/Sun-Moon) wherever the property does not need the full
one: these tests check the input handling and the numerical hygiene, not the physics (the physics tests do that).
"""
from __future__ import annotations

import contextlib
import io
import math
import numbers
import os
import tempfile
from functools import lru_cache
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import yaml
from gymnasium.error import ResetNeeded
from hypothesis import HealthCheck, assume, event, example, given, settings
from hypothesis import strategies as st

import geosk_env  # noqa: F401  (registers GeoSK-v0)
from geosk_env.config import GeoSKConfig
from geosk_env.env import GeoSKEnv
from geosk_env.dynamics.propagator import THRUST_SCHEDULE_HEADER, read_thrust_schedule
from geosk_env.observe import OBS_HIGH, OBS_LOW
from geosk_env.vector import GeoSKVectorEnv

# --------------------------------------------------------------------------------------------------------------
# profiles
# --------------------------------------------------------------------------------------------------------------
_COMMON = dict(deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large,
                                                     HealthCheck.filter_too_much], print_blob=True)
settings.register_profile("ci", max_examples=12, derandomize=True, database=None, **_COMMON)
settings.register_profile("long", max_examples=400, **_COMMON)
PROFILE = os.environ.get("GEOSK_FUZZ", "ci").strip().lower() or "ci"
if PROFILE not in ("ci", "long"):
    raise ValueError(f"GEOSK_FUZZ must be 'ci' or 'long', got {PROFILE!r}")
FUZZ = settings.get_profile(PROFILE)


def scaled(n: int):
    """A settings decorator with ``n`` examples in the ci profile (the long profile keeps its own count)."""
    return settings(FUZZ, max_examples=n) if PROFILE == "ci" else settings(FUZZ)


# --------------------------------------------------------------------------------------------------------------
# helpers
# --------------------------------------------------------------------------------------------------------------
def assert_finite_tree(x, where: str = "info") -> None:
    """Every number in a (nested) dict / array / scalar is finite (bools and strings are skipped)."""
    if isinstance(x, dict):
        for k, v in x.items():
            assert_finite_tree(v, f"{where}[{k!r}]")
        return
    if isinstance(x, (str, bytes, bool, np.bool_)) or x is None:
        return
    a = np.asarray(x)
    if a.dtype.kind in "fciu":
        assert np.all(np.isfinite(a)), f"non-finite value in {where}: {a}"


def assert_obs_ok(space, obs) -> None:
    assert obs.dtype == np.float32 and obs.shape == space.shape, (obs.dtype, obs.shape)
    assert np.all(np.isfinite(obs)), f"non-finite observation {obs}"
    assert space.contains(obs), f"observation outside the declared space: {obs} (low {space.low}, high {space.high})"


def assert_message(exc: BaseException) -> None:
    assert str(exc).strip(), f"{type(exc).__name__} without a message"


# hostile values of any type, for keys that expect something else
HOSTILE = st.one_of(
    st.none(), st.booleans(), st.integers(-10**30, 10**30),
    st.floats(allow_nan=True, allow_infinity=True), st.sampled_from([math.nan, math.inf, -math.inf, 1e308, -0.0,
                                                                    5e-324, 1e-300]),
    st.text(max_size=6), st.sampled_from(["1e3", "nan", "inf", "", "full", "RSW", "2024-13-01T00:00:00Z"]),
    st.lists(st.floats(allow_nan=True, allow_infinity=True), max_size=7), st.dictionaries(st.text(max_size=4),
                                                                                         st.integers(), max_size=2),
)

NESTED_KEYS = {
    "window": ("lon_halfwidth_deg", "lat_halfwidth_deg", "radial_halfwidth_m"),
    "gps_noise": ("radial_m", "along_m", "cross_m", "radial_mps", "along_mps", "cross_mps"),
    "reward": ("alive", "dv_weight", "deviation_weight", "outside_weight", "exit_penalty", "deviation_free",
               "lon_factor", "band", "band_weight"),
    "integrator": ("rtol", "atol_position_m", "atol_velocity_mps", "atol_mass_kg", "max_step_s", "max_steps"),
    "spacecraft": ("mass_kg", "area_m2", "cr", "thrust_n", "isp_s", "propellant_kg"),
    "force_model": ("degree", "order", "bodies", "srp", "shadow", "gravity_file", "hold_planets",
                    "gravity_truncation"),
}
TOP_KEYS = tuple(f for f in GeoSKConfig.__dataclass_fields__)


@st.composite
def hostile_config_dicts(draw):
    """A GeoSKConfig mapping: some keys (occasionally unknown ones), each with a hostile or a nested value."""
    keys = draw(st.lists(st.sampled_from(TOP_KEYS + ("bogus_key",)), min_size=1, max_size=4, unique=True))
    d = {}
    for k in keys:
        if k in NESTED_KEYS and draw(st.booleans()):
            sub = draw(st.lists(st.sampled_from(NESTED_KEYS[k] + ("bogus",)), min_size=1, max_size=3, unique=True))
            d[k] = {s: draw(HOSTILE) for s in sub}
        else:
            d[k] = draw(HOSTILE)
    return d


# --------------------------------------------------------------------------------------------------------------
# env construction
# --------------------------------------------------------------------------------------------------------------
@scaled(150)
@given(hostile_config_dicts())
# bugs this test found (each was a TypeError/OverflowError or silently accepted before): regression examples
@example({"force_model": {"bodies": None}})
@example({"injection_offset": None})
@example({"integrator": {"rtol": None}})
@example({"integrator": {"max_steps": math.inf}})
@example({"integrator": {"max_steps": 2.5}})
@example({"force_model": {"gravity_file": math.inf}})
@example({"station_radius_m": 1.3e154})
def test_config_either_valid_or_value_error(d):
    """Any mapping of keys → values either builds a GeoSKConfig or raises ValueError with a message (never a
    TypeError/OverflowError from deep inside, never a NaN accepted)."""
    try:
        cfg = GeoSKConfig.from_dict(d)
    except ValueError as exc:
        event("refused")
        assert_message(exc)
        return
    event("accepted")
    # accepted: every number in the resolved config is finite, and it survives a round trip through to_dict
    assert_finite_tree({k: v for k, v in cfg.to_dict().items() if k != "epoch"}, "config")
    again = GeoSKConfig.from_dict(cfg.to_dict())
    assert again.to_dict() == cfg.to_dict()


@scaled(60)
@given(st.sampled_from(sorted(NESTED_KEYS)).flatmap(lambda sec: st.tuples(st.just(sec), st.dictionaries(
    st.sampled_from(NESTED_KEYS[sec]), HOSTILE, min_size=1, max_size=2))))
def test_nested_config_keys_value_error(case):
    """Each nested section (window, gps_noise, reward, integrator, spacecraft, force_model) with hostile values of
    its own keys: ValueError with a message, or an accepted config whose numbers are finite."""
    sec, sub = case
    try:
        cfg = GeoSKConfig.from_dict({sec: sub})
    except ValueError as exc:
        assert_message(exc)
        return
    assert_finite_tree({k: v for k, v in cfg.to_dict().items() if k != "epoch"}, "config")


EPOCHS = st.builds(lambda y, mo, d, h, mi, s: f"{y:04d}-{mo:02d}-{d:02d}T{h:02d}:{mi:02d}:{s:02d}Z",
                   st.integers(1995, 2035), st.integers(1, 12), st.integers(1, 28), st.integers(0, 23),
                   st.integers(0, 59), st.integers(0, 59))


@st.composite
def env_kwargs(draw):
    """``gym.make`` keyword arguments over the documented ranges, at their edges too, in the cheap regime
    (short episodes; the full force model only sometimes)."""
    episode_days = draw(st.floats(0.02, 0.3))
    kw = dict(
        station_lon_deg=draw(st.floats(-720.0, 720.0)),
        station_lat_deg=draw(st.one_of(st.floats(-90.0, 90.0), st.sampled_from([-90.0, 90.0, 0.0]))),
        station_radius_m=draw(st.one_of(st.just(42165750.0), st.floats(6.6e6, 2e8))),
        geostationary=draw(st.sampled_from([False, False, True])),  # mostly off: the whole documented range flies
        epoch=draw(EPOCHS),
        epoch_range_days=draw(st.sampled_from([0.0, 0.01, 3.0])),
        episode_days=episode_days,
        control_interval_s=draw(st.floats(1.0, min(7200.0, episode_days * 86400.0))),
        spacecraft=draw(st.one_of(st.sampled_from(["next-ets", "eutelsat-115wb"]), st.fixed_dictionaries(dict(
            mass_kg=st.floats(1.0, 1e4), area_m2=st.floats(1e-3, 1e3), cr=st.floats(0.1, 2.0),
            thrust_n=st.floats(1e-6, 10.0), isp_s=st.floats(50.0, 1e4), propellant_kg=st.just(0.5))))),
        force_model=draw(st.sampled_from(["two-body", "j2", "sun-moon", "two-body", "j2", "full"])),
        window=dict(lon_halfwidth_deg=draw(st.floats(1e-4, 30.0)), lat_halfwidth_deg=draw(st.floats(1e-4, 30.0)),
                    radial_halfwidth_m=draw(st.one_of(st.none(), st.floats(1.0, 1e7)))),
        gps_noise={k: draw(st.one_of(st.just(0.0), st.floats(0.0, 1e4))) for k in NESTED_KEYS["gps_noise"]},
        injection=draw(st.sampled_from(["gps", "none", "offset"])),
        injection_offset=tuple(draw(st.floats(-1e5, 1e5)) for _ in range(6)),
        action_mode=draw(st.sampled_from(["throttle", "pulse"])),
        action_frame=draw(st.sampled_from(["RSW", "EME2000"])),
        reward={k: draw(st.floats(0.0, 1e3)) for k in NESTED_KEYS["reward"] if k not in ("deviation_free", "band")}
        | {"deviation_free": draw(st.floats(0.0, 0.999)), "band": draw(st.floats(0.001, 1.0))},
        terminate_on_exit=draw(st.booleans()),
    )
    # a random subset: the rest keep their defaults
    keep = draw(st.lists(st.sampled_from(sorted(kw)), unique=True, max_size=len(kw)))
    return {k: kw[k] for k in keep} | {"episode_days": kw["episode_days"], "control_interval_s": kw["control_interval_s"],
                                        "force_model": kw["force_model"]}


ACTIONS3 = st.lists(st.one_of(st.floats(-2.0, 2.0), st.sampled_from([0.0, 1.0, -1.0, 1e300, -1e300, 5e-324])),
                    min_size=3, max_size=3).map(np.array)


def run_episode(env, actions, seed) -> None:
    """Reset, then step through ``actions`` (resetting at episode ends), checking every output."""
    obs, info = env.reset(seed=seed)
    assert_obs_ok(env.observation_space, obs)
    assert_finite_tree(info)
    for a in actions:
        try:
            obs, r, term, trunc, info = env.step(a)
        except RuntimeError as exc:
            event("propagation failed")  # a propagation failure (e.g. an orbit that falls into the Earth) is explained
            assert "propagation failed" in str(exc), exc
            return
        assert_obs_ok(env.observation_space, obs)
        assert math.isfinite(r), r
        assert_finite_tree(info)
        assert np.isclose(sum(info["reward_terms"].values()), r, rtol=1e-12, atol=1e-12)
        if term or trunc:
            with pytest.raises(ResetNeeded):
                env.step(a)
            obs, info = env.reset()
            assert_obs_ok(env.observation_space, obs)


@scaled(30)
@given(env_kwargs(), st.lists(ACTIONS3, min_size=1, max_size=6), st.integers(0, 2**32 - 1))
# a velocity GPS sigma of 8.6 km/s put obs[3] outside the declared ±1e4 (the deviations now saturate there)
@example({"gps_noise": {"radial_m": 0.0, "along_m": 0.0, "cross_m": 0.0, "radial_mps": 8617.0, "along_mps": 0.0,
                        "cross_mps": 0.0}, "episode_days": 0.25, "control_interval_s": 1.0, "force_model": "two-body"},
         [np.zeros(3)], 0)
def test_gym_make_kwargs_work_or_value_error(kw, actions, seed):
    """Any documented keyword argument in its documented range builds a working env (finite, in-space
    observations, finite rewards and info over a short episode) or a ValueError naming the problem."""
    try:
        env = gym.make("GeoSK-v0", **kw)
    except ValueError as exc:
        event("refused")
        assert_message(exc)
        return
    event("built")
    try:
        run_episode(env, actions, seed)
    finally:
        env.close()


@scaled(60)
@given(st.dictionaries(st.sampled_from(TOP_KEYS + ("bogus_key", "render_mode")), HOSTILE, min_size=1, max_size=3))
@example({"station_radius_m": 1.3e154})  # was accepted: r² overflowed, NaN observations, inf radial error
@example({"render_mode": False})
def test_gym_make_hostile_kwargs(kw):
    """Hostile keyword values never get past construction silently: ValueError with a message, or a working env."""
    try:
        cfg_kw = {k: v for k, v in kw.items() if k != "render_mode"}
        GeoSKConfig().with_overrides(**cfg_kw)  # the cheap check first: most examples fail here
    except ValueError as exc:
        assert_message(exc)
        return
    # the overrides were accepted: the env is built with a short episode in the cheap regime
    kw = dict(kw, episode_days=0.05, control_interval_s=1800.0, force_model="two-body", epoch_range_days=0.0)
    try:
        # GeoSKEnv itself: gym.make handles render_mode before the env sees it (gymnasium 1.x raises an
        # AttributeError for render_mode=False, in its own code)
        env = GeoSKEnv(**kw)
    except ValueError as exc:
        assert_message(exc)
        return
    run_episode(env, [np.array([0.5, 0.5, 0.0])], 0)


# --------------------------------------------------------------------------------------------------------------
# actions
# --------------------------------------------------------------------------------------------------------------
MODES_FRAMES = [(m, f) for m in ("throttle", "pulse") for f in ("RSW", "EME2000")]


@lru_cache(maxsize=None)
def _env(mode: str, frame: str):
    # a 6-hour episode, two-body: cheap; terminate_on_exit False so that a wild action keeps stepping
    return gym.make("GeoSK-v0", action_mode=mode, action_frame=frame, episode_days=0.25, force_model="two-body",
                    terminate_on_exit=False)


DTYPES = ["float64", "float32", "float16", "int64", "int8", "uint8", "bool", "complex128", "object", "U3"]
SPECIALS = [math.nan, math.inf, -math.inf, 1e300, -1e300, 1e200, 5e-324, 1e-200, 0.0, -0.0, 1.0, 65504.0]


@st.composite
def any_actions(draw):
    """Actions of any shape and dtype; values from a wide float range and the special values."""
    shape = draw(st.sampled_from([(3,), (3,), (3,), (1, 3), (3, 1), (2,), (4,), (), (0,), (2, 3)]))
    dtype = draw(st.sampled_from(DTYPES))
    n = int(np.prod(shape)) if shape else 1
    vals = draw(st.lists(st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.sampled_from(SPECIALS)),
                         min_size=n, max_size=n))
    if dtype == "U3":
        return np.array([str(v)[:3] for v in vals], dtype="U3").reshape(shape)
    if dtype == "object":
        return np.array(vals, dtype=object).reshape(shape)
    with np.errstate(all="ignore"):
        if dtype in ("int64", "int8", "uint8"):
            vals = [0 if not math.isfinite(v) else max(-100, min(100, int(v))) for v in vals]
        kind = draw(st.sampled_from(["array", "list", "tuple"]))
        arr = np.array(vals).astype(dtype).reshape(shape)
    return arr if kind == "array" or arr.ndim != 1 else (arr.tolist() if kind == "list" else tuple(arr.tolist()))


def _is_valid_action(a) -> bool:
    try:
        x = np.asarray(a)
    except Exception:
        return False
    if x.shape != (3,):
        return False
    if x.dtype.kind == "O":  # an object array of Python/NumPy real numbers is accepted
        if not all(isinstance(v, numbers.Real) for v in x.flat):
            return False
    elif x.dtype.kind not in "biuf":  # complex, strings: refused (np.asarray(..., float) would drop/parse them)
        return False
    return bool(np.all(np.isfinite(x.astype(float))))


@pytest.mark.parametrize("mode,frame", MODES_FRAMES)
@scaled(25)
@given(actions=st.lists(any_actions(), min_size=1, max_size=5), seed=st.integers(0, 1000))
@example(actions=[np.array([0.5j, 0.0, 0.0])], seed=0)  # complex: the imaginary part was dropped with a warning
@example(actions=[np.array(["1", "0", "0"])], seed=0)  # strings were parsed as numbers
def test_actions_work_or_value_error(mode, frame, actions, seed):
    """Any action: a 3-vector of finite numbers (any real dtype, any size: norm-clipped) steps; anything else
    (NaN/inf, wrong shape, strings, complex) raises ValueError/TypeError with a message and changes nothing."""
    env = _env(mode, frame)
    env.reset(seed=seed)
    for a in actions:
        before = env.unwrapped.engine.state.copy()
        if not _is_valid_action(a):
            with pytest.raises((ValueError, TypeError)) as ei:
                env.step(a)
            assert_message(ei.value)
            assert np.array_equal(env.unwrapped.engine.state, before, equal_nan=True), "a refused action changed the state"
            continue
        obs, r, term, trunc, info = env.step(a)
        assert_obs_ok(env.observation_space, obs)
        assert math.isfinite(r)
        assert_finite_tree(info)
        # the action seen in the observation is the norm-clipped one, and the thrust follows it
        x = np.asarray(a, dtype=float)
        nrm = float(np.linalg.norm(x / max(np.max(np.abs(x)), 1e-300))) * max(np.max(np.abs(x)), 1e-300)
        level = min(nrm, 1.0)
        dt = env.unwrapped.config.control_interval_s
        expect_on = (dt if mode == "throttle" else level * dt) if level > 1e-9 else 0.0
        if mode == "pulse" and level > 1e-9:
            expect_on = max(expect_on, 1e-3)
        assert np.isclose(info["thrust_on_time_s"], expect_on, rtol=1e-9, atol=1.1e-3), (a, info["thrust_on_time_s"])
        if term or trunc:
            env.reset(seed=seed)


@scaled(15)
@given(st.lists(st.lists(ACTIONS3, min_size=4, max_size=4).map(np.array), min_size=1, max_size=4),
       st.sampled_from(["NextStep", "SameStep"]), st.integers(0, 100))
def test_vector_env_actions(batches, autoreset, seed):
    """The batched env: finite (4, 3) actions step with finite, in-space outputs; a NaN anywhere is refused."""
    env = _vec(autoreset)
    obs, info = env.reset(seed=seed)
    assert all(env.single_observation_space.contains(o) for o in obs)
    for a in batches:
        bad = a.copy()
        bad[seed % 4, seed % 3] = math.nan
        with pytest.raises(ValueError, match="non-finite"):
            env.step(bad)
        obs, r, term, trunc, info = env.step(a)
        assert np.all(np.isfinite(obs)) and all(env.single_observation_space.contains(o) for o in obs), obs
        assert np.all(np.isfinite(r))
        assert_finite_tree({k: v for k, v in info.items() if not k.startswith("_")})


@lru_cache(maxsize=None)
def _vec(autoreset: str):
    # 0.05 days = 3 steps of 1800 s: the autoreset paths are exercised
    return GeoSKVectorEnv(num_envs=4, autoreset_mode=autoreset, episode_days=0.05, force_model="two-body",
                          parallel=False)


# --------------------------------------------------------------------------------------------------------------
# thrust schedules
# --------------------------------------------------------------------------------------------------------------
CELLS = st.one_of(st.floats(allow_nan=True, allow_infinity=True).map(repr), st.integers(-10**6, 10**6).map(str),
                  st.sampled_from(["RSW", "EME2000", "rsw", " eme2000 ", "LVLH", "", "nan", "inf", "1e400", "x",
                                   "0", "1e200", "-1e200", "5e-324"]))


@st.composite
def schedule_texts(draw):
    header = draw(st.one_of(st.just(",".join(THRUST_SCHEDULE_HEADER)), st.just(""),
                            st.just("start_s,end_s,thrust_N"), st.text(max_size=10)))
    rows = []
    for _ in range(draw(st.integers(0, 4))):
        if draw(st.booleans()):  # a plausible row: increasing times in the short span, a finite direction
            t0 = draw(st.floats(0.0, 3000.0))
            rows.append(",".join([repr(t0), repr(t0 + draw(st.floats(1.0, 600.0))), repr(draw(st.floats(1e-4, 1.0))),
                                  draw(st.sampled_from(["RSW", "EME2000"])),
                                  *[repr(draw(st.one_of(st.floats(-1e300, 1e300), st.just(0.0)))) for _ in range(3)]]))
        else:
            rows.append(",".join(draw(st.lists(CELLS, min_size=0, max_size=8))))
    return "\n".join([header] + rows) + "\n"


@lru_cache(maxsize=None)
def _cheap_propagator():
    from geosk_env.dynamics.propagator import FORCE_MODEL_PRESETS, Propagator, Spacecraft

    # a small spacecraft (fast mass flow) so that long schedules can run out of propellant
    sc = Spacecraft(mass_kg=10.0, area_m2=1.0, cr=1.3, thrust_n=0.075, isp_s=300.0, propellant_kg=0.01)
    return Propagator("2024-03-21T12:00:00Z", (0.0, 3600.0), FORCE_MODEL_PRESETS["two-body"], sc), sc


@scaled(60)
@given(schedule_texts())
# an arc starting 1e-127 s (anything below ~1e-10 s) after the start made the kernel fail (step size collapsed)
@example("start_s,end_s,thrust_N,frame,d1,d2,d3\n1.3746738046082567e-127,1.0,1.0,RSW,0.0,0.0,1.0\n")
def test_thrust_schedule_read_or_value_error(text):
    """A schedule CSV either reads into sorted, non-overlapping arcs with unit directions, or raises ValueError
    naming the file; a read schedule propagates (two-body, 1 h) to finite states with the mass never below the dry
    mass and never rising."""
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "sched.csv"
        path.write_text(text)
        try:
            arcs = read_thrust_schedule(path)
        except ValueError as exc:
            event("refused")
            assert str(path) in str(exc) or "overlap" in str(exc), exc
            return
    for a, b in zip(arcs, arcs[1:]):
        assert a.start_s <= b.start_s and a.end_s <= b.start_s
    for a in arcs:
        assert math.isfinite(a.start_s) and a.end_s > a.start_s and a.thrust_n > 0
        assert np.isclose(np.linalg.norm(a.direction), 1.0, rtol=1e-12)
    arcs = [a for a in arcs if a.start_s < 3600.0]
    prop, sc = _cheap_propagator()
    from geosk_env.dynamics.station import StationPoint

    r0, v0 = StationPoint(143.0, 0.0, 42165750.0).state_eme2000(prop.epoch, 0.0)
    traj = prop.propagate(r0, v0, sc.mass_kg, np.linspace(0.0, 3600.0, 7), arcs)
    assert np.all(np.isfinite(traj.r_eme2000_m)) and np.all(np.isfinite(traj.v_eme2000_mps))
    assert np.all(np.diff(traj.mass_kg) <= 0.0) and traj.mass_kg[-1] >= sc.dry_mass_kg - 1e-12


# --------------------------------------------------------------------------------------------------------------
# command lines
# --------------------------------------------------------------------------------------------------------------
def call_main(main, argv):
    """(exit status, stdout, stderr) of ``main(argv)``, with argparse's SystemExit mapped to its code."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            rc = main(argv)
        except SystemExit as exc:
            rc = exc.code
    return rc, out.getvalue(), err.getvalue()


NUM_TEXT = st.one_of(st.floats(allow_nan=True, allow_infinity=True).map(repr), st.integers(-10**4, 10**4).map(str),
                     st.sampled_from(["", "abc", "nan", "inf", "-inf", "1e400", "0", "-1", "1e-300", "0x10", "1,2,3",
                                      "1e200,0,0", "-1.2e7,3e7,0", "nan,0,0", "1,2"]))

PROPAGATE_OPTIONS = {
    "--epoch": st.one_of(EPOCHS, st.sampled_from(["", "yesterday", "2024-02-30T00:00:00Z", "1066-10-14T09:00:00Z"])),
    "--days": st.one_of(st.sampled_from(["0.01", "0.02"]), NUM_TEXT),
    "--step": st.one_of(st.sampled_from(["60", "600", "1e-300"]), NUM_TEXT),
    "--degree": st.one_of(st.sampled_from(["0", "2", "4", "71", "-1"]), NUM_TEXT),
    "--order": st.one_of(st.sampled_from(["0", "2", "5"]), NUM_TEXT),
    "--bodies": st.sampled_from(["none", "sun,moon", "moon", "all", "sun,sun", "pluto,venus", "krypton", ""]),
    "--shadow": st.sampled_from(["conical", "none", "cylindrical"]),
    "--mass": NUM_TEXT, "--area": NUM_TEXT, "--cr": NUM_TEXT, "--isp": NUM_TEXT, "--propellant": NUM_TEXT,
    "--target-lon": NUM_TEXT, "--target-lat": NUM_TEXT, "--target-radius": NUM_TEXT,
    "--r0": NUM_TEXT, "--v0": NUM_TEXT, "--rtol": NUM_TEXT, "--atol-pos": NUM_TEXT, "--atol-vel": NUM_TEXT,
    "--gravity-file": st.sampled_from(["/nonexistent/egm.txt", ""]),
}


@st.composite
def propagate_argvs(draw):
    opts = draw(st.lists(st.sampled_from(sorted(PROPAGATE_OPTIONS)), max_size=4, unique=True))
    argv = ["--days", "0.01", "--degree", "2", "--order", "0", "--bodies", "none", "--no-srp"]  # cheap defaults
    for o in opts:
        argv += [o, draw(PROPAGATE_OPTIONS[o])]
    if draw(st.booleans()):
        argv.append(draw(st.sampled_from(["--no-srp", "--bogus", "--days"])))
    out = draw(st.sampled_from(["ok", "ok", "dir", "missing", "schedule"]))
    return argv, out, draw(schedule_texts()) if out == "schedule" else None


@scaled(60)
@given(propagate_argvs())
def test_propagate_cli_exit_0_or_2(case):
    """``python -m geosk_env.propagate`` with any arguments: exit 0 with a finite CSV, or exit 2 with a message;
    never a traceback."""
    from geosk_env.propagate import main

    argv, out, sched = case
    with tempfile.TemporaryDirectory() as tmp:
        target = {"ok": f"{tmp}/traj.csv", "dir": tmp, "missing": f"{tmp}/no/such/traj.csv",
                  "schedule": f"{tmp}/traj.csv"}[out]
        argv = argv + ["--out", target]
        if sched is not None:
            Path(tmp, "s.csv").write_text(sched)
            argv += ["--thrust-schedule", f"{tmp}/s.csv"]
        rc, _, err = call_main(main, argv)
        event(f"exit {rc}")
        assert rc in (0, 2), (argv, rc, err)
        if rc == 2:
            assert "error" in err, (argv, err)
            return
        assert out in ("ok", "schedule")
        data = np.loadtxt(target, delimiter=",", skiprows=1, ndmin=2)
        assert data.shape[1] == 8 and data.shape[0] >= 2
        assert np.all(np.isfinite(data)), argv


_NOT_GEO = Path(tempfile.gettempdir()) / "geosk-fuzz-inclined.yaml"  # a station no geostationary orbit keeps
_NOT_GEO.write_text("station_lat_deg: 5.0\n")

EVAL_OPTIONS = {
    "--days": st.one_of(NUM_TEXT, st.sampled_from(["3e10", "36526", "1e308"])), "--seeds": st.sampled_from(["", ",", "a", "0-", "-1", "3-1", "0,1", "1e3", "0--2", "4294967296",
                                                                   "0-4000000000", "5-2", "0-10000"]),
    "--epoch": st.sampled_from(["", "nope", "2024-13-01T00:00:00Z"]),
    "--config": st.sampled_from(["/nonexistent.yaml", "nope.yaml", str(_NOT_GEO)]),  # (an empty --config means the defaults)
    "--policy": st.sampled_from(["", ",", "bogus-policy", "tpm-case9", "lqr+nav+nav", "lqr,bogus"]),
    "--workers": st.sampled_from(["0", "-1", "x", "1.5"]),
}


@scaled(25)
@given(st.dictionaries(st.sampled_from(sorted(EVAL_OPTIONS)), st.just(None), min_size=1, max_size=3).flatmap(
    lambda d: st.fixed_dictionaries({k: EVAL_OPTIONS[k] for k in d})))
@example({"--days": "30134139963.0", "--policy": "none"})  # was a 900 GiB MemoryError in the table build
def test_evaluate_cli_bad_arguments_exit_2(opts):
    """``evaluate.py`` with at least one bad argument exits 2 with a message before evaluating anything."""
    from agents.benchmark.cli import main

    bad = {"--days": lambda v: not _positive_float(v) or float(v) > 36525.0, "--seeds": lambda v: v != "0,1", "--epoch": lambda v: True,
           "--config": lambda v: True, "--policy": lambda v: True, "--workers": lambda v: True}
    assume(any(bad[k](v) for k, v in opts.items()))
    with tempfile.TemporaryDirectory() as tmp:
        argv = ["--out", f"{tmp}/out", "--workers", "1", "--quiet", "--no-traces", "--no-report", "--days", "0.01",
                "--policy", "none", "--seeds", "0"]
        for k, v in opts.items():
            argv += [f"{k}={v}"]
        rc, _, err = call_main(main, argv)
        assert rc == 2, (argv, rc, err)
        assert "error" in err, (argv, err)
        assert not Path(tmp, "out", "metrics.json").exists()


def _positive_float(text: str) -> bool:
    try:
        v = float(text)
    except ValueError:
        return False
    return math.isfinite(v) and v > 0


def _train_keys() -> list[str]:
    from agents.rl.config import load_run_config

    d = load_run_config(None, [], smoke=True).to_dict()
    keys = []
    for sec, sub in d.items():
        for k, v in (sub.items() if isinstance(sub, dict) else []):
            keys.append(f"{sec}.{k}")
            if isinstance(v, dict):
                keys += [f"{sec}.{k}.{kk}" for kk in v]
    return sorted(keys)


TRAIN_KEYS = _train_keys()
YAML_VALUES = st.one_of(NUM_TEXT, st.sampled_from(["true", "null", "[1, 2]", "{a: 1}", "ppo", "sac", "'x'",
                                                   "[]", "-.inf", ".nan", "1_000", "1e-4", "2", "RSW"]))


@scaled(40)
@given(st.lists(st.tuples(st.one_of(st.sampled_from(TRAIN_KEYS), st.sampled_from(["bogus", "env.bogus", "env",
                                                                                     ".", "algo..x", "=", ""])),
                          YAML_VALUES), min_size=1, max_size=3))
def test_train_cli_set_overrides(sets):
    """``train.py --set KEY=VALUE --print-config``: exit 0 with a config that reloads to itself, or exit 2 with
    ``train.py: error`` naming the problem; never a traceback, never a written run folder."""
    from agents.rl.cli import main

    with tempfile.TemporaryDirectory() as tmp:
        argv = ["--smoke", "--print-config", "--runs-dir", tmp]
        for k, v in sets:
            argv += ["--set", f"{k}={v}"]
        rc, out, err = call_main(main, argv)
        event(f"exit {rc}")
        assert rc in (0, 2), (argv, rc, err)
        assert not any(Path(tmp).iterdir()), "a --print-config run wrote files"
        if rc == 2:
            assert "error" in err, (argv, err)
            return
        printed = yaml.safe_load(out)
        assert isinstance(printed, dict) and set(printed) >= {"env", "algo", "train"}
        assert_finite_tree({k: v for k, v in printed.get("algo", {}).items() if isinstance(v, (int, float))})


# --------------------------------------------------------------------------------------------------------------
# the classes of wrong-but-accepted input: a station, checkpoints, strict readers
# --------------------------------------------------------------------------------------------------------------
@scaled(60)
@given(st.floats(-90.0, 90.0), st.floats(6.6e6, 1.5e9), st.floats(1e-4, 30.0), st.booleans())
@example(0.1, 42164172.36 + 50e3, 0.1, True)  # both edges at once: accepted
def test_geostationary_rule(lat_deg, radius_m, lat_halfwidth_deg, geostationary):
    """A station is accepted exactly when it is geostationary (the equator inside the latitude window, the radius
    within 50 km of the synchronous radius) or the scenario opts out; a refusal names the value."""
    from geosk_env.config import GEO_RADIUS_TOLERANCE_M, GEO_SYNCHRONOUS_RADIUS_M

    ok = not geostationary or (abs(lat_deg) <= lat_halfwidth_deg
                               and abs(radius_m - GEO_SYNCHRONOUS_RADIUS_M) <= GEO_RADIUS_TOLERANCE_M)
    kw = dict(station_lat_deg=lat_deg, station_radius_m=radius_m, geostationary=geostationary,
              window={"lat_halfwidth_deg": lat_halfwidth_deg})
    if ok:
        assert GeoSKConfig(**kw).geostationary is geostationary
    else:
        with pytest.raises(ValueError, match="is not a geostationary station") as exc:
            GeoSKConfig(**kw)
        assert "geostationary: false" in str(exc.value)


class _FakePPO:
    """What RunCheckpoint reads of a model: the step counter and save()."""

    def __init__(self):
        self.num_timesteps, self.saved = 0, []

    def save(self, path):
        self.saved.append(self.num_timesteps)

    def get_vec_normalize_env(self):
        return None


@scaled(60)
@given(st.integers(1, 64), st.integers(1, 16), st.integers(1, 5000), st.integers(1, 40))
def test_ppo_checkpoints_fall_on_rollout_boundaries(n_steps, n_envs, checkpoint_freq, rollouts):
    """Driven as SB3's PPO drives its callbacks (on_rollout_start, then n_steps × on_step, each after n_envs steps),
    every checkpoint lies on a rollout boundary, none is written before it falls due, and each due one is written
    at the next rollout start."""
    from agents.rl.callbacks import RunCheckpoint

    class Run:
        checkpoints = Path(tempfile.gettempdir())

        def prune_replay_buffers(self, keep):
            pass

    model, saves = _FakePPO(), []
    save_freq = max(checkpoint_freq // n_envs, 1)
    cb = RunCheckpoint(Run(), save_freq, 1, saves.append, at_rollout_start=True)
    cb.init_callback(model)
    cb.on_training_start({}, {})
    rollout = n_steps * n_envs
    for _ in range(rollouts):
        cb.on_rollout_start()
        for _ in range(n_steps):
            model.num_timesteps += n_envs
            cb.on_step()
    assert saves == model.saved and all(n % rollout == 0 for n in saves)
    due = [k * save_freq * n_envs for k in range(1, rollouts * n_steps // save_freq + 1)]
    # the k-th checkpoint: at the first rollout start at or after its due step, the last one possibly still pending
    expected = sorted({-(-d // rollout) * rollout for d in due if -(-d // rollout) * rollout < rollouts * rollout})
    assert saves == expected


@scaled(40)
@given(st.sampled_from(["env", "obs", "act", "algo", "train"]),
       st.text("abcdefghijklmnopqrstuvwxyz_", min_size=1, max_size=12))
def test_run_config_refuses_any_unknown_key(section, key):
    """The one strict reader of training configs and agent folders: an unknown key in any section, or an unknown
    section, is a ValueError naming it."""
    from agents.rl.config import RunConfig, load_run_config

    d = load_run_config(None, [], smoke=True).to_dict()
    assume(key not in d[section] and key not in d)
    bad = {**d, section: {**d[section], key: 1}}
    with pytest.raises(ValueError, match=key):
        RunConfig.from_dict(bad)
    with pytest.raises(ValueError, match=key):
        RunConfig.from_dict({**d, key: {}})


@scaled(40)
@given(st.text("abcdefghijklmnopqrstuvwxyz_", min_size=1, max_size=12), st.sampled_from(["test-143e-2027",
                                                                                          "val-115w-2026-eutelsat"]))
def test_scenario_files_refuse_any_unknown_key(key, base):
    """A user's scenario file: a shipped one with one key added is refused naming the key."""
    from dataclasses import fields as dc_fields

    from agents.benchmark.suites import load_scenario
    from geosk_env.resources import scenario_file

    assume(key not in {f.name for f in dc_fields(GeoSKConfig)})
    d = yaml.safe_load(scenario_file(base).read_text())
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp, "s.yaml")
        path.write_text(yaml.safe_dump({**d, key: 1}))
        with pytest.raises(ValueError, match=key):
            load_scenario(str(path))
