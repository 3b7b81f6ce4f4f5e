# The benchmark's scenario suites (docs/benchmark.md): each scenario is configs/scenarios/<name>.yaml, a GeoSK-v0
# config (GeoSKConfig keys only, so a training config can start from it with `env: {config: ...}`). Evaluated,
# a scenario runs from its `epoch` for its `episode_days` with epoch_range_days = 0 and no termination on exit.
#
#   python evaluate.py --suite test                 # every baseline and released agent, seeds 0,1,2
#
# The protocol: every choice (model, reward, hyperparameters) is made on `train` and `validation`; `test` is run
# for a release, and a published result names the suite, the seeds and the command.
train:
  description: >-
    The distribution train.py samples from (configs/ppo.yaml, configs/sac.yaml): Next-ETS at 143°E, start
    epochs over the year from 2024-03-21 (evaluated: from 2024-03-21, the default scenario).
  scenarios: [train-143e-2024]
validation:
  description: >-
    Model, reward and hyperparameter selection: the training runs' held-out epochs (2025-04-01 on) and a second
    station and spacecraft (Eutelsat 115 West B at 115°W, 2026).
  scenarios: [val-143e-2025, val-115w-2026-eutelsat]
test:
  description: >-
    Held out, run for a release: six one-year scenarios starting in 2027-2034 (years no train or validation
    scenario covers, across the lunar node cycle), at four longitudes no other suite has (75°E, 13°E, 105°W,
    30°W) besides 143°E, with Next-ETS, Eutelsat 115 West B and an SPT-100 Hall-thruster spacecraft found in no
    other suite.
  scenarios: [test-143e-2027, test-143e-2034, test-75e-2029, test-13e-2031-eutelsat, test-105w-2028-spt100,
              test-30w-2032-spt100]
# The operations track (docs/operations.md): GeoSK-Ops-v0's fixed on/off thrusters, firing rules, eclipses, execution
# errors and model uncertainty, with failures and navigation outages per scenario. The same protocol and held-out
# rule as above, among these three suites.
#
#   python evaluate.py --suite ops-test          # its default policies: `policies` (the baselines that fly thrusters)
ops-train:
  description: >-
    GeoSK-Ops-v0 on the train scenario (Next-ETS at 143°E, start epochs over the year from 2024-03-21), with and
    without a thruster failing at a drawn time.
  scenarios: [ops-train-143e-2024, ops-train-143e-2024-failure]
  policies: [mpc]
ops-validation:
  description: >-
    Selection: 143°E from 2025-04-01 with sparse GPS fixes and an outage; Eutelsat 115 West B at 115°W, 2026,
    a thruster failing on day 120.
  scenarios: [ops-val-143e-2025, ops-val-115w-2026-eutelsat-failure]
  policies: [mpc]
ops-test:
  description: >-
    Held out, run for a release: six one-year scenarios in 2027-2034 at the GeoSK-v0 test suite's stations and
    spacecraft, two with a thruster failing (a given one on a given day, and a drawn one at a drawn time), two
    with twice GeoSK-Ops-v0's model uncertainty, two with sparse GPS fixes (one with two outages).
  scenarios: [ops-test-143e-2027, ops-test-75e-2029-outages, ops-test-13e-2031-eutelsat-failure,
              ops-test-105w-2028-spt100-failure, ops-test-30w-2032-spt100-uncertain, ops-test-143e-2034-uncertain]
  policies: [mpc]
# Left out of a suite run's default policy set (`--policy` still runs them), with the reason, chosen on the train
# scenario (the default one-year evaluation, docs/reports/year). Not a suite.
left_out_by_default:
  tpm-case2: "leaves the window on the train scenario (up to 138 violations, 0.163 deg; the 'b' variant holds it)"
  tpm-case3: "leaves the window on the train scenario (up to 463 violations, 0.288 deg; the 'b' variant holds it)"
  tpm-case2+nav: "leaves the window on the train scenario (up to 106 violations; tpm-case2b+nav holds it)"
  tpm-case1b: >-
    costlier on the train scenario than tpm-case1+nav at similar errors (116.2 vs 72.1 m/s/yr, 0.015 vs 0.021 deg);
    tpm-case1, the method as published, stays
  mpc-lat022: >-
    a second MPC (the released PPO's latitude bound) would add ~4 min to the suite's ~20; its own test run:
    evaluate.py --suite test --policy mpc-lat022 --out docs/reports/test-mpc-lat022
