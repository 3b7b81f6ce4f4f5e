# PPO on GeoSK-v0: `python train.py` (this file is the default): the released PPO's settings (agents/released/ppo,
# tests/test_train.py checks that they match its config.yaml). Every key shown; docs/training.md explains them, and
# the experiment journal docs/rl.md holds the runs behind each choice.
# Override any key on the command line: --set algo.learning_rate=1e-4 --set env.episode_days=30
env:                          # GeoSK-v0 keyword arguments (docs/environment.md "Arguments"); the rest keep the env defaults
  epoch: "2024-03-21T12:00:00Z"
  epoch_range_days: 365.0     # start epochs over a year: every Sun/Moon geometry and eclipse season
  episode_days: 120.0         # inclination grows ~0.9 deg/yr: uncontrolled, the latitude leaves at ~40 days;
                              # 60-day episodes trained a policy that lost latitude at day 67 of a year
  terminate_on_exit: true     # leaving the window ends the episode (with reward.exit_penalty)
  reward:                     # GeoSK-v0 reward terms (docs/environment.md "Rewards"); outside_weight 2, exit_penalty 10 kept
    alive: 2.0                # 2x the env default: an exit never pays (with power 3 it kept the window)
    dv_weight: 2.5            # ΔV counts 2.5x the env default: 1.0 held the window at 75.7 m/s/yr (docs/rl.md)
    deviation_weight: 2.0     # 0.25-0.5 with the plain x² cost let the errors reach the window edge (violations)
    deviation_free: 0.25      # no deviation cost inside a quarter of the window (0.5 let the latitude reach 0.07-0.12 deg
                              # with the arcs); 0 (x² everywhere) cost +10 %
    band: 0.5                 # each axis beyond half the window (0.05 deg) costs band_weight per step: it keeps the
    band_weight: 0.5          # longitude within 0.05 deg with the smoothed S output (docs/rl.md)
obs:                          # what the network sees; the same pipeline runs at evaluation (agents/rl/obs.py)
  filter: kalman              # constant-gain CW filter: the GPS velocity noise (0.05 m/s) would swamp obs[3:6]
  mask: [time_frac, propellant_used]   # set to 0: both depend on the episode length (evaluation runs a year)
  filter_accel_sigma_mps2: 5.0e-7
  filter_bias_walk_mps2: 1.0e-7
  filter_natural_accel: true
  ivec_sun: true              # append the inclination vector in the Sun frame (2 entries; for act.w_phase)
  evec_sun: false             # append the eccentricity vector in the Sun frame (2 entries; off: it did not help)
  drift: true                 # append the mean longitude drift rate (1 entry): every episode starts drifting
                              # 0.054 deg/day (scripts/analysis/start_drift.py); without it the first day reached 0.06-0.09 deg
  age_days: 3.0               # c > 0: append min(time since the episode start, c)/c (1 entry; 0: off): the start's
                              # drift gets its own answer with the S output smoothed (0.05-0.08 deg without)
act:                          # network action -> env action; the same transform runs at evaluation (agents/rl/act.py)
  deadzone: 0.0               # per component |a| <= deadzone -> coast, above rescaled onto (0, 1] (0: off)
  deadzone_rescale: true      # false: above the dead zone a is kept (smallest thrust = deadzone)
  accel_unit: next-ets        # an action of 1 = Next-ETS's F/m0 on every spacecraft (null: the flown one's thrust)
  power: 2.0                  # per component sign(a)|a|^power after the dead zone: small outputs thrust little (1: off)
  axis_scale: [1.0, 1.0, 1.0]   # R, S, W components times these, each in [0, 1] (0 removes an axis)
  w_phase: 16.0               # k > 0: R and W outputs = a direction for the inclination vector, flown as
                              # cross-track arcs A·sign(c)|c|^k at the orbit phase it sets (0: off); N-S efficiency
                              # 0.92-0.93 per day against the throttle agent's 0.85; k 16 with
                              # train.smooth_arcs: 0.97
  s_phase: 0.0                # k > 0: two more network outputs, a direction for the eccentricity vector, flown as
                              # along-track arcs B·sign(c)|c|^k added to the S throttle (0: off; needs obs.evec_sun)
  w_smooth_days: 0.0          # tau > 0 (days): the arcs fly an exponential average of w, shown to the network (0: off)
algo:                         # any keyword of SB3's PPO (the run's config.yaml lists them all); shown: ours
  name: ppo
  policy: MlpPolicy
  learning_rate: 1.0e-4       # or lin_<x>: x falling linearly to 0. 3e-4 peaked at 400 k steps, then the held-out score fell (docs/rl.md)
  n_steps: 128                # per env: 128 x 64 envs = 8192 steps per rollout
  batch_size: 1024
  n_epochs: 10
  gamma: 0.999                # horizon ~1 000 steps (3 weeks): the inclination builds up over weeks (0.995 lost the latitude)
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  target_kl: null
  normalize_advantage: true
  use_sde: false
  sde_sample_freq: -1
  policy_kwargs:
    net_arch: [64, 64]        # separate actor and critic MLPs of this shape
    activation_fn: tanh
    log_std_init: -1.0        # initial sigma 0.37: exploration must not burn the whole ΔV budget
train:
  total_timesteps: 4000000    # the best model came at 3.7 M steps (cost on 2 cores: docs/training.md)
  num_envs: 64
  env_mix:                    # a list of GeoSK-v0 overrides: num_envs split into one group per entry, group g runs
    - {}                      # env: + entry g with its own obs pipeline (docs/training.md "Training on a mix").
    - {episode_days: 6.0}     # Half the envs fly 6-day episodes: ~7 000 episode starts, where 120-day episodes alone
                              # give ~700 and the agents met the start's drift too late
  seed: 2                     # the released agent's training seed (seed 1: 0.051 deg in longitude; docs/rl.md)
  device: cpu
  torch_threads: 1            # 2 threads ran 8x slower: torch's spinning threads fight the env kernel's
  normalize_obs: true
  normalize_reward: true
  clip_obs: 10.0
  clip_reward: 10.0
  eval_freq: 100000
  eval_episodes: 8
  eval_seed: 1000000          # held-out GPS noise and injection errors
  eval_env:                   # held-out start epochs: after the training year
    epoch: "2025-04-01T00:00:00Z"
    epoch_range_days: 180.0
  checkpoint_freq: 250000
  keep_replay_buffers: 1
  log_interval: 1
  progress_bar: true
  smooth_arcs: 100.0          # lambda > 0: CAPS smoothness loss on the mean arc commands per step (PPO, act.w_phase; 0: off):
                              # the w direction turns 4-7 deg rms within a day instead of 12
  smooth_s: 30.0              # lambda_S > 0: the same loss on the S throttle output (PPO, act.w_phase; 0: off):
                              # the along-track waste falls from 6-9 to 3.5-4.3 m/s/yr
  smooth_after_days: 1.0      # the smoothness loss leaves out the first days of each episode (0: none)
