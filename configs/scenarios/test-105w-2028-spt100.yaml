# Suite `test` (held out): a spacecraft in no other suite and a new longitude (105°W, near the western stable
# point). An SSL-1300-class satellite with SPT-100 Hall thrusters (docs/benchmark.md "Spacecraft"): thrust 83 mN,
# Isp 1600 s (Fakel SPT-100B, Mitrofanova et al., IEPC-2011-041); mass 3000 kg at beginning of life in GEO,
# area 60 m² and Cr 1.3 are our assumptions (no preset: the mapping is the scenario's). One year from 2028-03-21.
station_lon_deg: -105.0
epoch: "2028-03-21T12:00:00Z"
episode_days: 365.0
spacecraft:
  mass_kg: 3000.0
  area_m2: 60.0
  cr: 1.3
  thrust_n: 0.083
  isp_s: 1600.0
  propellant_kg: 330.0   # our assumption (the Next-ETS load); one year takes ~10 kg of it
