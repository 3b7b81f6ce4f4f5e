"""The benchmark's scenario suites: named scenarios (``configs/scenarios/<name>.yaml``) grouped in ``configs/suites.yaml``.

>>> suite = load_suite("test")                       # Suite(name, description, scenarios)
>>> [s.name for s in suite.scenarios]
>>> cfg = suite.scenarios[0].evaluation_config()     # the GeoSKConfig a policy is evaluated on
>>> run_suite(suite, ["tpm-case2b", "lqr"], [0, 1, 2], Path("reports/test"))   # what ``evaluate.py --suite`` does

A scenario file holds GeoSK-v0 config keys only (:class:`GeoSKConfig`), so that a training config can start from it
(``env: {config: configs/scenarios/train-143e-2024.yaml}``). Evaluated, it runs from its ``epoch`` for its
``episode_days``, with ``epoch_range_days = 0`` and no termination on a window exit
(:func:`agents.benchmark.episodes.evaluation_config`).

The protocol and the suites' contents: ``docs/benchmark.md``. The rule that keeps ``test`` held out
(:func:`held_out_from`): no test scenario's time span overlaps that of any ``train`` or ``validation`` scenario
(training draws start epochs over ``[epoch, epoch + epoch_range_days]`` and runs ``episode_days`` from each), and the
suite as a whole has a station longitude and a spacecraft that no ``train`` scenario has.

:func:`run_suite` evaluates every policy on every scenario by calling the single-scenario command
(:func:`agents.benchmark.cli.main`, hence the runner) once per scenario into ``OUT/<scenario>/``, then writes the
leaderboard (:mod:`agents.benchmark.leaderboard`) and the suite report (:mod:`agents.benchmark.report`). Every policy flies
every scenario (``agents.benchmark.registry.resolve_policy``: a trained agent is rebuilt for the scenario's station,
spacecraft, window and noise); one the registry refuses on a scenario (a trained agent whose control interval is not
the scenario's) is not run there: ``OUT/suite.json`` records why, and the leaderboard lists it as not run.
"""
from __future__ import annotations

import json
import os
import re
import sys
import time
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any, Mapping, Sequence

import yaml

from geosk_env.config import GeoSKConfig
from geosk_env.dynamics.timescales import Epoch
from geosk_env.resources import configs_dir

SUITES_FILE = "suites.yaml"
SCENARIO_DIR = "scenarios"
SUITE_NAMES = ("train", "validation", "test")  # the suites the protocol needs (others may be added)
NAME_RE = re.compile(r"^[a-z0-9][a-z0-9-]*$")
# env keys a policy may set for itself (its action interface); every other key is the scenario's
POLICY_KEYS = ("action_mode", "action_frame")  # = agents.benchmark.registry.POLICY_ENV_KEYS
DAY_S = 86400.0


@dataclass(frozen=True)
class Scenario:
    """One named scenario: ``configs/scenarios/<name>.yaml`` and its validated config."""

    name: str
    path: Path
    config: GeoSKConfig

    @property
    def days(self) -> float:
        """Evaluation length [days]: the file's ``episode_days``."""
        return float(self.config.episode_days)

    def evaluation_config(self) -> GeoSKConfig:
        """The config a policy is evaluated on: from ``epoch`` for ``days``, no epoch range, no termination."""
        from .episodes import evaluation_config

        return evaluation_config(self.config, self.days)

    def span_jd(self) -> tuple[float, float]:
        """UTC Julian dates of the earliest start and the latest end over the scenario's start epochs
        (``[epoch, epoch + epoch_range_days]``, each running ``episode_days``)."""
        jd0 = _jd_utc(self.config.epoch)
        return jd0, jd0 + self.config.epoch_range_days + self.config.episode_days

    def summary(self, days: float | None = None) -> str:
        """One line: station, spacecraft, start, length (``days``, default the scenario's)."""
        c = self.config
        sc = c.spacecraft if isinstance(c.spacecraft, str) else spacecraft_label(c)
        lon = c.station_lon_deg
        where = f"{abs(lon):g}°{'E' if lon >= 0 else 'W'}"
        rng = f" (+{c.epoch_range_days:g} d range when trained on)" if c.epoch_range_days else ""
        return f"{where}, {sc}, from {c.epoch}{rng}, {self.days if days is None else days:g} days"


@dataclass(frozen=True)
class Suite:
    """A named, ordered set of scenarios."""

    name: str
    description: str
    scenarios: tuple[Scenario, ...]

    @property
    def names(self) -> list[str]:
        return [s.name for s in self.scenarios]


def _jd_utc(iso: str) -> float:
    jd1, jd2 = Epoch.from_utc_iso(str(iso)).jd_utc
    return float(jd1) + float(jd2)


def spacecraft_label(cfg: GeoSKConfig) -> str:
    """The preset name, or ``custom (m kg, F N, Isp s)`` for a mapping."""
    if isinstance(cfg.spacecraft, str):
        return cfg.spacecraft
    s = cfg.spacecraft_model
    return f"custom ({s.mass_kg:g} kg, {s.thrust_n:g} N, Isp {s.isp_s:g} s)"


# -- loading ----------------------------------------------------------------------------------------------------
def scenarios_dir() -> Path:
    return configs_dir() / SCENARIO_DIR


def scenario_names() -> list[str]:
    """Every shipped scenario (``configs/scenarios/*.yaml``), sorted."""
    return sorted(p.stem for p in scenarios_dir().glob("*.yaml"))


def load_scenario(name: str) -> Scenario:
    """The shipped scenario ``name``; ValueError listing the valid names."""
    if not isinstance(name, str) or not NAME_RE.match(name) or not (scenarios_dir() / f"{name}.yaml").is_file():
        raise ValueError(f"unknown scenario {name!r}; valid: {', '.join(scenario_names())}")
    path = scenarios_dir() / f"{name}.yaml"
    return Scenario(name, path, GeoSKConfig.from_yaml(path))


def _suites_raw() -> dict[str, Any]:
    path = configs_dir() / SUITES_FILE
    if not path.is_file():
        raise FileNotFoundError(f"suite list not found: {path}")
    raw = yaml.safe_load(path.read_text()) or {}
    if not isinstance(raw, Mapping):
        raise ValueError(f"{path}: must map suite names to {{description, scenarios}}, got {type(raw).__name__}")
    return dict(raw)


def suite_names() -> list[str]:
    """The suites of ``configs/suites.yaml``, in file order."""
    return list(_suites_raw())


def load_suite(name: str) -> Suite:
    """The suite ``name`` with its scenarios loaded; ValueError listing the valid names (suites, or scenarios)."""
    raw = _suites_raw()
    if name not in raw:
        raise ValueError(f"unknown suite {name!r}; valid: {', '.join(raw)}")
    entry = raw[name]
    where = f"{SUITES_FILE}: suite {name!r}"
    if not isinstance(entry, Mapping) or set(entry) - {"description", "scenarios"} or "scenarios" not in entry:
        raise ValueError(f"{where} must be a mapping with keys 'scenarios' (a list of names) and 'description'")
    names = entry["scenarios"]
    if not isinstance(names, list) or not names or not all(isinstance(n, str) for n in names):
        raise ValueError(f"{where}: 'scenarios' must be a non-empty list of scenario names, got {names!r}")
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise ValueError(f"{where}: scenario(s) listed twice: {dup}")
    try:
        scen = tuple(load_scenario(n) for n in names)
    except ValueError as exc:
        raise ValueError(f"{where}: {exc}") from None
    return Suite(name, " ".join(str(entry.get("description", "")).split()), scen)


def load_suites() -> dict[str, Suite]:
    return {n: load_suite(n) for n in suite_names()}


def named_scenarios(names: Sequence[str]) -> Suite:
    """An ad-hoc suite ``scenarios`` of the named scenarios (``evaluate.py --scenario a,b``)."""
    dup = sorted({n for n in names if list(names).count(n) > 1})
    if dup:
        raise ValueError(f"scenario(s) given twice: {dup}")
    if not names:
        raise ValueError(f"no scenario given; valid: {', '.join(scenario_names())}")
    return Suite("scenarios", "named scenarios", tuple(load_scenario(n) for n in names))


# -- the held-out rule --------------------------------------------------------------------------------------------
def differences(a: Scenario, b: Scenario) -> list[str]:
    """How ``a`` differs from ``b``: any of ``"time"`` (disjoint time spans), ``"longitude"``, ``"spacecraft"``."""
    out = []
    (a0, a1), (b0, b1) = a.span_jd(), b.span_jd()
    if a1 <= b0 or b1 <= a0:
        out.append("time")
    if abs(a.config.station_lon_deg - b.config.station_lon_deg) > 1e-9:
        out.append("longitude")
    if a.config.spacecraft_model != b.config.spacecraft_model:
        out.append("spacecraft")
    return out


def held_out_from(test: Suite, others: Sequence[Suite]) -> list[str]:
    """Every way ``test`` breaks the held-out rule (module docstring) against ``others``; [] if it holds."""
    problems = []
    for t in test.scenarios:
        for s in (s for o in others for s in o.scenarios):
            if "time" not in differences(t, s):
                problems.append(f"{t.name} overlaps {s.name} in time")
    for what, key in (("longitude", lambda s: round(s.config.station_lon_deg, 9)),
                      ("spacecraft", lambda s: s.config.spacecraft_model)):
        seen = [key(s) for o in others if o.name == "train" for s in o.scenarios]
        if all(key(t) in seen for t in test.scenarios):
            problems.append(f"no {test.name} scenario has a {what} that no train scenario has")
    return problems


# -- policies that fly the scenario ---------------------------------------------------------------------------------
def check_policy_names(names: Sequence[str]) -> None:
    """ValueError (the registry's, naming the valid names) for a name that is no baseline, ``NAME+nav``, released agent
    or existing run folder / model file, and for duplicates; before anything runs."""
    from .registry import BASELINES, looks_like_path, nav_baseline, resolve_rl_path
    from .runner import check_unique

    check_unique(list(names), [0])
    for n in names:
        if looks_like_path(n) or n not in BASELINES and nav_baseline(n) is None:
            if resolve_rl_path(n) is None:
                from .registry import resolve_policy

                resolve_policy(n, GeoSKConfig(episode_days=1.0))  # raises the registry's error naming the choices


def off_scenario(name: str, scenario: GeoSKConfig) -> str | None:
    """Why policy ``name`` cannot fly ``scenario`` (the registry's refusal, e.g. a trained agent whose control interval
    is not the scenario's), or None if it flies it. Every policy flies the scenario with at most its own
    :data:`POLICY_KEYS` (``agents.benchmark.registry.resolve_policy`` refuses anything else); checked on a short copy.
    """
    from .registry import resolve_policy

    probe = scenario.with_overrides(episode_days=2 * scenario.control_interval_s / DAY_S)
    try:
        r = resolve_policy(name, probe)
    except ValueError as exc:
        return str(exc)
    want, got = probe.to_dict(), r.env_config.to_dict()
    diff = [f"{f.name}={_short(got[f.name])} (scenario: {_short(want[f.name])})" for f in fields(GeoSKConfig)
            if f.name not in POLICY_KEYS and got[f.name] != want[f.name]]
    return ("it fixes " + ", ".join(diff)) if diff else None


def _short(v: Any) -> str:
    if isinstance(v, dict):
        return "{" + ", ".join(f"{k}: {x:g}" if isinstance(x, float) else f"{k}: {x}" for k, x in v.items()) + "}"
    return f"{v:g}" if isinstance(v, float) else str(v)


# -- running a suite ------------------------------------------------------------------------------------------------
def _config_arg(path: Path) -> str:
    """The scenario path as the per-scenario command shows it (relative to the working folder when inside it)."""
    rel = os.path.relpath(path)
    return rel if not rel.startswith("..") else str(path)


# Rough CPU seconds of one policy-year (benchmarks/bench_suite.py, docs/benchmark.md "Cost"): used only to start the
# longest episodes first, so that the pool does not end on one long episode with the other workers idle.
JOB_COST_S = {"mpc": 27.0, "oracle": 27.0, "sac": 14.0, "ppo": 13.0, "tpm-case2b+nav": 11.0, "tpm-case2+nav": 9.0,
              "tpm-case1+nav": 7.0, "lqr+nav": 4.6, "lqr-raw": 2.8, "lqr": 2.4}
DEFAULT_JOB_COST_S = 8.0  # the plain target point methods (6-8 s); an unknown agent counts as a TPM


def run_suite(suite: Suite, policies: Sequence[str], seeds: Sequence[int], out: Path, *, workers: int = 1,
              traces: bool = True, report: bool = True, quiet: bool = False, command: str = "",
              days: float | None = None, left_out: Mapping[str, str] | None = None) -> int:
    """Evaluate ``policies`` × ``seeds`` on every scenario of ``suite`` into ``out/<scenario>/``, then the leaderboard
    (``out/leaderboard.{md,json,csv,png}``) and ``out/report.{md,html}``. Returns the exit code (0 ok, 2 bad input,
    130 interrupted).

    Every episode of every scenario, and each scenario's ideal ΔV, is one task of ONE worker pool (the per-scenario
    pools of a loop left the workers idle during each pool's start-up, the ideal ΔV, the report and the tail of its
    last episodes). A scenario's folder is written, all or nothing (:mod:`agents.benchmark.staging`), as soon as its
    last episode is in, while the pool goes on with the next scenarios; its ``metrics.json`` is what the
    single-scenario command in its ``scenario.command`` writes. ``days`` shortens every scenario to that length
    (quick checks; default: each scenario's own ``episode_days``). ``left_out``: default policies not run, with
    the reason (recorded in ``suite.json``).
    """
    import shlex
    from contextlib import ExitStack

    from geosk_env.dynamics.ideal_dv import scenario_yardstick

    from .runner import _job, check_unique, progress_line, run_tasks, write_evaluation
    from .report import suite_scenario_title
    from .staging import StagedOutput

    check_policy_names(policies)  # an unknown name fails here, not as "not run" on every scenario
    check_unique(list(policies), list(seeds))  # (check_policy_names checks the names only)
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise ValueError(f"--out {out} is a file, not a folder")

    def length(scn: Scenario) -> float:
        return scn.days if days is None else float(days)

    record: dict[str, Any] = {"suite": suite.name, "description": suite.description, "seeds": list(seeds),
                              "policies": list(policies), "command": command, "days": days,
                              "scenarios": [{"name": s.name, "file": f"{SCENARIO_DIR}/{s.name}.yaml",
                                             "summary": s.summary(length(s)), "days": length(s)}
                                            for s in suite.scenarios],
                              "not_run": {}, "done": [], "finished_s": {}, "workers": workers,
                              "left_out_of_default": dict(left_out or {})}
    plan = []  # (scenario, its evaluation config, the policies that fly it), every refusal known before any run
    for scn in suite.scenarios:
        cfg = scn.evaluation_config().with_overrides(episode_days=length(scn))
        fit, skip = [], {}
        for p in policies:
            why = off_scenario(p, cfg)
            if why is None:
                fit.append(p)
            else:
                skip[p] = why
        record["not_run"][scn.name] = skip
        plan.append((scn, cfg, fit))
        if not quiet:
            print(f"== {suite.name}: {scn.name} ({scn.summary(length(scn))}): {len(fit)} policies x {len(seeds)} seeds"
                  + (f"; not run: {', '.join(skip)}" if skip else ""), file=sys.stderr, flush=True)
    out.mkdir(parents=True, exist_ok=True)
    record["done"] = [scn.name for scn, cfg, fit in plan if not fit]  # nothing to run there
    _write_record(out, record)  # from the start: an interrupted run always has its record
    t_all = time.perf_counter()
    try:
        with ExitStack() as stack:
            stages, trace_dirs, tasks = {}, {}, []
            for scn, cfg, fit in plan:
                if not fit:
                    continue
                stages[scn.name] = stack.enter_context(StagedOutput(out / scn.name))
                trace_dirs[scn.name] = None
                if traces:
                    trace_dirs[scn.name] = stages[scn.name].path / "traces"
                    trace_dirs[scn.name].mkdir()
                tasks.append(((scn.name, "ideal", 0), scenario_yardstick, (cfg, length(scn))))
            for scn, cfg, fit in plan:  # scenario by scenario (so they finish in turn), the longest episodes first
                order = sorted(fit, key=lambda n: -JOB_COST_S.get(n, DEFAULT_JOB_COST_S))
                td = None if trace_dirs.get(scn.name) is None else str(trace_dirs[scn.name])
                tasks += [((scn.name, n, int(sd)), _job, (n, int(sd), cfg.to_dict(), td, False))
                          for n in order for sd in seeds]
            pending = {scn.name: len(fit) * len(seeds) + 1 for scn, cfg, fit in plan if fit}
            results: dict[str, dict] = {name: {} for name in pending}
            n_episodes = sum(len(fit) for scn, cfg, fit in plan) * len(seeds)
            n_done = 0
            order = list(policies)  # the suite page's policy styles, used by every scenario report

            def finish(scn: Scenario, cfg: GeoSKConfig, fit: list[str]) -> None:
                res = results[scn.name]
                rows = [res[(n, int(sd))] for n in fit for sd in seeds]
                argv = ["--config", _config_arg(scn.path), "--days", repr(length(scn)), "--policy", ",".join(fit),
                        "--seeds", ",".join(map(str, seeds)), "--out", str(out / scn.name)]
                argv += (["--no-traces"] if not traces else []) + (["--no-report"] if not report else [])
                cmd = "python evaluate.py " + " ".join(shlex.quote(x) for x in argv)
                stage = stages[scn.name]
                # its wall_s: from the suite's start until it was written (its episodes shared one pool)
                write_evaluation(stage.path, cfg, length(scn), seeds, fit, rows, cmd, time.perf_counter() - t_all,
                                 ideal_dv=res["ideal"], report=report, plots=traces, policy_order=order,
                                 title=suite_scenario_title(suite.name, scn.name))
                stage.commit()
                done = set(record["done"]) | {scn.name}
                record["done"] = [n for n in suite.names if n in done]  # in the suite's order
                record["finished_s"][scn.name] = time.perf_counter() - t_all
                _write_record(out, record)  # after every scenario: an interrupted run keeps its record
                if not quiet:
                    print(f"wrote {out / scn.name / 'metrics.json'} ({record['finished_s'][scn.name]:.0f} s)",
                          file=sys.stderr, flush=True)

            by_name = {scn.name: (scn, cfg, fit) for scn, cfg, fit in plan}

            def on_result(key: tuple[str, str, int], value: Any) -> None:
                nonlocal n_done
                name, what, sd = key
                if what == "ideal":
                    results[name]["ideal"] = value
                else:
                    results[name][(what, sd)] = value
                    n_done += 1
                    if not quiet:
                        print(progress_line(f"[{n_done}/{n_episodes}] {name}: {what} seed {sd}",
                                            value), file=sys.stderr, flush=True)
                pending[name] -= 1
                if pending[name] == 0:
                    finish(*by_name[name])

            run_tasks(tasks, workers, on_result)
    except KeyboardInterrupt:
        print(f"evaluate.py: interrupted: the worker processes were stopped; the scenarios written so far are in "
              f"{out} (suite.json lists them), the others were not touched", file=sys.stderr)
        return 130
    except (ValueError, OSError) as e:
        print(f"evaluate.py: error: {e} (the scenarios written before it are listed in {out / 'suite.json'})",
              file=sys.stderr)
        return 2
    record["wall_s"] = time.perf_counter() - t_all
    _write_record(out, record)
    from .leaderboard import write_leaderboard

    write_leaderboard(out)
    if report:
        from .report import write_suite_report

        write_suite_report(out, scenarios=False)  # the scenario reports were written with the suite's styles
    if not quiet:
        print(f"wrote {out / 'leaderboard.md'} ({record['wall_s']:.0f} s)", file=sys.stderr)
    return 0


def _write_record(out: Path, record: dict[str, Any]) -> None:
    tmp = out / "suite.json.tmp"
    tmp.write_text(json.dumps(record, indent=1) + "\n")
    tmp.replace(out / "suite.json")


def suite_main(a: Any, argv: Sequence[str] | None = None) -> int:
    """``evaluate.py --suite NAME`` / ``--scenario A,B``: the parsed arguments of :func:`agents.benchmark.cli.parse_args`.

    The scenarios fix the epoch, the config and the length: ``--config`` and ``--epoch`` are refused; ``--days``
    (or ``--smoke``) shortens every scenario, for a quick check only (a published result uses the scenarios' own).
    """
    import shlex

    from .cli import SUITE_SKIPPED

    args = list(sys.argv[1:] if argv is None else argv)
    try:
        if a.suite and a.scenario:
            raise ValueError("give --suite or --scenario, not both")
        if a.backend != "process":
            raise ValueError("--backend ray does not go with --suite/--scenario yet: a suite runs in local worker "
                             "processes (--workers)")
        if a.config or a.epoch:
            raise ValueError("--config and --epoch do not go with --suite/--scenario: each scenario file fixes them "
                             f"(configs/{SCENARIO_DIR}/<name>.yaml)")
        suite = load_suite(a.suite) if a.suite else named_scenarios([s.strip() for s in a.scenario.split(",")
                                                                      if s.strip()])
        days = a.days if (a.smoke or any(x == "--days" or x.startswith("--days=") for x in args)) else None
        cmd = "python evaluate.py " + " ".join(shlex.quote(x) for x in args)
        return run_suite(suite, a.policies, a.seeds, a.out, workers=a.workers, traces=not a.no_traces,
                         report=not a.no_report, quiet=a.quiet, command=cmd, days=days,
                         left_out=None if a.policy_given or a.smoke else SUITE_SKIPPED)
    except (ValueError, FileNotFoundError) as e:
        print(f"evaluate.py: error: {e}", file=sys.stderr)
        return 2
