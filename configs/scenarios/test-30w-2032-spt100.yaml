# Suite `test` (held out): the SPT-100 spacecraft of test-105w-2028-spt100 at 30°W (an Atlantic slot: strong E–W
# drift, |sin 2(λ − λ22)| ≈ 0.55), one year from 2032-12-21 12:00 UTC (starts at the December solstice).
station_lon_deg: -30.0
epoch: "2032-12-21T12:00:00Z"
episode_days: 365.0
spacecraft:
  mass_kg: 3000.0
  area_m2: 60.0
  cr: 1.3
  thrust_n: 0.083
  isp_s: 1600.0
  propellant_kg: 330.0   # our assumption (the Next-ETS load); one year takes ~10 kg of it
