# Suite `ops-test` (held out): Eutelsat 115 West B at 13°E from 2031-01-01, its south-west thruster failing on
# day 150 (announced).
station_lon_deg: 13.0
epoch: "2031-01-01T00:00:00Z"
episode_days: 365.0
spacecraft: eutelsat-115wb
thrusters: {layout: anti-nadir-4, cant_deg: 45.0, slew_deg: 10.0}
action_mode: pulse
firing: {min_on_s: 600.0, min_off_s: 1800.0, max_per_day: 4}
eclipse_no_fire: {min_power_fraction: 0.5}
execution_errors: {magnitude_sigma: 0.02, pointing_sigma_deg: 0.5}
model_uncertainty: {thrust_scale: [0.95, 1.05], srp_scale: [0.9, 1.1]}
failures: {thruster: SW, at_day: 150.0, announced: true}
