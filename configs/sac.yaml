# SAC on GeoSK-v0: `python train.py --config configs/sac.yaml`. Every key shown; docs/training.md explains them.
# Override any key on the command line: --set algo.learning_rate=1e-4 --set env.episode_days=30
env:                          # GeoSK-v0 keyword arguments (docs/environment.md "Arguments"); the rest keep the env defaults
  epoch: "2024-03-21T12:00:00Z"
  epoch_range_days: 365.0     # start epochs over a year: every Sun/Moon geometry and eclipse season
  episode_days: 120.0         # inclination grows ~0.9 deg/yr: uncontrolled, the latitude leaves at ~40 days;
                              # 60-day episodes trained a policy that lost latitude at day 67 of a year
  terminate_on_exit: true     # leaving the window ends the episode (with reward.exit_penalty)
  reward:                     # GeoSK-v0 reward terms (docs/environment.md "Rewards"); outside_weight 2, exit_penalty 10 kept
    alive: 3.0                # above the worst per-step dV cost (2.5): with 1, the shaped reward taught SAC to leave
    dv_weight: 2.5            # PPO's weight; the env default (1) let the released 2026-12-15 SAC spend 7.7x the ideal
    deviation_weight: 4.0     # x^2 cost from the station point on (deviation_free 0), 4 at the edge in latitude ...
    lon_factor: 0.5           # ... and 2 in longitude: weight 2 on both held 0.033 deg / 0.050 deg (docs/rl.md)
    deviation_free: 0.0
    band: 0.3                 # each axis beyond 0.3 of the half-width (0.03 deg) costs band_weight per step: the
    band_weight: 2.0          # the released SAC holds 0.029 deg in latitude (weight 1: 0.055 deg; docs/rl.md)
obs:                          # what the network sees; the same pipeline runs at evaluation (agents/rl/obs.py)
  filter: kalman              # constant-gain CW filter: the GPS velocity noise (0.05 m/s) would swamp obs[3:6]
  mask: [time_frac, propellant_used]   # set to 0: both depend on the episode length (evaluation runs a year)
  filter_accel_sigma_mps2: 5.0e-7
  filter_bias_walk_mps2: 1.0e-7
  filter_natural_accel: true
  ivec_sun: true              # append the inclination vector in the Sun frame (2 entries; for act.w_phase)
  evec_sun: false             # append the eccentricity vector in the Sun frame (2 entries)
  drift: true                 # append the mean longitude drift rate (1 entry; the released PPO's input)
  age_days: 3.0               # c > 0: append the episode age, capped at c days (0: off; read by smooth_after_days)
act:                          # network action -> env action; the same transform runs at evaluation (agents/rl/act.py)
  deadzone: 0.1               # per component |a| <= deadzone -> coast, above rescaled onto (0, 1] (0: off)
  deadzone_rescale: true      # false: above the dead zone a is kept (smallest thrust = deadzone)
  accel_unit: next-ets        # an action of 1 is Next-ETS's F/m0 on every spacecraft (null: each one's own thrust)
  power: 1.0                  # per component sign(a)|a|^power after the dead zone: small outputs thrust little (1: off)
  axis_scale: [1.0, 1.0, 1.0]   # R, S, W components times these, each in [0, 1] (0 removes an axis)
  w_phase: 16.0               # k > 0: R and W outputs = a direction for the inclination vector, flown as
                              # cross-track arcs A·sign(c)|c|^k at the orbit phase it sets (0: off)
  s_phase: 0.0                # k > 0: two more network outputs, a direction for the eccentricity vector, flown as
                              # along-track arcs B·sign(c)|c|^k added to the S throttle (0: off; needs obs.evec_sun)
  w_smooth_days: 0.0          # tau > 0 (days): the arcs fly an exponential average of w, shown to the network (0: off)
algo:                         # any keyword of SB3's SAC (the run's config.yaml lists them all); shown: ours
  name: sac
  policy: MlpPolicy
  learning_rate: 1.0e-4       # 3e-4 peaked at 200 k steps and fell (docs/rl.md); 1e-4 still rose at 500 k
  buffer_size: 300000         # ~60 MB in memory and in the replay-buffer checkpoint
  learning_starts: 10000
  batch_size: 256
  tau: 0.005
  gamma: 0.995                # horizon ~200 steps (4 days): a drift takes days to leave the window
  train_freq: 1               # every vectorized step (num_envs env steps) ...
  gradient_steps: 2           # ... two gradient steps: one update per 8 env steps with 16 envs
  ent_coef: 0.001             # fixed: the learned coefficient (auto, target entropy -6) kept the thrust high (7.7x the ideal)
  target_entropy: -6.0        # used only with ent_coef auto
  use_sde: false
  sde_sample_freq: -1
  policy_kwargs:
    net_arch: [128, 128]      # actor and both critics ([256, 256] ran at half the speed)
    activation_fn: relu
    log_std_init: null        # SB3's SAC uses it only with use_sde
train:
  total_timesteps: 500000     # SAC is gradient-bound: 326-516 steps/s beside one or two PPO runs on 2 cores (16-26 min)
  num_envs: 16
  env_mix:                    # half the envs fly 6-day episodes (many episode starts), as the PPO's
    - {}
    - {episode_days: 6.0}
  seed: 2                     # the released agent's training seed, chosen on validation by the release rule (docs/benchmark.md)
  device: cpu
  torch_threads: 1            # 2 threads ran 8x slower: torch's spinning threads fight the env kernel's
  normalize_obs: true
  normalize_reward: true
  clip_obs: 10.0
  clip_reward: 10.0
  eval_freq: 50000
  eval_episodes: 8
  eval_seed: 1000000          # held-out GPS noise and injection errors
  eval_env:                   # held-out start epochs: after the training year
    epoch: "2025-04-01T00:00:00Z"
    epoch_range_days: 180.0
  checkpoint_freq: 250000
  keep_replay_buffers: 1
  log_interval: 1
  progress_bar: true
  smooth_arcs: 10.0           # lambda > 0 (needs act.w_phase): CAPS loss on the arc commands over the replay pairs (0: off);
                              # without it the arc SAC left the window; the PPO's 100 / 30 froze it
  smooth_s: 3.0               # lambda_S > 0: the same on the S output (0: off)
  smooth_after_days: 1.0      # leaves out pairs younger than this (reads obs episode_age: needs obs.age_days >= it)
