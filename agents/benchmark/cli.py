"""Evaluate station-keeping policies in GeoSK-v0 on identical scenarios and write ``DIR/metrics.json``.

    python evaluate.py --policy tpm-case1,tpm-case2,tpm-case3,lqr --days 365 --seeds 0,1,2 --out reports/baselines
    python evaluate.py --smoke                       # 2 days, seed 0: tpm-case2, lqr, tpm-case2+nav, the released agents
    python evaluate.py --policy tpm-case2b,tpm-case2b+nav,lqr,lqr-raw,lqr+nav --days 365 --out reports/nav
    python evaluate.py --suite test --out reports/test  # every policy on every test scenario, and the leaderboard
    python evaluate.py --suite test --policy mypkg.policies:MyPolicy --out reports/mine   # your own policy
    python evaluate.py --merge docs/reports/test,reports/mine --out reports/with-mine    # beside ours

Policies: ``tpm-case1``, ``tpm-case2``, ``tpm-case3``, ``tpm-case1b``, ``tpm-case2b``, ``tpm-case3b``, ``lqr``,
``lqr-raw`` (the LQR without its observer: the raw fix), ``lqr-ss``, ``none`` (no thrust); any of these with the
suffix ``+nav`` behind the navigation filter of the RL agents (``tpm-case2b+nav``; ``lqr+nav`` = the filter in
front of ``lqr-raw``; agents/policies/nav.py); or a trained agent (a ``train.py`` run folder, a model ``.zip``, or
a released agent's name); or your own policy, ``module:Class`` or ``path/to/file.py:Class`` (a class or function
called with the scenario's GeoSKConfig, or a policy object; agents/benchmark/policyref.py — importing a module,
like loading an agent zip, runs its code). Which wins: a name that looks like a path (it contains a ``/``, ends in ``.zip`` or
starts with ``.``) is a run folder or model file on disk; any other name is a baseline, else a released agent
(``agents/released/<name>/``) — a folder of that name in the working directory is never used: write ``./NAME``.
Each name and each seed may be given once.

``--suite NAME|FILE`` and ``--scenario NAME|FILE,...`` take the benchmark's own suites and scenarios by name or a
user's files in the same formats (configs/suites.yaml, configs/scenarios/*.yaml). A run that is not a full suite
run of the protocol (a shipped suite, each scenario's own length, seeds 0,1,2) is labelled "not a benchmark
result" in every report (agents/benchmark/protocol.py).

Without ``--suite`` / ``--scenario`` every policy runs the same scenario — the env config ``--config`` (default: GeoSK-v0's defaults, the Ikenaga et al. (2017) case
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
(:mod:`agents.benchmark.pages`): ``metrics.csv``, ``report.md``, ``report.html`` and PNG plots after the figures of
Ikenaga et al. (2017). A suite run writes ``DIR/<scenario>/`` for each scenario, ``DIR/suite.json``, the leaderboard
(``leaderboard.json``, ``.csv``, ``.png``) and one suite page (``report.md``, ``report.html``). ``DIR`` is claimed for
the run (``DIR/.geosk.lock``): a second evaluation into it is refused. All or nothing (:mod:`agents.benchmark.staging`): everything is written into a staging folder and swapped
into ``DIR`` at the end, ``metrics.json`` last; a failed, interrupted or killed evaluation leaves ``DIR`` as it was.
Ctrl-C stops the worker processes at once and exits 130.
"""
from __future__ import annotations

import argparse
import json
import os
import shlex
import shutil
import sys
import tempfile
from pathlib import Path

from geosk_env.config import GeoSKConfig
from geosk_env.resources import resolve_config_path

from .api import evaluate_scenario, merge, run_suite
from .episodes import evaluation_config
from .jobs import MAX_SEEDS, check_seeds, check_unique
from .pages import write_report, write_suite_page
from .staging import LOCK_NAME, STAGING_PREFIX, OutputLock
from .registry import released_agents
from .runner import default_workers
from .suites import left_out_by_default, load_suite, named_scenarios


def _int_list(text: str) -> list[int]:
    """Noise seeds: ``0,1,2``, ``0-4`` or both; each in [0, 2**32 - 1], at most 10 000 of them."""
    out: list[int] = []
    for part in text.split(","):
        part = part.strip()
        if not part:
            continue
        try:
            if "-" in part[1:]:
                a_text, b_text = part.split("-", 1) if not part.startswith("-") else ("-" + part[1:].split("-", 1)[0],
                                                                                     part[1:].split("-", 1)[1])
                a, b = int(a_text), int(b_text)
                if a > b:
                    raise argparse.ArgumentTypeError(f"seed range {part!r} is empty: its start {a} is after its "
                                                     f"end {b}")
                vals = [a, b]
                if b - a + 1 > MAX_SEEDS:
                    raise argparse.ArgumentTypeError(f"seed range {part!r} holds {b - a + 1} seeds; at most "
                                                     f"{MAX_SEEDS}")
            else:
                vals = [int(part)]
        except ValueError:
            raise argparse.ArgumentTypeError(f"not a seed or a range of seeds: {part!r}") from None
        try:
            check_seeds(vals)
        except ValueError as exc:
            raise argparse.ArgumentTypeError(str(exc)) from None
        out.extend(range(vals[0], vals[-1] + 1))
        if len(out) > MAX_SEEDS:
            raise argparse.ArgumentTypeError(f"more than {MAX_SEEDS} seeds in {text!r}")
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


def default_suite_policies() -> list[str]:
    """``evaluate.py --suite``'s default: :func:`default_policies` without those ``configs/suites.yaml`` leaves out by
    default (chosen on the train scenario, with the reasons), so that the test suite runs in ~20 min on 2 cores."""
    skip = left_out_by_default()
    return [p for p in default_policies() if p not in skip]


def _suite_policies(suite: str | None) -> list[str]:
    """A suite's own default policy set (``policies:`` in its entry: the operations track's), else []."""
    if not suite:
        return []
    from .suites import load_suite

    try:
        return list(load_suite(suite).policies)
    except (ValueError, OSError):
        return []  # the run names the bad suite


def parse_args(argv=None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter, epilog=__doc__)
    p.add_argument("--policy", default=None,
                   help="comma-separated policy names, e.g. tpm-case2b,tpm-case2b+nav,lqr-raw (NAME+nav: a baseline "
                        "behind the navigation filter; default: the baselines and the released agents, "
                        f"{','.join(default_policies())}; with --suite/--scenario without those "
                        "configs/suites.yaml leaves out by default). A name "
                        "with a '/', ending in .zip or starting with '.' is a run folder or model file; "
                        "module:Class or path/to/file.py:Class is your own policy (its code runs); any other "
                        "name is a baseline, else a released agent (a folder of that name here is not used: "
                        "write ./NAME)")
    p.add_argument("--days", type=_positive, default=365.0, help="evaluation length [days] (default 365)")
    p.add_argument("--seeds", type=_int_list, default=[0, 1, 2], help="noise seeds, e.g. 0,1,2 or 0-4 (default 0,1,2)")
    p.add_argument("--epoch", default=None, help="start epoch, UTC ISO (default: the config's, 2024-03-21T12:00:00Z)")
    p.add_argument("--config", default=None,
                   help="GeoSK-v0 config YAML for the scenario, or the name of a shipped one (eutelsat_115wb.yaml; "
                        "default: the env defaults)")
    p.add_argument("--out", type=Path, default=Path("reports") / "eval", help="output folder (default reports/eval)")
    p.add_argument("--workers", type=int, default=None,
                   help="parallel processes (default: GEOSK_WORKERS if set, else min(2, cores))")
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
                   help="combine evaluation folders of the SAME scenario and seeds, or suite folders of the same "
                        "suite, seeds and lengths, into --out: every policy on one leaderboard")
    p.add_argument("--drop", default="", metavar="POLICY,POLICY,...",
                   help="with --merge: leave these policies' runs out (a network re-released under another name, "
                        "runs made stale by a change); the merged record names them as dropped")
    p.add_argument("--replace", action="store_true",
                   help="with --merge: a policy in several folders keeps the runs of the last one (re-flown after "
                        "a change); the merged record names the folders it replaced")
    p.add_argument("--report", type=Path, metavar="DIR", default=None,
                   help="only (re)write the report of an existing evaluation folder DIR (metrics.json, traces/)")
    p.add_argument("--recipe", action="append", default=[], metavar="NAME|NAME=POLICY,POLICY,...",
                   help="score a recipe (one network per training seed) as one row of the suite's leaderboard: a "
                        "shipped recipe by name (configs/recipes.yaml: ppo-recipe, sac-recipe) or NAME=RUN,RUN,... of "
                        "your own; with --suite, --merge or --report DIR of a suite folder; also writes recipes.md/"
                        ".json/.png (IQM, mean, median with 95%% stratified-bootstrap intervals, the probability of "
                        "improvement over the MPC and the best heuristic, each seed's errors, training curves); "
                        "repeatable")
    p.add_argument("--suite", default=None, metavar="NAME|FILE",
                   help="run every policy on every scenario of a suite (train, validation, test: configs/suites.yaml; "
                        "or your suite file in that format, FILE[:NAME]) into --out/<scenario>/, then the "
                        "leaderboard (docs/benchmark.md)")
    p.add_argument("--scenario", default=None, metavar="NAME|FILE,...",
                   help="as --suite, for scenarios by name (configs/scenarios/<name>.yaml) or scenario files")
    a = p.parse_args(argv)
    a.policy_given = a.policy is not None
    if a.smoke:
        a.days = 2.0
        a.seeds = [0]
        if not a.policy_given:  # three baselines and the released agents
            a.policy = ",".join(["tpm-case2", "lqr", "tpm-case2+nav"] + released_agents())
    if a.policy is None:
        own = _suite_policies(a.suite)
        a.policy = ",".join(own or (default_suite_policies() if (a.suite or a.scenario) else default_policies()))
    a.policies = [s.strip() for s in a.policy.split(",") if s.strip()]
    if not a.policies:
        p.error("--policy is empty")
    if a.workers is None:
        try:
            a.workers = default_workers()
        except ValueError as exc:
            p.error(str(exc))
    if a.workers < 1:
        p.error(f"--workers must be >= 1, got {a.workers}")
    if a.address is not None and a.backend != "ray":
        p.error("--address joins a Ray cluster: it needs --backend ray")
    return a


def _err(msg: str) -> int:
    print(f"evaluate.py: error: {msg}", file=sys.stderr)
    return 2


def suite_main(a: argparse.Namespace, argv: list[str] | None) -> int:
    """``--suite NAME|FILE`` / ``--scenario A,B``: the scenarios fix the epoch, the config and the length (``--config``
    and ``--epoch`` are refused); ``--days`` (or ``--smoke``) shortens every scenario, for a quick check only."""
    args = list(sys.argv[1:] if argv is None else argv)
    try:
        if a.suite and a.scenario:
            raise ValueError("give --suite or --scenario, not both")
        if a.config or a.epoch:
            raise ValueError("--config and --epoch do not go with --suite/--scenario: each scenario file fixes them")
        if a.suite is not None and not a.suite.strip():
            raise ValueError("--suite is empty")
        suite = load_suite(a.suite) if a.suite else named_scenarios([s.strip() for s in a.scenario.split(",")
                                                                      if s.strip()])
        days = a.days if (a.smoke or any(x == "--days" or x.startswith("--days=") for x in args)) else None
        cmd = "python evaluate.py " + " ".join(shlex.quote(x) for x in args)
        return run_suite(suite, a.policies, a.seeds, a.out, workers=a.workers, traces=not a.no_traces,
                         report=not a.no_report, quiet=a.quiet, command=cmd, days=days,
                         left_out=None if a.policy_given or a.smoke or suite.policies else left_out_by_default(),
                         backend=a.backend, address=a.address)
    except (ValueError, FileNotFoundError) as e:
        return _err(str(e))


REPORT_INPUTS = ("metrics.json", "suite.json", "traces")  # what --report reads; every other file it writes


def _rewrite_staged(folder: Path, write, inputs_written: tuple[str, ...] = ()) -> None:
    """``write(copy)`` on a copy of ``folder`` (its small files copied, ``traces/`` linked), then the files it wrote
    (and the inputs named in ``inputs_written``) moved into ``folder``: a rewrite that fails part way (a damaged
    scenario) leaves every file as it was."""
    stage = Path(tempfile.mkdtemp(prefix=f"{STAGING_PREFIX}{os.getpid()}-report-", dir=folder))
    try:
        for src in [folder, *(d for d in folder.rglob("*") if d.is_dir())]:
            rel = src.relative_to(folder)
            if any(part.startswith(STAGING_PREFIX) or part == "traces" for part in rel.parts):
                continue
            (stage / rel).mkdir(exist_ok=True)
            for f in src.iterdir():
                if f.name.startswith(STAGING_PREFIX) or f.name == LOCK_NAME:
                    continue
                if f.name == "traces" and f.is_dir():
                    (stage / rel / "traces").symlink_to(f.resolve(), target_is_directory=True)
                elif f.is_file():
                    shutil.copy2(f, stage / rel / f.name)
        write(stage)
        written = [f for f in stage.rglob("*") if f.is_file() and not f.is_symlink()
                   and "traces" not in f.relative_to(stage).parts
                   and (f.name not in REPORT_INPUTS or f.relative_to(stage).as_posix() in inputs_written)]
        for f in written:
            os.replace(f, folder / f.relative_to(stage))
    finally:
        shutil.rmtree(stage, ignore_errors=True)


def rewrite_report(folder: Path, recipes: list | None = None) -> int:
    """``--report DIR``: rewrite the report of an evaluation folder, or of a suite folder (its page, leaderboard and
    every scenario's report, and with ``recipes`` those recorded in its ``suite.json`` first), from its files — all or
    nothing (:func:`_rewrite_staged`), under the folder's claim."""
    if not folder.is_dir():
        return _err(f"--report {folder}: no such folder")
    suite = (folder / "suite.json").exists()
    if not suite and not (folder / "metrics.json").exists():
        return _err(f"no metrics.json (nor suite.json) in {folder}")
    if recipes and not suite:
        return _err(f"--recipe scores networks of a suite run: {folder} has no suite.json")
    try:
        with OutputLock(folder):
            if suite:
                def write(stage: Path) -> None:
                    if recipes:
                        record_recipes(stage, recipes)
                    write_suite_and_recipes(stage)
                _rewrite_staged(folder, write, inputs_written=("suite.json",) if recipes else ())
            else:
                _rewrite_staged(folder, lambda f: write_report(f, plots=(f / "traces").is_dir()))
    except (ValueError, KeyError, TypeError, OSError, json.JSONDecodeError) as e:
        return _err(f"cannot rewrite the report of {folder} (nothing was changed): {type(e).__name__}: {e}")
    print(f"wrote {folder / 'report.md'}" + (f" and {folder / 'leaderboard.json'}" if suite else ""), file=sys.stderr)
    return 0


def _recipes(items: list[str], policies: list[str] | None) -> list:
    from .recipe_record import parse_recipe_args

    return parse_recipe_args(items, policies)


def record_recipes(folder: Path, recipes: list) -> None:
    """Write the checked recipes into ``folder/suite.json`` (``recipes``: a recipe of the same name is replaced)."""
    path = folder / "suite.json"
    rec = json.loads(path.read_text())
    missing = {r.name: [m for m in r.policies if m not in rec["policies"]] for r in recipes}
    missing = {k: v for k, v in missing.items() if v}
    if missing:
        raise ValueError(f"recipe members have no runs in {folder}: {missing} (policies there: {rec['policies']})")
    clash = [r.name for r in recipes if r.name in rec["policies"]]
    if clash:
        raise ValueError(f"recipe {clash[0]!r} has the name of a policy of {folder}: give it another")
    rec["recipes"] = {**(rec.get("recipes") or {}), **{r.name: r.to_dict() for r in recipes}}
    path.write_text(json.dumps(rec, indent=1) + "\n")


def write_suite_and_recipes(folder: Path) -> None:
    """The suite page and, if the suite records recipes, the recipes page."""
    from .recipe_pages import write_recipe_page

    write_suite_page(folder)
    if json.loads((folder / "suite.json").read_text()).get("recipes"):
        write_recipe_page(folder)


def main(argv=None) -> int:
    a = parse_args(argv)
    recipes = []
    if a.recipe:
        if a.report is None and a.merge is None and a.suite is None and a.scenario is None:
            return _err("--recipe scores networks of a suite run: give it with --suite, --merge or --report DIR")
        try:
            recipes = _recipes(a.recipe, None)
            if a.suite or a.scenario:  # a suite run flies every member, after the policies asked for
                a.policies += [m for r in recipes for m in r.policies if m not in a.policies]
                clash = [r.name for r in recipes if r.name in a.policies]
                if clash:
                    raise ValueError(f"recipe {clash[0]!r} has the name of a policy of the run: give it another")
        except (ValueError, FileNotFoundError) as e:
            return _err(str(e))
    if (a.drop or a.replace) and a.merge is None:
        return _err("--drop and --replace choose the runs of a merge: give them with --merge")
    if a.report is not None:
        return rewrite_report(a.report, recipes)
    if a.merge is not None:
        try:
            res = merge([Path(x) for x in a.merge.split(",") if x], a.out,
                        drop=[x.strip() for x in a.drop.split(",") if x.strip()], replace=a.replace)
        except (ValueError, FileNotFoundError, OSError) as e:
            return _err(f"{e} (nothing written to {a.out} for the folder that failed)")
        except KeyboardInterrupt:
            print(f"evaluate.py: interrupted ({a.out} holds what was merged before)", file=sys.stderr)
            return 130
        print(f"wrote {a.out / 'report.md'}" + (f" — {res.label}" if res.label else ""), file=sys.stderr)
        return rewrite_report(a.out, recipes) if recipes else 0
    if a.suite is not None or a.scenario is not None:
        rc = suite_main(a, argv)
        return rewrite_report(a.out, recipes) if recipes and rc == 0 else rc
    try:
        base = GeoSKConfig.from_yaml(resolve_config_path(a.config)) if a.config else GeoSKConfig()
        over = {"epoch": a.epoch} if a.epoch else {}
        scenario = evaluation_config(base, a.days, **over)
        check_unique(a.policies, a.seeds)
    except (ValueError, FileNotFoundError) as e:
        return _err(str(e))
    cmd = "python evaluate.py " + " ".join(shlex.quote(x) for x in (sys.argv[1:] if argv is None else argv))
    try:
        doc = evaluate_scenario(a.policies, a.seeds, scenario, a.out, days=a.days, workers=a.workers,
                                traces=not a.no_traces, report=not a.no_report, verbose=not a.quiet,
                                backend=a.backend, address=a.address, command=cmd)
    except (ValueError, FileNotFoundError, OSError) as e:
        return _err(f"{e} (nothing written: {a.out} is as it was)")
    except KeyboardInterrupt:
        print(f"evaluate.py: interrupted: the worker processes were stopped, nothing written ({a.out} is as it "
              "was)", file=sys.stderr)
        return 130
    path = a.out / "metrics.json"
    if not a.quiet:
        print(f"wrote {path} — {doc['scenario']['label']}", file=sys.stderr)
        for s in doc["summary"]:
            dv = s["dv_mps_per_year"]
            print(f"{s['policy']:>12}: {dv['mean']:8.2f} m/s/yr [{dv['min']:.2f}, {dv['max']:.2f}]  max|lon| "
                  f"{s['max_abs_lon_err_deg']['max']:.4f} deg  max|lat| {s['max_abs_lat_err_deg']['max']:.4f} deg  "
                  f"violations {s['violations']['max']:.0f}", file=sys.stderr)
    return 0
