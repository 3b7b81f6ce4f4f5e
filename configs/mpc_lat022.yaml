# The MPC of configs/mpc.yaml held to the released PPO's latitude (registry name "mpc-lat022"): the yardstick at the
# agent's own error bounds, largest errors 0.046° / 0.022° against the PPO's 0.0496° / 0.022° on test. Everything
# else as configs/mpc.yaml.
horizon_days: 1.0        # prediction/control horizon (N = 48 intervals of 1800 s); 2 d / 4 d: ΔV −0.4 % / −0.5 % over a year at 2.2× / 4.9× the time
failure_horizon_days: 2.0  # thrusters: the horizon of every plan after an announced failure (null: horizon_days)
replan_hours: 3.0        # re-plan every 3 h (6 control intervals of 1800 s); 1.5 h or 6 h: ΔV within 0.2 %
target_fraction: 0.5     # longitude: ±0.05° − 0.004°, as configs/mpc.yaml
lat_target_fraction: 0.26   # latitude: 0.26 × 0.1° − 0.004° = ±0.022°, the released PPO's largest latitude error
nav_margin_deg: 0.004    # subtracted from both targets for navigation and prediction error
slack_weight: 10.0       # cost of 1 m of target violation per sample, in mm/s of Δv (L1 slack: always feasible)
planning_force_model: null   # null: the env's own force model for the free-motion prediction
planning_rtol: 1.0e-10
planning_atol_m: 1.0e-2
solver_max_iter: 100
solver_tol: 1.0e-7
solver_refine_max_iter: 0    # Clarabel iterative refinement off: ~40 % less per interior-point iteration; the program
                             # is scaled (positions in km) so that the plans stay within 6e-5 m/s of the original
                             # form's (benchmarks/bench_mpc.py); a solve that fails is retried once with the default 10
