"""Evaluate station-keeping policies in GeoSK-v0 on identical scenarios and write ``DIR/metrics.json``.

    python evaluate.py --policy tpm-case1,tpm-case2,tpm-case3,lqr --days 365 --seeds 0,1,2 --out reports/baselines
    python evaluate.py --smoke                       # 2 days, seed 0: tpm-case2, lqr, tpm-case2+nav, the released agents
    python evaluate.py --policy tpm-case2b,tpm-case2b+nav,lqr,lqr-raw,lqr+nav --days 365 --out reports/nav
    python evaluate.py --suite test --out reports/test  # every policy on every test scenario, and the leaderboard

Policies: ``tpm-case1``, ``tpm-case2``, ``tpm-case3``, ``tpm-case1b``, ``tpm-case2b``, ``tpm-case3b``, ``lqr``,
``lqr-raw`` (the LQR without its observer: the raw fix), ``lqr-ss``, ``none`` (no thrust); any of these with the
suffix ``+nav`` behind the navigation filter of the RL agents (``tpm-case2b+nav``; ``lqr+nav`` = the filter in
front of ``lqr-raw``; agents/policies/nav.py); or a trained agent (a ``train.py`` run folder, a model ``.zip``, or
a released agent's name). Which wins: a name that looks like a path (it contains a ``/``, ends in ``.zip`` or
starts with ``.``) is a run folder or model file on disk; any other name is a baseline, else a released agent
(``agents/released/<name>/``) — a folder of that name in the working directory is never used: write ``./NAME``.
Each name and each seed may be given once.

Every policy runs the same scenario — the env config ``--config`` (default: GeoSK-v0's defaults, the seed-000 case
at 143°E from 2024-03-21 12:00 UTC, full force model, GPS noise) for ``--days`` from ``--epoch``, without
termination on a window exit — once per noise seed (the env seed: the same injection error and GPS noise for every
policy). A trained agent flies it too (its navigation filter rebuilt for the scenario's station, spacecraft, window
and noise); a policy brings only how its thrust is played (``action_mode``, ``action_frame``: the target point
method pulses in EME2000, an agent uses its training's), recorded per run as ``policy_env``; an agent trained with
another ``control_interval_s`` than the scenario's is refused (exit 2, naming both values).

Output ``DIR/metrics.json``: ``{"scenario": {...}, "runs": [{"policy", "seed", "days", "dv_mps_per_year",
"propellant_kg", "max_abs_lon_err_deg", "max_abs_lat_err_deg", "time_outside_window_frac", "violations", ...}],
"env_config": {the env config as flown}, "policy_env": {...}, "policy_source", ...}], "summary": [per-policy
mean/min/max/std across seeds]}``, and ``DIR/traces/<policy>_seed<k>.npz`` (per-step traces,
:class:`agents.benchmark.episodes.EpisodeTrace`) unless ``--no-traces``; then the report
(:mod:`agents.benchmark.report`): ``metrics.csv``, ``report.md``, ``report.html`` and PNG plots after seed 000's
figures. All or nothing (:mod:`agents.benchmark.staging`): everything is written into a staging folder and swapped
into ``DIR`` at the end, ``metrics.json`` last; a failed, interrupted or killed evaluation leaves ``DIR`` as it was.
Ctrl-C stops the worker processes at once and exits 130.
"""
from __future__ import annotations

import argparse
import os
import shlex
import sys
import time
from pathlib import Path

from .registry import released_agents


def _int_list(text: str) -> list[int]:
    out = []
    for part in text.split(","):
        part = part.strip()
        if not part:
            continue
        if "-" in part[1:]:
            a, b = part.split("-", 1)
            out.extend(range(int(a), int(b) + 1))
        else:
            out.append(int(part))
    if not out:
        raise argparse.ArgumentTypeError(f"no seeds in {text!r}")
    return out


def _positive(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not v > 0.0 or v != v:
        raise argparse.ArgumentTypeError(f"must be > 0, got {text!r}")
    return v


DEFAULT_BASELINES = ("tpm-case1", "tpm-case2", "tpm-case3", "tpm-case1b", "tpm-case2b", "tpm-case3b", "lqr",
             # the same behind the navigation filter (agents/policies/nav.py), and the LQR on the raw fix
             "tpm-case1+nav", "tpm-case2+nav", "tpm-case2b+nav", "lqr-raw", "lqr+nav", "mpc", "mpc-lat022", "oracle")


def default_policies() -> list[str]:
    """The classical baselines (with and without the navigation filter), then every released agent."""
    return list(DEFAULT_BASELINES) + released_agents()


# Left out of a suite run's default set (``--policy`` still runs them): on the train scenario, the default one-year
# evaluation (docs/reports/year), the first three leave the window and the fourth costs far more than another; the
# fifth is a yardstick run on its own (the suite's time).
SUITE_SKIPPED = {
    "tpm-case2": "leaves the window on the train scenario (up to 138 violations, 0.163 deg; the 'b' variant holds it)",
    "tpm-case3": "leaves the window on the train scenario (up to 463 violations, 0.288 deg; the 'b' variant holds it)",
    "tpm-case2+nav": "leaves the window on the train scenario (up to 106 violations; tpm-case2b+nav holds it)",
    "tpm-case1b": "costlier on the train scenario than tpm-case1+nav at similar errors (116.2 vs 72.1 m/s/yr, "
                  "0.015 vs 0.021 deg); tpm-case1, the method as published, stays",
    "mpc-lat022": "a second MPC (the released PPO's latitude bound) would add ~4 min to the suite's ~20; its own "
                  "test run: evaluate.py --suite test --policy mpc-lat022 --out docs/reports/test-mpc-lat022",
}


def default_suite_policies() -> list[str]:
    """``evaluate.py --suite``'s default: :func:`default_policies` without :data:`SUITE_SKIPPED` (chosen on the train
    scenario), so that the test suite runs in ~20 min on 2 cores (docs/benchmark.md "Cost")."""
    return [p for p in default_policies() if p not in SUITE_SKIPPED]


def parse_args(argv=None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter, epilog=__doc__)
    p.add_argument("--policy", default=None,
                   help="comma-separated policy names, e.g. tpm-case2b,tpm-case2b+nav,lqr-raw (NAME+nav: a baseline "
                        "behind the navigation filter; default: the baselines and the released agents, "
                        f"{','.join(default_policies())}; with --suite/--scenario without "
                        f"{', '.join(SUITE_SKIPPED)}). A name "
                        "with a '/', ending in .zip or starting with '.' is a run folder or model file; any other "
                        "name is a baseline, else a released agent (a folder of that name here is not used: "
                        "write ./NAME)")
    p.add_argument("--days", type=_positive, default=365.0, help="evaluation length [days] (default 365)")
    p.add_argument("--seeds", type=_int_list, default=[0, 1, 2], help="noise seeds, e.g. 0,1,2 or 0-4 (default 0,1,2)")
    p.add_argument("--epoch", default=None, help="start epoch, UTC ISO (default: the config's, 2024-03-21T12:00:00Z)")
    p.add_argument("--config", default=None,
                   help="GeoSK-v0 config YAML for the scenario, or the name of a shipped one (eutelsat_115wb.yaml; "
                        "default: the env defaults)")
    p.add_argument("--out", type=Path, default=Path("reports") / "eval", help="output folder (default reports/eval)")
    p.add_argument("--workers", type=int, default=min(2, os.cpu_count() or 1),
                   help="parallel processes (default: min(2, cores))")
    p.add_argument("--backend", choices=("process", "ray"), default="process",
                   help="where the episodes run: local worker processes, or Ray tasks (agents/benchmark/ray_backend.py)")
    p.add_argument("--address", default=None,
                   help="with --backend ray: join a Ray cluster (auto, HOST:PORT, ray://HOST:10001; default: local)")
    p.add_argument("--no-traces", action="store_true", help="do not write the per-step traces (nor the plots)")
    p.add_argument("--no-report", action="store_true", help="metrics.json only (no csv, report.md/html, plots)")
    p.add_argument("--quiet", action="store_true", help="no progress lines")
    p.add_argument("--smoke", action="store_true",
                   help="quick check: 2 days, seed 0, tpm-case2, lqr and the released agents")
    p.add_argument("--merge", default=None, metavar="DIR1,DIR2,...",
                   help="combine evaluation folders of the SAME scenario and seeds into --out (runs, traces, report)")
    p.add_argument("--report", type=Path, metavar="DIR", default=None,
                   help="only (re)write the report of an existing evaluation folder DIR (metrics.json, traces/)")
    p.add_argument("--suite", default=None, metavar="NAME",
                   help="run every policy on every scenario of a suite (train, validation, test: configs/suites.yaml) "
                        "into --out/<scenario>/, then the leaderboard (agents/benchmark/suites.py, docs/benchmark.md)")
    p.add_argument("--scenario", default=None, metavar="NAME1,NAME2,...",
                   help="as --suite, for named scenarios (configs/scenarios/<name>.yaml)")
    a = p.parse_args(argv)
    a.policy_given = a.policy is not None
    if a.smoke:
        a.days = 2.0
        a.seeds = [0]
        if not a.policy_given:  # three baselines and the released agents
            a.policy = ",".join(["tpm-case2", "lqr", "tpm-case2+nav"] + released_agents())
    if a.policy is None:
        a.policy = ",".join(default_suite_policies() if (a.suite or a.scenario) else default_policies())
    a.policies = [s.strip() for s in a.policy.split(",") if s.strip()]
    if not a.policies:
        p.error("--policy is empty")
    if a.workers < 1:
        p.error(f"--workers must be >= 1, got {a.workers}")
    if a.address is not None and a.backend != "ray":
        p.error("--address joins a Ray cluster: it needs --backend ray")
    return a


def main(argv=None) -> int:
    a = parse_args(argv)
    if a.report is not None:
        from .report import rewrite_report

        return rewrite_report(a.report)
    if a.merge is not None:
        from .merge import merge_folders

        return merge_folders([Path(x) for x in a.merge.split(",") if x], a.out)
    if a.suite is not None or a.scenario is not None:
        from .suites import suite_main

        return suite_main(a, argv)
    from geosk_env.config import GeoSKConfig
    from geosk_env.resources import resolve_config_path

    from .episodes import evaluation_config
    from .registry import resolve_policy
    from .runner import DAY_S, check_unique, evaluate_policies, write_evaluation
    from .staging import StagedOutput

    try:
        base = GeoSKConfig.from_yaml(resolve_config_path(a.config)) if a.config else GeoSKConfig()
        over = {"epoch": a.epoch} if a.epoch else {}
        scenario = evaluation_config(base, a.days, **over)
        # every name resolves (and every agent accepts the scenario) before anything is created on disk
        check_unique(a.policies, a.seeds)
        short = scenario.with_overrides(episode_days=scenario.control_interval_s / DAY_S * 2)
        for name in a.policies:
            resolve_policy(name, short)
    except (ValueError, FileNotFoundError) as e:
        print(f"evaluate.py: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("evaluate.py: interrupted before the evaluation started; nothing written", file=sys.stderr)
        return 130
    try:
        with StagedOutput(a.out) as stage:
            trace_dir = None
            if not a.no_traces:
                trace_dir = stage.path / "traces"
                trace_dir.mkdir()
            t0 = time.perf_counter()
            rows = evaluate_policies(a.policies, a.seeds, scenario, workers=a.workers, trace_dir=trace_dir,
                                     verbose=not a.quiet, precheck=False, backend=a.backend, address=a.address)
            cmd = "python evaluate.py " + " ".join(shlex.quote(x) for x in (sys.argv[1:] if argv is None else argv))
            doc = write_evaluation(stage.path, scenario, a.days, a.seeds, a.policies, rows, cmd,
                                   time.perf_counter() - t0, report=not a.no_report, plots=not a.no_traces)
            stage.commit()
    except (ValueError, OSError) as e:
        print(f"evaluate.py: error: {e} (nothing written: {a.out} is as it was)", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"evaluate.py: interrupted: the worker processes were stopped, nothing written ({a.out} is as it "
              "was)", file=sys.stderr)
        return 130
    path = a.out / "metrics.json"
    if not a.quiet:
        print(f"wrote {path}", file=sys.stderr)
        for s in doc["summary"]:
            dv = s["dv_mps_per_year"]
            print(f"{s['policy']:>12}: {dv['mean']:8.2f} m/s/yr [{dv['min']:.2f}, {dv['max']:.2f}]  max|lon| "
                  f"{s['max_abs_lon_err_deg']['max']:.4f} deg  max|lat| {s['max_abs_lat_err_deg']['max']:.4f} deg  "
                  f"violations {s['violations']['max']:.0f}", file=sys.stderr)
    return 0
