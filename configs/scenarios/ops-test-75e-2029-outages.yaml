# Suite `ops-test` (held out): Next-ETS at 75°E from 2029-09-23, a GPS fix every 2nd step and two navigation
# outages (2 days and 3 days).
station_lon_deg: 75.0
epoch: "2029-09-23T00:00:00Z"
episode_days: 365.0
spacecraft: next-ets
thrusters: {layout: anti-nadir-4, cant_deg: 45.0, slew_deg: 10.0}
action_mode: pulse
firing: {min_on_s: 600.0, min_off_s: 1800.0, max_per_day: 4}
eclipse_no_fire: {min_power_fraction: 0.5}
execution_errors: {magnitude_sigma: 0.02, pointing_sigma_deg: 0.5}
model_uncertainty: {thrust_scale: [0.95, 1.05], srp_scale: [0.9, 1.1]}
navigation: {fix_every: 2, outages: [[60.0, 62.0], [250.0, 253.0]]}
