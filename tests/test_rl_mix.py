"""agents/rl/mix.py, ``train.env_mix``: the concatenated env is the group envs side by side, step for step; the
config is validated at the edge; a run without the key trains as before; a mixed run trains, resumes, reloads and
is evaluated like any other (smoke sizes: 4 envs, 1-day episodes of 48 steps)."""
from __future__ import annotations

import json
import pickle
import re
from pathlib import Path

import numpy as np
import pytest
import torch
import yaml
from stable_baselines3.common.vec_env import VecMonitor, VecNormalize

from agents.rl.act import ActConfig
from agents.rl.cli import main as train_main
from agents.rl.config import RunConfig, TrainSettings, load_run_config
from agents.rl.mix import MixVecEnv, group_sizes
from agents.rl.policy import load_rl_policy
from agents.rl.train import _new_model, _obs_vec_env, make_train_env, make_vec_env
from geosk_env.config import GeoSKConfig

REPO = Path(__file__).resolve().parents[1]
# two groups: the home scenario, and Eutelsat 115 West B at 170°W (a station and spacecraft no other test flies)
MIX = "train.env_mix=[{}, {station_lon_deg: -170.0, spacecraft: eutelsat-115wb}]"
PLAIN = ["train.normalize_obs=false", "train.normalize_reward=false"]  # VecMonitor only: the envs' own numbers


def _mix_cfg(*sets: str) -> RunConfig:
    return load_run_config(None, [MIX, "act.accel_unit=next-ets", "act.deadzone=0.1", *sets], smoke=True)


def _step_all(venvs, actions):
    outs = [v.step(a) for v, a in zip(venvs, actions)]
    obs = np.concatenate([o[0] for o in outs])
    rew = np.concatenate([o[1] for o in outs])
    done = np.concatenate([o[2] for o in outs])
    infos = [i for o in outs for i in o[3]]
    return obs, rew, done, infos


def test_mix_is_the_group_envs_side_by_side():
    """MixVecEnv (seeded as SB3 seeds it, through VecMonitor) = the groups' own envs seeded seed + offset, across an
    episode boundary: observations (each group's filter and act unit), rewards, dones, terminal observations."""
    cfg = _mix_cfg(*PLAIN)
    groups = cfg.mix_groups()
    assert [(c.station_lon_deg, c.spacecraft, n, off) for c, n, off in groups] == [
        (143.0, "next-ets", 2, 0), (-170.0, "eutelsat-115wb", 2, 2)]
    venv = make_train_env(cfg, None)
    assert isinstance(venv, VecMonitor) and isinstance(venv.venv, MixVecEnv)
    mix = venv.venv
    sep = [_obs_vec_env(cfg, c, n, cfg.train.seed + off) for c, n, off in groups]
    assert [v.pipeline.act.scale for v in mix.venvs] == [1.0, pytest.approx(1 / 4.49, rel=1e-2)]
    assert mix.venvs[1].pipeline.filter.accel_unit != mix.venvs[0].pipeline.filter.accel_unit  # Eutelsat's F/m0
    seed = 11  # what SB3's set_random_seed does to the training env; each group then gets seed + its offset
    expect_seeds = [s for g, (_, _, off) in zip(sep, groups) for s in g.seed(seed + off)]
    assert venv.seed(seed) == expect_seeds == [11, 12, 13, 14]
    x = venv.reset()
    np.testing.assert_array_equal(x, np.concatenate([g.reset() for g in sep]))
    assert not np.allclose(x[0], x[2])  # the groups fly other stations and draw other streams
    rng = np.random.default_rng(0)
    ended: set[int] = set()
    for k in range(52):
        a = rng.uniform(-1.0, 1.0, (4, 3)).astype(np.float32)
        obs, rew, done, infos = venv.step(a)
        e_obs, e_rew, e_done, e_infos = _step_all(sep, [a[:2], a[2:]])
        np.testing.assert_array_equal(obs, e_obs, err_msg=str(k))
        np.testing.assert_array_equal(rew, e_rew, err_msg=str(k))
        np.testing.assert_array_equal(done, e_done, err_msg=str(k))
        for i in np.flatnonzero(done):
            np.testing.assert_array_equal(infos[i]["terminal_observation"], e_infos[i]["terminal_observation"])
            assert infos[i]["dv_total_mps"] == e_infos[i]["dv_total_mps"] and "episode" in infos[i]  # VecMonitor's
            ended.add(int(i))
    assert ended == {0, 1, 2, 3}  # every env crossed an episode end (at 48 steps, or earlier out of the window)
    # per-env calls go to the group owning the env, in the order asked
    lons = [c.station_lon_deg for c in mix.get_attr("config")]
    assert lons == [143.0, 143.0, -170.0, -170.0]
    assert [c.station_lon_deg for c in mix.get_attr("config", indices=[3, 0])] == [-170.0, 143.0]
    assert mix.env_is_wrapped(VecMonitor) == [False] * 4
    with pytest.raises(IndexError, match="env index 4 out of range"):
        mix.get_attr("config", indices=[4])
    venv.close()


def test_one_group_mix_and_split_groups_equal_the_unmixed_env():
    """``[{}]`` and ``[{}, {}]`` are ``env:`` again: the same envs with the same seeds (env i: seed + i) as no mix."""
    plain = load_run_config(None, PLAIN, smoke=True)
    ref = make_vec_env(plain, plain.env, 4, 0, None)
    mixes = [make_train_env(load_run_config(None, [f"train.env_mix={m}", *PLAIN], smoke=True), None)
             for m in ("[{}]", "[{}, {}]")]
    for v in [ref, *mixes]:
        v.seed(5)
    x = ref.reset()
    for m in mixes:
        np.testing.assert_array_equal(m.reset(), x)
    rng = np.random.default_rng(1)
    for _ in range(50):
        a = rng.uniform(-0.3, 0.3, (4, 3)).astype(np.float32)
        r = ref.step(a)
        for m in mixes:
            o = m.step(a)
            for got, want in zip(o[:3], r[:3]):
                np.testing.assert_array_equal(got, want)


def _trained_params(sets: list[str]) -> list[torch.Tensor]:
    cfg = load_run_config(None, ["train.progress_bar=false", *sets], smoke=True)
    torch.set_num_threads(1)
    model = _new_model(cfg, make_train_env(cfg, None))
    model.learn(256)
    return [p.detach().clone() for p in model.policy.parameters()]


def test_without_the_key_training_is_unchanged():
    """No ``env_mix`` (null, the TrainSettings default; configs/ppo.yaml sets a mix): the envs of
    :func:`make_vec_env` as before; a PPO trained on it equals, parameter for parameter, one trained on the one-group
    mix of ``env:`` and on the same envs split in two groups (the mix is transparent to SB3: VecNormalize,
    VecMonitor, the rollout buffer and the seeding)."""
    assert TrainSettings().env_mix is None
    no_mix = load_run_config(None, ["train.env_mix=null"], smoke=True)
    assert no_mix.train.env_mix is None
    assert not isinstance(make_train_env(no_mix, None).venv.venv, MixVecEnv)
    ref = _trained_params(["train.env_mix=null"])
    for mix in ("[{}]", "[{}, {}]"):
        got = _trained_params([f"train.env_mix={mix}"])
        assert all(torch.equal(a, b) for a, b in zip(got, ref)), mix
    other = _trained_params([MIX])  # and a real mix trains something else
    assert not all(torch.equal(a, b) for a, b in zip(other, ref))


@pytest.mark.parametrize("value, message", [
    ("[]", r"train env_mix must be null or a non-empty list of GeoSK-v0 override mappings .*got \[\]"),
    ("{station_lon_deg: 60.0}", r"train env_mix must be null or a non-empty list.*got \{'station_lon_deg': 60.0\}"),
    ("[143.0]", r"train env_mix\[0\] must be a mapping of GeoSK-v0 overrides .*got 143.0"),
    ("[{}, {station_lon_deg: 60.0, spacecrft: eutelsat-115wb}]",
     r"train env_mix\[1\]: unknown GeoSK config key\(s\) \['spacecrft'\]; valid keys: .*'spacecraft'"),
    ("[{spacecraft: voyager}]", r"train env_mix\[0\]: unknown spacecraft preset 'voyager'"),
    ("[{window: {lon_half: 0.1}}]", r"train env_mix\[0\]: unknown window key\(s\) \['lon_half'\]"),
    ("[{action_mode: pulse}]", r"train env_mix\[0\] sets \['action_mode'\]: these are the same for every group"),
    ("[{}, {}, {}, {}, {}]", r"train num_envs 4 leaves 1 of the 5 train env_mix groups without envs"),
    ("[{action_frame: EME2000}]", r"train env_mix\[0\] sets \['action_frame'\]"),
])
def test_bad_mix_is_a_clear_error(value, message, capsys):
    with pytest.raises(ValueError, match=message):
        load_run_config(None, [f"train.env_mix={value}"], smoke=True)
    assert train_main(["--smoke", "--set", f"train.env_mix={value}", "--print-config"]) == 2
    assert re.search(message, capsys.readouterr().err)


def test_group_sizes():
    assert group_sizes(64, 4) == [16] * 4 and group_sizes(10, 3) == [4, 3, 3] and group_sizes(3, 3) == [1, 1, 1]
    with pytest.raises(ValueError, match="num_envs 2 leaves 1 of the 3"):
        group_sizes(2, 3)


def test_mixed_smoke_run_trains_resumes_reloads_and_evaluates(tmp_path: Path, capsys):
    """train.py with a mix → config.yaml holds it → --resume rebuilds the mix → the agent loads for another
    scenario (its act scale from that spacecraft) and evaluate.py flies it."""
    from agents.benchmark.cli import main as evaluate_main

    args = ["--smoke", "--runs-dir", str(tmp_path), "--name", "mix", "--set", MIX, "--set", "act.accel_unit=next-ets",
            "--set", "train.progress_bar=false", "--set", "train.total_timesteps=1024"]
    assert train_main(args) == 0, capsys.readouterr()
    run = tmp_path / "mix"
    saved = yaml.safe_load((run / "config.yaml").read_text())
    assert saved["train"]["env_mix"] == [{}, {"station_lon_deg": -170.0, "spacecraft": "eutelsat-115wb"}]
    assert RunConfig.from_dict(saved).train.env_mix == ({}, {"station_lon_deg": -170.0, "spacecraft": "eutelsat-115wb"})
    assert train_main(["--resume", str(run), "--set", "train.total_timesteps=2048"]) == 0
    out = capsys.readouterr().out
    assert "resuming from checkpoint rl_model_1024_steps.zip" in out
    m = json.loads((run / "train_metrics.json").read_text())
    assert m["status"] == "complete" and m["num_timesteps"] == 2048
    with open(run / "vecnormalize.pkl", "rb") as fh:
        vn = pickle.load(fh)
    assert isinstance(vn, VecNormalize) and vn.obs_rms.count > 2048  # both sessions' statistics, both groups
    eutelsat = GeoSKConfig(station_lon_deg=-115.0, spacecraft="eutelsat-115wb", episode_days=1.0)
    policy = load_rl_policy(run, scenario=eutelsat)
    assert policy.act_config == ActConfig(accel_unit="next-ets", power=2, w_phase=16)  # power, w_phase: configs/ppo.yaml
    assert policy.pipeline.act.scale == pytest.approx(1 / 4.49, rel=1e-2)
    assert policy.env_config.station_lon_deg == -115.0  # the scenario's, not a group's
    out_dir = tmp_path / "ev"
    assert evaluate_main(["--policy", str(run), "--days", "0.5", "--seeds", "0", "--config", "eutelsat_115wb.yaml",
                          "--workers", "1", "--no-traces", "--no-report", "--quiet", "--out", str(out_dir)]) == 0
    runs = json.loads((out_dir / "metrics.json").read_text())["runs"]
    assert [r["policy"] for r in runs] == [str(run)] and np.isfinite(runs[0]["dv_mps"])
    assert runs[0]["env_config"]["spacecraft"] == "eutelsat-115wb"  # flown on the evaluated scenario
