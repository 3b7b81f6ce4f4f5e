# Suite `ops-test` (held out): the SPT-100 spacecraft (test-105w-2028-spt100.yaml) at 105°W from 2028-03-21, one
# thruster failing at a drawn time in days 60-300 (which one drawn too; announced).
station_lon_deg: -105.0
epoch: "2028-03-21T12:00:00Z"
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
model_uncertainty: {thrust_scale: [0.95, 1.05], srp_scale: [0.9, 1.1]}
failures: {thruster: "", day_range: [60.0, 300.0], announced: true}
