# LQR for the Mandı & Salamcı case (Eutelsat 115 West B, configs/eutelsat_115wb.yaml): hold the station point from 0.4 km.
# agents/policies/lqr.py: LQRConfig; unknown keys raise. Every key shown with its default (these ARE the dataclass defaults).
#   from agents.policies.lqr import LQRPolicy; policy = LQRPolicy(env.unwrapped.config, "configs/lqr_seed002.yaml")
model: cw                       # cw (Clohessy-Wiltshire) | ss (Schweighart-Sedwick J2)
omega_rad_s: 7.2921159e-5       # station angular rate, 2*pi / sidereal day
j2: 1.0826266835531513e-3       # SS only: -sqrt(5) * C20 (EGM96, normalized C20 = -0.484165371736e-3)
r_earth_m: 6378136.3            # SS only (EGM96)
inclination_ref_deg: 0.0        # SS only
position_sigma_m: 30.0          # Bryson's rule: Q = diag(1/sigma_pos^2 x3, 1/sigma_vel^2 x3)
velocity_sigma_mps: 0.01
accel_sigma_mps2: 1.0e-5        # R = I / sigma_acc^2, u = control acceleration [m/s^2]
horizon_steps: 0                # 0: steady-state gain (solve_discrete_are); N > 0: finite-horizon recursion
terminal_weight: 1.0            # finite horizon: S_N = terminal_weight * Q
observer: true                  # constant-gain (steady-state Kalman) observer on the model, GPS sigmas from the env
estimate_bias: true             # estimate and cancel a constant acceleration bias (integral action)
process_accel_sigma_mps2: 2.0e-7
bias_walk_sigma_mps2: 1.0e-7    # per control step
min_sigma_m: 1.0                # floors on the GPS sigmas the observer uses (noise-free runs)
min_sigma_mps: 1.0e-3
feedforward: true               # cancel the modelled hover acceleration of the station point (central, J2, Sun, Moon)
reference: station              # station (hold the station point) | natural (leader on the model's synchronous orbit)
