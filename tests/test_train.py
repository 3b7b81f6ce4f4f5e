"""train.py / agents.rl: smoke PPO and SAC runs through the CLI, the run folder, loading a trained
agent as a Policy, the observation pipeline, resuming a killed run, and bad input.

The CLI runs are subprocesses of ``train.py --smoke`` (tiny budgets, 1-day episodes; ~15-25 s each, mostly imports).
"""
from __future__ import annotations

import json
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from dataclasses import fields
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import yaml

import geosk_env  # noqa: F401  (registers GeoSK-v0)
from agents.rl.cli import main
from agents.rl.config import (ALGO_DEFAULTS, SET_BY_TRAINING, PPOConfig, RunConfig, SACConfig, TrainSettings,
                              load_run_config, parse_set)
from agents.rl.act import ActConfig
from agents.rl.obs import ObsConfig, ObsPipeline
from agents.rl.policy import RLPolicy, load_rl_policy
from agents.rl.train import make_vec_env
from sigint import as_at_a_terminal
from geosk_env.config import OPS_OPTIONS, GeoSKConfig
from geosk_env.observe import OBS_DIM, OBS_NAMES, OBS_SUN

REPO = Path(__file__).resolve().parents[1]
SMOKE_TOTAL = 2048  # agents.rl.config.SMOKE


def run_cli(*args: str, timeout: float = 240.0) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(REPO / "train.py"), *args], cwd=REPO, capture_output=True, text=True,
                          timeout=timeout)


def metrics(run: Path) -> dict:
    return json.loads((run / "train_metrics.json").read_text())


@pytest.fixture(scope="module")
def ppo_run(tmp_path_factory) -> Path:
    runs = tmp_path_factory.mktemp("runs")
    res = run_cli("--smoke", "--runs-dir", str(runs), "--name", "ppo")
    assert res.returncode == 0, res.stdout + res.stderr
    return runs / "ppo"


# ----------------------------------------------------------------------------------------------------------------
# smoke runs and the run folder
# ----------------------------------------------------------------------------------------------------------------
def test_ppo_smoke_run_folder(ppo_run: Path):
    for name in ("config.yaml", "model.zip", "vecnormalize.pkl", "best_model.zip", "best_vecnormalize.pkl",
                 "progress.csv", "monitor.csv", "train_metrics.json", "evaluations.npz"):
        assert (ppo_run / name).is_file(), name
    assert list((ppo_run / "tb").glob("events.out.tfevents.*"))
    ckpts = sorted(p.name for p in (ppo_run / "checkpoints").glob("rl_model_*_steps.zip"))
    assert ckpts == ["rl_model_1024_steps.zip", "rl_model_2048_steps.zip"]
    assert (ppo_run / "checkpoints" / "rl_model_vecnormalize_1024_steps.pkl").is_file()
    m = metrics(ppo_run)
    assert m["status"] == "complete" and m["algo"] == "ppo"
    assert m["num_timesteps"] == m["total_timesteps"] == SMOKE_TOTAL
    assert m["resumed_from_timesteps"] == 0
    assert m["steps_per_s"] > 0 and m["wall_time_s"] > 0
    assert np.isfinite(m["best_eval_reward"]) and np.isfinite(m["last_eval_reward"])
    header = (ppo_run / "progress.csv").read_text().splitlines()[0]
    assert "rollout/ep_rew_mean" in header and "eval/mean_reward" in header and "geosk/ep_dv_mps" in header


def test_saved_config_is_complete_and_reloads(ppo_run: Path):
    saved = yaml.safe_load((ppo_run / "config.yaml").read_text())
    cfg = RunConfig.from_dict(saved)
    assert cfg.to_dict() == saved  # every key with its value, and it round-trips
    assert cfg == load_run_config(None, smoke=True)
    # every key but the operations options, which the file leaves out while they are absent (GeoSKConfig.to_dict)
    assert set(saved["env"]) == {f.name for f in fields(GeoSKConfig)} - set(OPS_OPTIONS)
    assert set(saved["train"]) == {f.name for f in fields(TrainSettings)}
    assert saved["env"]["episode_days"] == 1.0 and saved["train"]["num_envs"] == 4
    # the PPO file's mix (half the envs on 6-day episodes): the smoke run goes through MixVecEnv (tests/test_rl_mix.py)
    assert saved["train"]["env_mix"] == [{}, {"episode_days": 6.0}]


def test_algo_keys_are_sb3_signature():
    """The algo section takes exactly SB3's constructor keywords (less those the training loop sets)."""
    import inspect

    from stable_baselines3 import PPO, SAC
    for cls, algo in ((PPOConfig, PPO), (SACConfig, SAC)):
        sig = set(inspect.signature(algo.__init__).parameters) - set(SET_BY_TRAINING)
        assert {f.name for f in fields(cls)} == sig | {"name"}, cls
        kwargs = cls().sb3_kwargs()
        assert set(kwargs) == sig  # what _new_model passes (with env, seed, device, verbose)
    assert PPOConfig().clip_range_vf is None and SACConfig().target_update_interval == 1  # SB3's own defaults
    with pytest.raises(ValueError, match=r"unknown algo \(sac\) key\(s\) \['n_epochs'\]; valid keys: .*'tau'"):
        load_run_config(REPO / "configs/sac.yaml", ["algo.n_epochs=3"])
    cfg = load_run_config(None, ["algo.stats_window_size=50", "algo.clip_range_vf=0.3"])  # not in ppo.yaml
    assert cfg.algo.sb3_kwargs()["stats_window_size"] == 50 and cfg.algo.clip_range_vf == 0.3


def test_default_configs_list_every_key():
    for path, cls in (("configs/ppo.yaml", PPOConfig), ("configs/sac.yaml", SACConfig)):
        raw = yaml.safe_load((REPO / path).read_text())
        assert set(raw["algo"]) <= {f.name for f in fields(cls)}, path
        assert set(ALGO_DEFAULTS[raw["algo"]["name"]]) <= set(raw["algo"]), path  # every departure from SB3 shown
        # every key shown, but train.env_mix (a list of mappings) only in configs/ppo.yaml
        assert set(raw["train"]) | {"env_mix"} == {f.name for f in fields(TrainSettings)}, path
        assert set(raw["obs"]) == {f.name for f in fields(ObsConfig)}, path
        assert set(raw["act"]) == {f.name for f in fields(ActConfig)}, path
        cfg = load_run_config(REPO / path)
        assert cfg.algo.name == raw["algo"]["name"]
    # the PPO file's algorithm section is the dataclass defaults (the documented defaults), its observation section
    # too but for the released PPO's three extra inputs (docs/rl.md)
    ppo = load_run_config(REPO / "configs/ppo.yaml")
    assert ppo.algo == PPOConfig()
    assert ppo.obs == ObsConfig(ivec_sun=True, drift=True, age_days=3.0)


def test_default_configs_train_the_released_agents():
    """python train.py (configs/ppo.yaml) and --config configs/sac.yaml train the released agents: every setting of
    their saved config.yaml, but the progress bar (display only)."""
    for path, name in (("configs/ppo.yaml", "ppo"), ("configs/sac.yaml", "sac")):
        shipped = load_run_config(REPO / path).to_dict()
        released = RunConfig.from_dict(yaml.safe_load((REPO / "agents/released" / name / "config.yaml").read_text()))
        released = released.to_dict()
        for d in (shipped, released):
            d["train"].pop("progress_bar")
        assert shipped == released, path


# ----------------------------------------------------------------------------------------------------------------
# the trained agent as a Policy
# ----------------------------------------------------------------------------------------------------------------
def test_load_rl_policy_predict_and_rollout(ppo_run: Path):
    policy = load_rl_policy(ppo_run)
    assert isinstance(policy, RLPolicy) and policy.name == "ppo" and policy.algo == "ppo"
    assert policy.model.num_timesteps > 0
    ov = policy.policy_env  # what the agent imposes on a scenario: only how its actions are played
    assert ov == {"action_mode": "throttle", "action_frame": "RSW"} == policy.env_overrides
    assert policy.env_config == policy.training_env_config  # no scenario given: its training env config
    env = gym.make("GeoSK-v0", **ov, episode_days=1.0, terminate_on_exit=False)
    policy.check_env(env)
    obs, _ = env.reset(seed=3)
    policy.reset()
    a, state = policy.predict(obs)
    assert a.shape == (3,) and a.dtype == np.float32 and np.all(np.abs(a) <= 1.0)
    assert state.shape == (policy.pipeline.state_dim,)
    total = 0.0
    for _ in range(48):
        a, _ = policy.predict(obs, deterministic=True)
        obs, r, term, trunc, info = env.step(a)
        total += r
    assert trunc and np.isfinite(total)
    batch = np.stack([obs, obs, obs])
    ab, sb = policy.predict(batch, episode_start=np.array([True, False, True]))
    assert ab.shape == (3, 3) and sb.shape == (3, policy.pipeline.state_dim)
    assert np.allclose(ab[0], ab[2])  # same observation, both fresh rows


def test_policy_sees_what_training_saw(ppo_run: Path):
    """RLPolicy's network input equals the training wrappers' output (filter, mask, frozen VecNormalize),
    across an episode boundary (1-day episodes: 48 steps)."""
    from stable_baselines3.common.vec_env import VecNormalize

    from geosk_env.sb3 import GeoSKSB3VecEnv

    policy = load_rl_policy(ppo_run, which="final")
    cfg = load_run_config(None, smoke=True)
    wrapped = make_vec_env(cfg, cfg.env, 2, 5, None)
    wrapped = VecNormalize.load(str(ppo_run / "vecnormalize.pkl"), wrapped.venv)
    wrapped.training = False
    raw = GeoSKSB3VecEnv(num_envs=2, seed=5, config=cfg.env)
    x = wrapped.reset()
    obs = raw.reset()
    state, start = None, np.ones(2, dtype=bool)
    rng = np.random.default_rng(0)
    for k in range(52):
        st = policy.initial_state(2) if state is None else state.copy()
        st[start] = 0.0
        expect, state = policy.network_input(obs, st)
        assert np.allclose(x, expect, atol=1e-5), k
        actions = rng.uniform(-0.2, 0.2, (2, 3))
        x, _, dones, infos = wrapped.step(actions)
        # the wrapper plays the run's act transform (configs/ppo.yaml: power 2): the raw env gets the same
        obs, _, dones_raw, _ = raw.step(policy.pipeline.act.to_env(actions, obs))
        assert np.array_equal(dones, dones_raw)
        for i in np.flatnonzero(dones):
            assert infos[i]["terminal_observation"].shape == (len(policy.pipeline.names),)
        start = dones


def test_model_choice_and_paths(ppo_run: Path, tmp_path: Path):
    assert load_rl_policy(ppo_run, which="final").name == "ppo"
    assert load_rl_policy(ppo_run, which="latest").name == "ppo/rl_model_2048_steps"
    assert load_rl_policy(ppo_run / "model.zip").name == "ppo"
    ck = load_rl_policy(ppo_run / "checkpoints" / "rl_model_1024_steps.zip")
    assert ck.model.num_timesteps == 1024 and ck.normalizer is not None
    with pytest.raises(ValueError, match="unknown model choice"):
        load_rl_policy(ppo_run, which="newest")
    empty = tmp_path / "empty"
    empty.mkdir()
    shutil.copy(ppo_run / "config.yaml", empty / "config.yaml")
    with pytest.raises(FileNotFoundError, match="no trained model"):
        load_rl_policy(empty)
    with pytest.raises(FileNotFoundError, match="not a train.py run folder"):
        load_rl_policy(tmp_path)
    with pytest.raises(FileNotFoundError, match="no trained agent"):
        load_rl_policy(tmp_path / "missing")


def test_space_mismatch_is_a_clear_error(ppo_run: Path, tmp_path: Path):
    from stable_baselines3 import PPO

    other = tmp_path / "pendulum"
    other.mkdir()
    shutil.copy(ppo_run / "config.yaml", other / "config.yaml")
    PPO("MlpPolicy", gym.make("Pendulum-v1"), n_steps=64, device="cpu").save(str(other / "model.zip"))
    with pytest.raises(ValueError, match=r"observation space Box\(.*\(3,\).*does not match.*\(26,\)"):
        load_rl_policy(other)
    # the same network, but a config whose pipeline gives another input (no filter: 19 + ivec 2 + drift 1 + age 1 entries)
    nofilter = tmp_path / "nofilter"
    nofilter.mkdir()
    shutil.copy(ppo_run / "model.zip", nofilter / "model.zip")
    cfg = yaml.safe_load((ppo_run / "config.yaml").read_text())
    cfg["obs"]["filter"] = "none"
    (nofilter / "config.yaml").write_text(yaml.safe_dump(cfg))
    with pytest.raises(ValueError, match=r"\(26,\).*does not match.*\(23,\)"):
        load_rl_policy(nofilter)
    # and against an env whose action space differs
    policy = load_rl_policy(ppo_run)

    class FakeEnv:
        observation_space = gym.spaces.Box(-1, 1, (OBS_DIM,), np.float32)
        action_space = gym.spaces.Box(-1, 1, (2,), np.float32)

    with pytest.raises(ValueError, match=r"expected a GeoSK-v0 action space of shape \(3,\), got Box.*\(2,\)"):
        policy.check_env(FakeEnv())
    # a config whose act section widens the network action (s_phase: 5 components) on a 3-action network
    wide = tmp_path / "wide"
    wide.mkdir()
    shutil.copy(ppo_run / "model.zip", wide / "model.zip")
    cfg = yaml.safe_load((ppo_run / "config.yaml").read_text())
    cfg["act"]["s_phase"] = 4.0
    (wide / "config.yaml").write_text(yaml.safe_dump(cfg))
    with pytest.raises(ValueError, match=r"action space Box.*\(3,\).*does not match.*\(5,\)"):
        load_rl_policy(wide)


# ----------------------------------------------------------------------------------------------------------------
# observation pipeline
# ----------------------------------------------------------------------------------------------------------------
def test_obs_mask_and_filter():
    cfg = GeoSKConfig(episode_days=1.0, terminate_on_exit=False)
    pipe = ObsPipeline(cfg, ObsConfig())
    raw_pipe = ObsPipeline(cfg, ObsConfig(filter="none", mask=("time_frac",)))
    assert pipe.observation_space().shape == (OBS_DIM + 3,) and raw_pipe.observation_space().shape == (OBS_DIM,)
    env = gym.make("GeoSK-v0", config=cfg)
    obs, info = env.reset(seed=2)
    st = pipe.initial_state(1)
    omega = 7.2921159e-5
    err_f, err_r = [], []
    for k in range(48):
        x, st = pipe.transform(obs, st)
        xr, _ = raw_pipe.transform(obs, raw_pipe.initial_state(1))
        assert x[0, OBS_NAMES.index("time_frac")] == 0.0 and x[0, OBS_NAMES.index("propellant_used")] == 0.0
        assert xr[0, OBS_NAMES.index("time_frac")] == 0.0 and xr[0, 14] == obs[14]
        assert np.array_equal(xr[0, :6], obs[:6])  # no filter: the fix as it is
        # true velocity in the rotating station frame (what the filter estimates)
        dr, dv = info["rsw_deviation_m"], info["rsw_velocity_deviation_mps"]
        v_rot = dv + omega * np.array([dr[1], -dr[0], 0.0])
        if k >= 12:
            err_f.append(x[0, 3:6] - v_rot)
            fix_rot = obs[3:6] + omega * np.array([obs[1], -obs[0], 0.0]) * pipe.filter.pos_scale_m
            err_r.append(fix_rot - v_rot)
        obs, _, _, _, info = env.step(np.array([0.0, 0.1, 0.05]))
    rms_f = np.sqrt(np.mean(np.square(err_f), axis=0))
    rms_r = np.sqrt(np.mean(np.square(err_r), axis=0))
    assert np.all(rms_f < rms_r / 3), (rms_f, rms_r)  # the filter removes most of the 0.05 m/s GPS noise
    with pytest.raises(ValueError, match="unknown obs mask name.*valid names"):
        ObsConfig(mask=("time",))
    with pytest.raises(ValueError, match="action_frame 'RSW'"):
        ObsPipeline(cfg.with_overrides(action_frame="EME2000"), ObsConfig())


# ----------------------------------------------------------------------------------------------------------------
# resume after a kill (SAC: the replay buffer comes back too)
# ----------------------------------------------------------------------------------------------------------------
def test_sac_killed_after_first_checkpoint_resumes_from_it(tmp_path: Path):
    total = 3072  # the first checkpoint (1024) lands early: the kill comes mid-run
    run = tmp_path / "sac"
    proc = subprocess.Popen([sys.executable, str(REPO / "train.py"), "--config", "configs/sac.yaml", "--smoke",
                             "--set", f"train.total_timesteps={total}", "--set", "train.progress_bar=false",
                             "--runs-dir", str(tmp_path), "--name", "sac"],
                            cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    first = run / "checkpoints" / "rl_model_vecnormalize_1024_steps.pkl"  # written last of the checkpoint's files
    deadline = time.time() + 180
    while not first.is_file() and proc.poll() is None and time.time() < deadline:
        time.sleep(0.05)
    assert proc.poll() is None, "the run ended before it could be killed:\n" + (proc.stdout.read() or "")
    assert first.is_file(), "no checkpoint within 180 s"
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait(timeout=30)
    proc.stdout.close()
    assert proc.returncode == -signal.SIGKILL
    assert not (run / "model.zip").exists()
    done = [int(p.name.split("_")[-2]) for p in (run / "checkpoints").glob("rl_model_vecnormalize_*_steps.pkl")]
    ck = max(done)
    assert ck < total

    res = run_cli("--resume", str(run), "--set", "train.progress_bar=false")
    assert res.returncode == 0, res.stdout + res.stderr
    assert f"resuming from checkpoint rl_model_{ck}_steps.zip at {ck} timesteps" in res.stdout
    restored = int(re.search(r"replay buffer restored: (\d+) transitions", res.stdout).group(1))
    # SB3's CheckpointCallback runs before the last vectorized step is stored: up to num_envs (4) transitions short
    assert ck - 4 <= restored <= ck
    m = metrics(run)
    assert m["status"] == "complete" and m["algo"] == "sac"
    assert m["resumed_from_timesteps"] == ck and m["num_timesteps"] == total
    assert [s["start_timesteps"] for s in m["segments"]] == [0, ck]
    assert (run / f"progress-resume-{ck}.csv").is_file() and (run / f"resume-{ck}.monitor.csv").is_file()
    assert (run / "model.zip").is_file() and (run / "best_model.zip").is_file()
    # only the newest replay buffer is kept (each is large)
    assert [p.name for p in (run / "checkpoints").glob("rl_model_replay_buffer_*")] == \
        [f"rl_model_replay_buffer_{total}_steps.pkl"]
    policy = load_rl_policy(run)
    obs = np.zeros((2, OBS_DIM), np.float32)
    obs[:, OBS_SUN.start] = 1.0  # the Sun along R: the observation needs a unit Sun vector
    a, _ = policy.predict(obs)
    assert a.shape == (2, 3) and np.all(np.isfinite(a)) and policy.algo == "sac"
    # nothing left to do: a second resume returns at once
    res = run_cli("--resume", str(run), "--set", "train.progress_bar=false")
    assert res.returncode == 0 and "nothing to do" in res.stdout, res.stdout + res.stderr


# ----------------------------------------------------------------------------------------------------------------
# bad input (in-process: main() returns the exit status and prints the message)
# ----------------------------------------------------------------------------------------------------------------
def test_set_values_are_yaml_scalars_with_dotted_keys():
    assert parse_set(["algo.learning_rate=1e-4", "env.window.lon_halfwidth_deg=0.05", "obs.mask=[time_frac]"]) == {
        "algo": {"learning_rate": "1e-4"}, "env": {"window": {"lon_halfwidth_deg": 0.05}},
        "obs": {"mask": ["time_frac"]}}
    cfg = load_run_config(None, ["algo.learning_rate=1e-4", "env.episode_days=10", "train.num_envs=8",
                                 "env.window.lon_halfwidth_deg=0.05", "algo.policy_kwargs.net_arch=[16, 16]"])
    assert cfg.algo.learning_rate == 1e-4 and cfg.env.episode_days == 10.0 and cfg.train.num_envs == 8
    assert cfg.env.window.lon_halfwidth_deg == 0.05 and cfg.env.window.lat_halfwidth_deg == 0.1
    assert cfg.algo.policy_kwargs.net_arch == (16, 16) and cfg.algo.policy_kwargs.activation_fn == "tanh"
    sac = load_run_config(REPO / "configs/sac.yaml", ["algo.ent_coef=auto_0.1", "algo.gradient_steps=-1"])
    assert sac.algo.ent_coef == "auto_0.1" and sac.algo.gradient_steps == -1


@pytest.mark.parametrize("args, message", [
    (["--config", "no/such.yaml"], "training config file not found: no/such.yaml"),
    (["--set", "algo.bogus=1"], r"unknown algo \(ppo\) key\(s\) \['bogus'\]; valid keys: \[.*'learning_rate'"),
    (["--set", "env.bogus=1"], r"env: unknown GeoSK config key\(s\) \['bogus'\]; valid keys: \[.*'episode_days'"),
    (["--set", "train.eval_env.bogus=1"], r"train eval_env: unknown GeoSK config key\(s\) \['bogus'\]"),
    (["--set", "bogus.key=1"], r"unknown config section\(s\) \['bogus'\]; valid sections"),
    (["--set", "algo.policy_kwargs.depth=3"], r"unknown algo policy_kwargs key\(s\) \['depth'\]; valid keys"),
    (["--set", "algo.name=dqn"], r"unknown algo name 'dqn'; valid: \['ppo', 'sac'\]"),
    (["--set", "algo.n_steps=0"], r"algo n_steps must be an integer >= 1, got 0"),
    (["--set", "algo.learning_rate=fast"], r"algo learning_rate \(a number or 'lin_<initial>'\) must be a number > 0, got 'fast'"),
    (["--set", "algo.learning_rate=lin_fast"], r"algo learning_rate 'lin_<initial>' needs a positive finite initial rate, got 'lin_fast'"),
    (["--set", "env.episode_days=-1"], r"episode_days must be finite and > 0"),
    (["--set", "noequals"], r"--set takes KEY=VALUE"),
    (["--resume"], r"--resume needs a run folder"),
    (["--resume", "no/such/run"], r"no run to resume at no/such/run"),
])
def test_bad_input_exits_2_naming_it(args, message, capsys):
    assert main([*args, "--print-config"]) == 2
    err = capsys.readouterr().err
    assert re.search(message, err), err


def test_bad_config_file_names_the_key(tmp_path: Path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text("train:\n  total_timestep: 1000\n")
    assert main(["--config", str(bad), "--print-config"]) == 2
    err = capsys.readouterr().err
    assert str(bad) in err and "['total_timestep']" in err and "'total_timesteps'" in err
    bad.write_text("- a list\n")
    assert main(["--config", str(bad), "--print-config"]) == 2
    assert "must hold a mapping" in capsys.readouterr().err


def test_existing_run_and_resume_rules(ppo_run: Path, capsys):
    runs, name = str(ppo_run.parent), ppo_run.name
    assert main(["--smoke", "--runs-dir", runs, "--name", name, "--print-config"]) == 2
    assert "already exists: pass --resume" in capsys.readouterr().err
    assert main(["--resume", str(ppo_run), "--set", "env.episode_days=2", "--print-config"]) == 2
    assert "only train.* keys may change on resume" in capsys.readouterr().err
    assert main(["--resume", "--runs-dir", runs, "--name", name, "--smoke"]) == 2
    assert "drop --config/--smoke" in capsys.readouterr().err
    # --name + --resume (no value) finds the same folder
    assert main(["--resume", "--runs-dir", runs, "--name", name, "--print-config"]) == 0
    assert "total_timesteps: 2048" in capsys.readouterr().out


def test_segments_cover_every_step_when_a_record_was_lost(tmp_path: Path):
    """A session killed after its checkpoint but before its metrics record (the race that made the kill-and-resume
    test flaky): the resumed run's segments still start at 0, the lost one marked."""
    run = tmp_path / "ppo"
    res = run_cli("--smoke", "--set", "train.total_timesteps=2048", "--set", "train.progress_bar=false",
                  "--runs-dir", str(tmp_path), "--name", "ppo")
    assert res.returncode == 0, res.stdout + res.stderr
    m = metrics(run)
    m["segments"], m["status"] = [], "running"  # as if killed before the first record
    (run / "train_metrics.json").write_text(json.dumps(m))
    (run / "model.zip").unlink()
    ck = max(int(p.name.split("_")[-2]) for p in (run / "checkpoints").glob("rl_model_*_steps.zip"))
    res = run_cli("--resume", str(run), "--set", "train.total_timesteps=4096", "--set", "train.progress_bar=false")
    assert res.returncode == 0, res.stdout + res.stderr
    seg = metrics(run)["segments"]
    assert [(s["start_timesteps"], s.get("lost", False)) for s in seg] == [(0, True), (ck, False)]
    assert seg[0]["end_timesteps"] == ck


@pytest.mark.parametrize("sets, named", [
    (["algo.batch_size=1"], "stable-baselines3's PPO refuses these settings: `batch_size` must be greater than 1"),
    (["train.device=cuda"], "train device 'cuda': CUDA is not available"),
])
def test_what_sb3_or_the_machine_refuses_exits_2_before_the_run_folder(tmp_path, sets, named):
    """SB3's constructor assertions and a CUDA device on a CPU machine (SB3 would train on the CPU and the run
    would record cuda) are named at once; no run folder is claimed."""
    import torch

    if "cuda" in sets[0] and torch.cuda.is_available():
        pytest.skip("this machine has CUDA")
    r = subprocess.run([sys.executable, str(REPO / "train.py"), "--smoke", "--runs-dir", str(tmp_path / "runs"),
                        *[a for kv in sets for a in ("--set", kv)]], capture_output=True, text=True, timeout=300)
    assert r.returncode == 2, r.stderr
    assert named in r.stderr and "Traceback" not in r.stderr
    assert not (tmp_path / "runs").exists() or not any((tmp_path / "runs").iterdir())


def test_a_sweep_whose_space_sb3_refuses_is_named_before_any_trial():
    from agents.rl.tune import validate_trial

    base = yaml.safe_load((REPO / "configs" / "ppo.yaml").read_text())
    with pytest.raises(ValueError, match=r"search space algo.batch_size=1: algo: stable-baselines3's PPO refuses"):
        validate_trial(base, {"algo.batch_size": 1}, "search space algo.batch_size=1")


ROLLOUT = 64 * 4  # the smoke PPO: n_steps 64 on 4 envs


def _checkpoint_steps(run: Path) -> list[int]:
    return sorted(int(p.name.split("_")[-2]) for p in (run / "checkpoints").glob("rl_model_*_steps.zip"))


def test_ppo_checkpoints_lie_on_rollouts_so_a_resume_ends_where_an_uninterrupted_run_does(tmp_path: Path):
    """A checkpoint falling due mid-rollout (every 1000 steps; rollouts of 256) is written at the next rollout
    start (1024). Resumed from it to 2000 steps, the run ends at 2048 — where one uninterrupted run to 2000 ends
    (SB3 rounds PPO up to whole rollouts) — not at 1000 + 4·256 = 2024."""
    common = ["--smoke", "--runs-dir", str(tmp_path), "--name", "p", "--set", "train.progress_bar=false",
              "--set", "train.checkpoint_freq=1000", "--set", "train.eval_freq=0"]
    res = run_cli(*common, "--set", "train.total_timesteps=1100")
    assert res.returncode == 0, res.stdout + res.stderr
    run = tmp_path / "p"
    assert _checkpoint_steps(run) == [1024, 1280]  # 1100 rounded up to 5 rollouts
    for f in (run / "checkpoints").glob("rl_model_*1280_steps.*"):
        f.unlink()
    res = run_cli("--resume", str(run), "--set", "train.total_timesteps=2000", "--set", "train.progress_bar=false")
    assert res.returncode == 0, res.stdout + res.stderr
    assert "resuming from checkpoint rl_model_1024_steps.zip at 1024 timesteps" in res.stdout
    m = metrics(run)
    assert m["num_timesteps"] == 2048 and m["status"] == "complete"
    assert all(n % ROLLOUT == 0 for n in _checkpoint_steps(run)), _checkpoint_steps(run)


def test_an_interrupted_ppo_saves_on_a_rollout_boundary(tmp_path: Path):
    """Ctrl-C at any moment: the checkpoint is at the start of the rollout being collected (its policy), and the
    resumed run ends at the total, a whole number of rollouts."""
    total = 16 * ROLLOUT
    proc = subprocess.Popen([sys.executable, str(REPO / "train.py"), "--smoke", "--runs-dir", str(tmp_path),
                             "--name", "p", "--set", f"train.total_timesteps={total}", "--set", "train.eval_freq=0",
                             "--set", "train.progress_bar=false"],
                            cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            preexec_fn=as_at_a_terminal)
    run = tmp_path / "p"
    first = run / "checkpoints" / "rl_model_vecnormalize_1024_steps.pkl"
    deadline = time.time() + 180
    while not first.is_file() and proc.poll() is None and time.time() < deadline:
        time.sleep(0.05)
    assert proc.poll() is None and first.is_file(), "no checkpoint to interrupt after"
    time.sleep(0.7)  # somewhere inside a later rollout
    proc.send_signal(signal.SIGINT)
    out, _ = proc.communicate(timeout=120)
    assert proc.returncode == 130, out
    m = metrics(run)
    assert m["status"] == "interrupted" and m["num_timesteps"] % ROLLOUT == 0, m["num_timesteps"]
    assert all(n % ROLLOUT == 0 for n in _checkpoint_steps(run)), _checkpoint_steps(run)
    res = run_cli("--resume", str(run), "--set", "train.progress_bar=false")
    assert res.returncode == 0, res.stdout + res.stderr
    assert metrics(run)["num_timesteps"] == total


@pytest.mark.parametrize("agent", ["ppo", "sac"])
def test_an_observation_without_a_unit_sun_vector_is_refused_not_flown_as_nan(agent):
    """The agents' Sun-relative features divide by the Sun vector's R-S part: all zeros gave NaN actions."""
    policy = load_rl_policy(REPO / "agents" / "released" / agent)
    obs = np.zeros((3, OBS_DIM))
    obs[:, OBS_SUN.start + 1] = 1.0
    obs[2, OBS_SUN] = 0.0
    with pytest.raises(ValueError, match=r"observation 2: obs\[8:11\], the unit vector to the Sun, has norm 0"):
        policy.predict(obs)
