# Suite `validation`: another station and spacecraft for model selection (not the held-out test ones): Eutelsat
# 115 West B at its own station, 115°W (Mandı & Salamcı), one year from 2026-01-01. GPS injection error as every scenario.
station_lon_deg: -115.0
epoch: "2026-01-01T00:00:00Z"
episode_days: 365.0
spacecraft: eutelsat-115wb
