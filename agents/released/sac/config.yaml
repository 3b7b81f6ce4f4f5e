# Resolved train.py config: every key with its value (agents/rl/config.py, docs/training.md)
env:
  station_lon_deg: 143.0
  station_lat_deg: 0.0
  station_radius_m: 42165750.0
  geostationary: true
  epoch: '2024-03-21T12:00:00Z'
  epoch_range_days: 365.0
  episode_days: 120.0
  control_interval_s: 1800.0
  spacecraft: next-ets
  force_model: full
  window:
    lon_halfwidth_deg: 0.1
    lat_halfwidth_deg: 0.1
    radial_halfwidth_m: null
  gps_noise:
    radial_m: 15.0
    along_m: 2.5
    cross_m: 2.5
    radial_mps: 0.05
    along_mps: 0.05
    cross_mps: 0.05
  injection: gps
  injection_offset:
  - 0.0
  - 0.0
  - 0.0
  - 0.0
  - 0.0
  - 0.0
  action_mode: throttle
  action_frame: RSW
  reward:
    alive: 3.0
    dv_weight: 2.5
    deviation_weight: 4.0
    outside_weight: 2.0
    exit_penalty: 10.0
    deviation_free: 0.0
    lon_factor: 0.5
    band: 0.3
    band_weight: 2.0
  terminate_on_exit: true
  integrator:
    rtol: 1.0e-13
    atol_position_m: 0.0001
    atol_velocity_mps: 1.0e-08
    atol_mass_kg: 1.0e-06
    max_step_s: 21600.0
    max_steps: 5000000
obs:
  filter: kalman
  mask:
  - time_frac
  - propellant_used
  filter_accel_sigma_mps2: 5.0e-07
  filter_bias_walk_mps2: 1.0e-07
  filter_natural_accel: true
  ivec_sun: true
  evec_sun: false
  drift: true
  age_days: 3.0
act:
  deadzone: 0.1
  deadzone_rescale: true
  accel_unit: next-ets
  power: 1.0
  axis_scale:
  - 1.0
  - 1.0
  - 1.0
  w_phase: 16.0
  s_phase: 0.0
  w_smooth_days: 0.0
algo:
  name: sac
  policy: MlpPolicy
  learning_rate: 0.0001
  buffer_size: 300000
  learning_starts: 10000
  batch_size: 256
  tau: 0.005
  gamma: 0.995
  train_freq: 1
  gradient_steps: 2
  action_noise: null
  replay_buffer_class: null
  replay_buffer_kwargs: null
  optimize_memory_usage: false
  n_steps: 1
  ent_coef: 0.001
  target_update_interval: 1
  target_entropy: -6.0
  use_sde: false
  sde_sample_freq: -1
  use_sde_at_warmup: false
  stats_window_size: 100
  policy_kwargs:
    net_arch:
    - 128
    - 128
    activation_fn: relu
    log_std_init: null
train:
  total_timesteps: 500000
  num_envs: 16
  env_mix:
  - {}
  - episode_days: 6.0
  seed: 2
  device: cpu
  torch_threads: 1
  normalize_obs: true
  normalize_reward: true
  clip_obs: 10.0
  clip_reward: 10.0
  eval_freq: 50000
  eval_episodes: 8
  eval_seed: 1000000
  eval_env:
    epoch: '2025-04-01T00:00:00Z'
    epoch_range_days: 180.0
  checkpoint_freq: 250000
  keep_replay_buffers: 1
  log_interval: 1
  progress_bar: false
  smooth_arcs: 10.0
  smooth_s: 3.0
  smooth_after_days: 1.0
