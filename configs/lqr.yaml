# LQR station keeping for the default GeoSK-v0 scenario (Next-ETS, 75 mN on 4500 kg, at 143°E; `evaluate.py --policy lqr`).
# agents/policies/lqr.py: LQRConfig; unknown keys raise. Keys not shown take the defaults of configs/lqr_seed002.yaml.
#   from agents.policies.lqr import LQRPolicy; policy = LQRPolicy(env.unwrapped.config, "configs/lqr.yaml")
# Why these differ from the Mandı & Salamcı tuning (measured, docs/baselines.md):
# * reference: natural — the leader is the circular orbit that is synchronous in the model (42 164.69 km with J2),
#   not the station point (42 165.75 km), whose hover costs 2.5e-5 m/s² radially: more than this thruster's
#   1.7e-5 m/s² (the Mandı & Salamcı tuning saturates and leaves the window within a day here).
# * feedforward: false, slow bias — cancelling the luni-solar tidal acceleration at every instant (feed-forward or a
#   fast bias estimate) costs 220-420 m/s/yr; a loose loop lets the periodic motion ride inside the window and
#   corrects the secular drift only.
model: cw
reference: natural
feedforward: false
position_sigma_m: 10000.0
velocity_sigma_mps: 1.0
accel_sigma_mps2: 1.0e-6
process_accel_sigma_mps2: 1.0e-8
bias_walk_sigma_mps2: 1.0e-10
