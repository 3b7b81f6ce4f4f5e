# Suite `ops-test` (held out): the SPT-100 spacecraft at 30°W from 2032-12-21, thrust and SRP known to twice
# GeoSK-Ops-v0's uncertainty.
station_lon_deg: -30.0
epoch: "2032-12-21T12:00:00Z"
episode_days: 365.0
spacecraft:
  mass_kg: 3000.0
  area_m2: 60.0
  cr: 1.3
  thrust_n: 0.083
  isp_s: 1600.0
  propellant_kg: 330.0
thrusters: {layout: anti-nadir-4, cant_deg: 45.0, slew_deg: 10.0}
action_mode: pulse
firing: {min_on_s: 600.0, min_off_s: 1800.0, max_per_day: 4}
eclipse_no_fire: {min_power_fraction: 0.5}
execution_errors: {magnitude_sigma: 0.02, pointing_sigma_deg: 0.5}
model_uncertainty: {thrust_scale: [0.9, 1.1], srp_scale: [0.8, 1.2]}   # twice GeoSK-Ops-v0's ranges
