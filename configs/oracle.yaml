# The true-state controller `oracle` (agents/policies/oracle.py): a reference, not a bound and not ranked. It reads the env's true
# state (agents.benchmark.episodes.run_episode's truth hook) and flies two cross-track arcs a day with the in-plane
# corrections folded in. Keys: agents.policies.oracle.OracleConfig.
error_target_deg: 0.05   # |longitude| and |latitude| errors it plans to hold (half the ±0.1° window)
ecc_fraction: 0.6        # share of the longitude target given to the ±2e libration of the SRP e circle
lon_time_days: 3.0       # mean longitude brought back to 0 in this time (1.5 d: max|lon| 0.041 instead of 0.048 deg, +0.1 m/s/yr; needed for a 0.03 deg target)
inc_step_deg: 0.001      # max inclination correction per plan beyond the secular feed-forward
ecc_step: 1.5e-5         # max eccentricity correction per plan
inc_gain: 0.25           # share of the inclination error (beyond the feed-forward) corrected per plan
ecc_gain: 0.15           # share of the eccentricity error corrected per plan
sample_s: 600.0          # prediction output step of the mean-element fit
