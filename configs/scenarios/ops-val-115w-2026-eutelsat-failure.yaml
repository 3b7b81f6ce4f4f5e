# Suite `ops-validation`: Eutelsat 115 West B at 115°W from 2026-01-01, its north-east thruster failing on day 120
# (announced).
station_lon_deg: -115.0
epoch: "2026-01-01T00:00:00Z"
episode_days: 365.0
spacecraft: eutelsat-115wb
thrusters: {layout: anti-nadir-4, cant_deg: 45.0, slew_deg: 10.0}
action_mode: pulse
firing: {min_on_s: 600.0, min_off_s: 1800.0, max_per_day: 4}
eclipse_no_fire: {min_power_fraction: 0.5}
execution_errors: {magnitude_sigma: 0.02, pointing_sigma_deg: 0.5}
model_uncertainty: {thrust_scale: [0.95, 1.05], srp_scale: [0.9, 1.1]}
failures: {thruster: NE, at_day: 120.0, announced: true}
