# Target point method, Ikenaga et al. 2017 Case-2 weights (Table 4) with planning every 0.10 d instead of 0.15 d: the variant that
# reproduces Table 7 over a year (docs/baselines.md, 'planning interval'). Otherwise as configs/tpm_case2.yaml.
#   from agents.policies.tpm import TargetPointPolicy
#   env = gym.make("GeoSK-v0", action_mode="pulse", action_frame="EME2000", terminate_on_exit=False)
#   policy = TargetPointPolicy(env.unwrapped.config, "configs/tpm_case2.yaml")
# Weights are in EME2000, SI units (dV in m/s, deviations in m).
q_diag: [5.0e10, 5.0e10, 4.0e10]       # Q(t)
r_diag: [1.0, 1.0, 2.0]                # R(t), target epoch t1
s_diag: [1.0, 1.0, 2.0]                # S(t), target epoch t2
dt_int1_days: 0.10                     # planning interval: 0.10 d instead of Table 6's 0.15 d (docs/baselines.md)
dt_int2_days: 0.10                     # next planning after a cancelled dV
dt1_days: 0.15                         # t1 = t + dt1
dt2_days: 0.35                         # t2 = t + dt2
dv_min_mps: 1.0e-4                     # dV below this is cancelled
deadband_m: 2000.0                     # per station-RSW axis
deadband_check: predicted              # current (fix now) | predicted (fix now and free drift at t1, t2)
planning_force_model: null             # null: the env's force model; or full | sun-moon | j2 | two-body | mapping
stm_force_model: j2                    # the STM's perturbed trajectories (null: the planning model)
stm_dr_m: 100.0                        # STM finite-difference steps
stm_dv_mps: 1.0e-2
planning_rtol: 1.0e-10                 # tolerances of the planning propagations (the env: 1e-13, 1e-4 m)
planning_atol_m: 1.0e-2
