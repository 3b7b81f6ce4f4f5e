# Suite `ops-train`: GeoSK-Ops-v0 (docs/operations.md) on the train scenario: Next-ETS at 143°E, start epochs
# over the year from 2024-03-21 (evaluated: from 2024-03-21).
station_lon_deg: 143.0
epoch: "2024-03-21T12:00:00Z"
epoch_range_days: 365.0
episode_days: 365.0
spacecraft: next-ets
thrusters: {layout: anti-nadir-4, cant_deg: 45.0, slew_deg: 10.0}
action_mode: pulse
firing: {min_on_s: 600.0, min_off_s: 1800.0, max_per_day: 4}
eclipse_no_fire: {min_power_fraction: 0.5}
execution_errors: {magnitude_sigma: 0.02, pointing_sigma_deg: 0.5}
model_uncertainty: {thrust_scale: [0.95, 1.05], srp_scale: [0.9, 1.1]}
