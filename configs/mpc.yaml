# Receding-horizon convex MPC (agents/policies/mpc.py, registry name "mpc", behind the navigation filter).
# Every physical number (thrust F, mass, station, window, force model, control interval) comes from the env config;
# these are the controller's own settings, the same for every scenario.
horizon_days: 1.0        # prediction/control horizon (N = 48 intervals of 1800 s); 2 d / 4 d: ΔV −0.4 % / −0.5 % over a year at 2.2× / 4.9× the time
failure_horizon_days: 2.0  # thrusters: the horizon of every plan after an announced failure (null: horizon_days)
replan_hours: 3.0        # re-plan every 3 h (6 control intervals of 1800 s); 1.5 h or 6 h: ΔV within 0.2 %
target_fraction: 0.5     # error target = 0.5 x the window half-widths (±0.05° in the default ±0.1° window) ...
nav_margin_deg: 0.004    # ... minus this margin for navigation and prediction error (max errors over a year: 0.0460°)
lon_target_fraction: null    # per-axis targets instead of target_fraction (null: target_fraction);
lat_target_fraction: null    # mpc_lat022.yaml holds latitude to 0.26 x the half-width (±0.022°)
slack_weight: 10.0       # cost of 1 m of target violation per sample, in mm/s of Δv (L1 slack: always feasible)
planning_force_model: null   # null: the env's own force model for the free-motion prediction
planning_rtol: 1.0e-10
planning_atol_m: 1.0e-2
solver_max_iter: 100
solver_tol: 1.0e-7
solver_refine_max_iter: 0    # Clarabel iterative refinement off: ~40 % less per interior-point iteration; the program
                             # is scaled (positions in km) so that the plans stay within 6e-5 m/s of the original
                             # form's (benchmarks/bench_mpc.py); a solve that fails is retried once with the default 10
