"""Score any policy on the benchmark from Python: :func:`evaluate`, the same runs and files as ``evaluate.py``.

>>> from agents.benchmark import evaluate
>>> result = evaluate(MyPolicy, suite="test", seeds=[0, 1, 2], out="reports/mine")   # a factory: cfg -> policy
>>> result.label                              # "" for a benchmark result, else "not a benchmark result: ..."
>>> result.row("MyPolicy").dv_over_ideal.mean, result.runs("MyPolicy")[0].dv_over_bound
>>> evaluate(["mpc", "mypkg.policies:MyPolicy"], scenarios=["test-143e-2027", "my.yaml"], days=2, out="reports/q")

``policy`` is one policy or a list of them, each anything :mod:`agents.benchmark.policyref` takes: a built-in name,
a run folder or model ``.zip``, ``"module:Class"``, ``"path/to/file.py:Class"``, a policy object or a factory
``GeoSKConfig -> policy``. ``suite`` is a shipped suite's name or a suite file; ``scenarios`` shipped scenario names
or scenario files; neither: the default scenario (GeoSK-v0's, one year), as ``evaluate.py`` without ``--suite``.
Everything runs through :mod:`agents.benchmark.runner` (worker processes, or Ray with ``backend="ray"``) and is
written, all or nothing, into ``out`` exactly as ``evaluate.py`` writes it; the returned
:class:`~agents.benchmark.results.BenchmarkResult` is read back from those files.

:func:`merge` puts the policies of several result folders of the same suite (or the same scenario) on one
leaderboard, e.g. your policy's run beside the committed ``docs/reports/test``.
"""
from __future__ import annotations

import json
import os
import shlex
import shutil
import sys
import tempfile
import time
from contextlib import ExitStack
from pathlib import Path
from typing import Any, Mapping, Sequence

from geosk_env.config import GeoSKConfig
from geosk_env.ops.limit import track_yardstick

from .episodes import evaluation_config
from .jobs import check_seeds, check_unique, run_job, trace_file_name
from .metrics import summarize
from .pages import suite_scenario_title, write_report, write_suite_page
from .policyref import PolicyRef, check_picklable, policy_ref
from .protocol import scenario_label, suite_label
from .registry import resolve_policy
from .results import BenchmarkResult
from .runner import DAY_S, evaluate_policies, progress_line, run_tasks
from .staging import OutputLock, StagedOutput
from .suites import (DEFAULT_JOB_COST_S, JOB_COST_S, SCENARIO_DIR, Scenario, Suite, check_policy_names, load_suite,
                     named_scenarios, off_scenario)

SUITE_INDEX = "suite.json"


# -- one scenario ------------------------------------------------------------------------------------------------
def write_evaluation(folder: Path, scenario: GeoSKConfig, days: float, seeds: Sequence[int], policies: Sequence[str],
                     rows: list[dict[str, Any]], command: str, wall_s: float, *, ideal_dv: dict | None = None,
                     report: bool = True, plots: bool = True, title: str | None = None,
                     policy_order: Sequence[str] | None = None, label: str | None = None) -> dict[str, Any]:
    """Write one evaluation folder's ``metrics.json`` (the scenario flown, the yardstick, the runs, the summary) and,
    with ``report``, its report; returns the document. ``ideal_dv``: the scenario's yardstick if already computed
    (:func:`geosk_env.ops.limit.track_yardstick` of ``scenario`` and ``days``); ``title``,
    ``policy_order``: the report's; ``label``: the suite's (default: a single scenario's,
    :func:`agents.benchmark.protocol.scenario_label`)."""
    doc = {
        "scenario": {"epoch": scenario.epoch, "days": days, "seeds": list(seeds), "policies": list(policies),
                     "command": command, "config": scenario.to_dict(),
                     "label": scenario_label(days, seeds) if label is None else label},
        "ideal_dv": track_yardstick(scenario, days) if ideal_dv is None else ideal_dv,
        "runs": rows,
        "summary": summarize(rows),
        "wall_s": wall_s,
    }
    (Path(folder) / "metrics.json").write_text(json.dumps(doc, indent=1, default=str) + "\n")
    if report:
        kw = {} if title is None else {"title": title}
        write_report(Path(folder), plots=plots, policy_order=None if policy_order is None else list(policy_order),
                     **kw)
    return doc


def evaluate_scenario(policies: Sequence[PolicyRef | str], seeds: Sequence[int], scenario: GeoSKConfig,
                      out: Path, *, days: float, workers: int = 1, traces: bool = True, report: bool = True,
                      verbose: bool = False, backend: str = "process", address: str | None = None,
                      command: str = "") -> dict[str, Any]:
    """Every (policy, seed) on one scenario into ``out`` (all or nothing); returns the ``metrics.json`` document."""
    refs = [policy_ref(p) for p in policies]
    check_unique([r.name for r in refs], seeds)
    short = scenario.with_overrides(episode_days=scenario.control_interval_s / DAY_S * 2)
    for r in refs:
        resolve_policy(r, short)  # every policy resolves before anything is created on disk
        if workers > 1 or backend == "ray":
            check_picklable(r)
    with OutputLock(out), StagedOutput(out) as stage:
        trace_dir = None
        if traces:
            trace_dir = stage.path / "traces"
            trace_dir.mkdir()
        t0 = time.perf_counter()
        rows = evaluate_policies(refs, seeds, scenario, workers=workers, trace_dir=trace_dir, verbose=verbose,
                                 precheck=False, backend=backend, address=address)
        doc = write_evaluation(stage.path, scenario, days, seeds, [r.name for r in refs], rows, command,
                               time.perf_counter() - t0, report=report, plots=traces)
        stage.commit()
    return doc


# -- a suite -----------------------------------------------------------------------------------------------------
def _config_arg(scn: Scenario) -> str:
    """The scenario as the per-scenario command names it: the path, relative to the working folder when inside."""
    rel = os.path.relpath(scn.path)
    return rel if not rel.startswith("..") else str(scn.path)


def _write_record(out: Path, record: dict[str, Any]) -> None:
    tmp = out / (SUITE_INDEX + ".tmp")
    tmp.write_text(json.dumps(record, indent=1) + "\n")
    tmp.replace(out / SUITE_INDEX)


def _refuse_overwriting_a_benchmark(out: Path, is_benchmark: bool) -> None:
    """A run that is not a benchmark result never replaces one: the folder would claim what it is not."""
    path = out / SUITE_INDEX
    if is_benchmark or not path.is_file():
        return
    try:
        old = json.loads(path.read_text())
    except (OSError, ValueError):
        return
    if suite_label(old)[0] and old.get("done") == [s["name"] for s in old.get("scenarios", [])]:
        raise ValueError(f"{out} holds a benchmark result (suite {old.get('suite')!r}, seeds {old.get('seeds')}); "
                         "this run is not one: write it to another --out")


def _page_of_a_partial_run(out: Path, record: Mapping[str, Any], report: bool) -> None:
    """After an interruption or a failure: if this run wrote any scenario, the suite page says what it holds (a
    partial run), so that no page of an earlier run stands beside the new index."""
    if (out / SUITE_INDEX).is_file() and record.get("finished_s"):
        try:
            write_suite_page(out, scenarios=False, plot=report)
        except (ValueError, OSError, KeyError):
            pass


def run_suite(suite: Suite, policies: Sequence[PolicyRef | str], seeds: Sequence[int], out: Path, *,
              workers: int = 1, traces: bool = True, report: bool = True, quiet: bool = False, command: str = "",
              days: float | None = None, left_out: Mapping[str, str] | None = None, backend: str = "process",
              address: str | None = None) -> int:
    """Evaluate ``policies`` × ``seeds`` on every scenario of ``suite`` into ``out/<scenario>/``, then the suite page
    and leaderboard (:func:`agents.benchmark.pages.write_suite_page`). Returns the exit code (0 ok, 2 bad input,
    130 interrupted); ValueError for bad input found before anything is written.

    Every episode of every scenario, and each scenario's yardstick, is one task of ONE worker pool. A scenario's
    folder is written, all or nothing (:mod:`agents.benchmark.staging`), as soon as its last episode is in; its
    ``metrics.json`` is what the single-scenario command in its ``scenario.command`` writes. ``days`` shortens every
    scenario to that length (quick checks, labelled "not a benchmark result"; default: each scenario's own
    ``episode_days``). ``left_out``: default policies not run, with the reason (recorded in ``suite.json``).
    ``backend="ray"`` (``address``: a cluster) runs the same tasks as Ray tasks.
    """
    refs = [policy_ref(p) for p in policies]
    check_policy_names(refs)  # an unknown name fails here, not as "not run" on every scenario
    check_unique([r.name for r in refs], list(seeds))
    first = suite.scenarios[0].evaluation_config()
    probe = first.with_overrides(episode_days=2 * first.control_interval_s / DAY_S)
    for r in refs:  # user code that does not import or build is an error, not "not run" on every scenario
        if r.kind != "name":
            resolve_policy(r, probe)
    if workers > 1 or backend == "ray":
        for r in refs:
            check_picklable(r)
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise ValueError(f"--out {out} is a file, not a folder")

    def length(scn: Scenario) -> float:
        return scn.days if days is None else float(days)

    record: dict[str, Any] = {"suite": suite.name, "description": suite.description, "source": suite.source,
                              "shipped": suite.shipped, "seeds": list(seeds),
                              "policies": [r.name for r in refs], "command": command, "days": days,
                              "scenarios": [{"name": s.name, "file": f"{SCENARIO_DIR}/{s.name}.yaml" if s.shipped
                                             else str(s.path), "summary": s.summary(length(s)), "days": length(s),
                                             "own_days": s.days}
                                            for s in suite.scenarios],
                              "not_run": {}, "done": [], "finished_s": {}, "workers": workers,
                              "left_out_of_default": dict(left_out or {})}
    is_benchmark, label = suite_label(record)
    record["benchmark_result"], record["label"] = is_benchmark, label
    _refuse_overwriting_a_benchmark(out, is_benchmark)
    plan = []  # (scenario, its evaluation config, the policies that fly it), every refusal known before any run
    for scn in suite.scenarios:
        cfg = scn.evaluation_config().with_overrides(episode_days=length(scn))
        fit, skip = [], {}
        for r in refs:
            why = off_scenario(r, cfg)
            if why is None:
                fit.append(r)
            else:
                skip[r.name] = why
        record["not_run"][scn.name] = skip
        plan.append((scn, cfg, fit))
        if not quiet:
            print(f"== {suite.name}: {scn.name} ({scn.summary(length(scn))}): {len(fit)} policies x {len(seeds)} seeds"
                  + (f"; not run: {', '.join(skip)}" if skip else ""), file=sys.stderr, flush=True)
    with OutputLock(out):
        return _run_suite_claimed(suite, plan, refs, seeds, out, record, label, length, workers=workers,
                                  traces=traces, report=report, quiet=quiet, backend=backend, address=address)


def _run_suite_claimed(suite: Suite, plan: list, refs: list[PolicyRef], seeds: Sequence[int], out: Path,
                       record: dict[str, Any], label: str, length: Any, *, workers: int, traces: bool, report: bool,
                       quiet: bool, backend: str, address: str | None) -> int:
    """:func:`run_suite` once every refusal is known and ``out`` is claimed."""
    old_done = []
    if (out / SUITE_INDEX).is_file():  # an earlier record stays until this run has results to index
        try:
            old_done = json.loads((out / SUITE_INDEX).read_text()).get("done", [])
        except (OSError, ValueError):
            old_done = []
    record["done"] = [scn.name for scn, cfg, fit in plan if not fit]  # nothing to run there
    if not old_done:
        _write_record(out, record)
    t_all = time.perf_counter()
    order = [r.name for r in refs]  # the suite page's legend order, used by every scenario report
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
                tasks.append(((scn.name, "ideal", 0), track_yardstick, (cfg, length(scn))))
            for scn, cfg, fit in plan:  # scenario by scenario (so they finish in turn), the longest episodes first
                by_cost = sorted(fit, key=lambda r: -JOB_COST_S.get(r.name, DEFAULT_JOB_COST_S))
                td = None if trace_dirs.get(scn.name) is None else str(trace_dirs[scn.name])
                tasks += [((scn.name, r.name, int(sd)), run_job, (r, int(sd), cfg.to_dict(), td, False))
                          for r in by_cost for sd in seeds]
            pending = {scn.name: len(fit) * len(seeds) + 1 for scn, cfg, fit in plan if fit}
            results: dict[str, dict] = {name: {} for name in pending}
            n_episodes = sum(len(fit) for scn, cfg, fit in plan) * len(seeds)
            n_done = 0

            def finish(scn: Scenario, cfg: GeoSKConfig, fit: list[PolicyRef]) -> None:
                res = results[scn.name]
                rows = [res[(r.name, int(sd))] for r in fit for sd in seeds]
                names = [r.name for r in fit]
                argv = ["--config", _config_arg(scn), "--days", repr(length(scn)), "--policy",
                        ",".join(str(r.target) if r.kind != "object" else r.name for r in fit),
                        "--seeds", ",".join(map(str, seeds)), "--out", str(out / scn.name)]
                argv += (["--no-traces"] if not traces else []) + (["--no-report"] if not report else [])
                cmd = "python evaluate.py " + " ".join(shlex.quote(x) for x in argv)
                stage = stages[scn.name]
                # its wall_s: from the suite's start until it was written (its episodes shared one pool)
                write_evaluation(stage.path, cfg, length(scn), seeds, names, rows, cmd, time.perf_counter() - t_all,
                                 ideal_dv=res["ideal"], report=report, plots=traces, policy_order=order,
                                 title=suite_scenario_title(suite.name, scn.name), label=label)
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

            run_tasks(tasks, workers, on_result, backend=backend, address=address)
    except KeyboardInterrupt:
        _page_of_a_partial_run(out, record, report)
        print(f"evaluate.py: interrupted: the worker processes were stopped; the scenarios written so far are in "
              f"{out} ({SUITE_INDEX} lists them), the others were not touched", file=sys.stderr)
        return 130
    except (ValueError, OSError) as e:  # ConnectionError (a Ray address that does not answer) is an OSError
        _page_of_a_partial_run(out, record, report)
        print(f"evaluate.py: error: {e} (the scenarios written before it are listed in {out / SUITE_INDEX})",
              file=sys.stderr)
        return 2
    record["wall_s"] = time.perf_counter() - t_all
    _write_record(out, record)
    write_suite_page(out, scenarios=False, plot=report)  # the scenario reports were written with the suite's order
    if not quiet:
        print(f"wrote {out / 'report.md'} and {out / 'leaderboard.json'} ({record['wall_s']:.0f} s)"
              + (f" — {label}" if label else ""), file=sys.stderr)
    return 0


# -- the Python entry point --------------------------------------------------------------------------------------
def _as_list(x: Any) -> list[Any]:
    return list(x) if isinstance(x, (list, tuple)) else [x]


def _unique_names(refs: list[PolicyRef]) -> list[PolicyRef]:
    """Objects and factories named by their class: the second ``Brake`` becomes ``Brake-2`` (names label files)."""
    seen: dict[str, int] = {}
    out = []
    for r in refs:
        n = seen[r.name] = seen.get(r.name, 0) + 1
        out.append(r if n == 1 or r.kind != "object" else PolicyRef(f"{r.name}-{n}", r.kind, r.target))
    return out


def evaluate(policy: Any, *, suite: str | Path | None = None, scenarios: Sequence[str | Path] | None = None,
             seeds: Sequence[int] = (0, 1, 2), days: float | None = None, out: str | Path | None = None,
             workers: int = 1, backend: str = "process", address: str | None = None, traces: bool = True,
             report: bool = True, verbose: bool = False, name: str | None = None) -> BenchmarkResult:
    """Score ``policy`` (one, or a list; module docstring) and return the typed result; writes ``out`` (default: a
    new temporary folder, named in ``result.folder``) as ``evaluate.py`` does. ValueError / FileNotFoundError on
    bad input, before anything is written; KeyboardInterrupt stops the workers. ``name`` labels a single policy."""
    items = _as_list(policy)
    if name is not None and len(items) != 1:
        raise ValueError("name= labels one policy; give PolicyRef(name, ...) or policy_ref(p, name) for several")
    refs = _unique_names([policy_ref(p, name) for p in items])
    seeds = check_seeds(list(seeds))
    if days is not None and not (float(days) > 0.0):
        raise ValueError(f"days must be > 0, got {days!r}")
    if suite is not None and scenarios is not None:
        raise ValueError("give suite= or scenarios=, not both")
    if backend not in ("process", "ray"):
        raise ValueError(f"unknown backend {backend!r}; valid: process, ray")
    out = Path(tempfile.mkdtemp(prefix="geosk-eval-")) if out is None else Path(out)
    quoted = " ".join(shlex.quote(r.target if r.kind != "object" else r.name) for r in refs)
    if suite is None and scenarios is None:
        length = 365.0 if days is None else float(days)
        scen = evaluation_config(GeoSKConfig(), length)
        evaluate_scenario(refs, seeds, scen, out, days=length, workers=workers, traces=traces, report=report,
                          verbose=verbose, backend=backend, address=address,
                          command=f"evaluate(policy=[{quoted}], seeds={seeds}, days={length!r})")
        return BenchmarkResult.from_folder(out)
    s = load_suite(suite) if suite is not None else named_scenarios(_as_list(scenarios))
    where = f"suite={str(suite)!r}" if suite is not None else f"scenarios={[str(x) for x in _as_list(scenarios)]}"
    cmd = f"evaluate(policy=[{quoted}], {where}, seeds={seeds}" + (f", days={days!r})" if days else ")")
    rc = run_suite(s, refs, seeds, out, workers=workers, traces=traces, report=report, quiet=not verbose,
                   command=cmd, days=days, backend=backend, address=address)
    if rc == 130:
        raise KeyboardInterrupt
    if rc != 0:
        raise RuntimeError(f"the evaluation into {out} failed (exit {rc}); its {SUITE_INDEX} lists what finished")
    return BenchmarkResult.from_folder(out)


# -- merging result folders --------------------------------------------------------------------------------------
def _merge_scenario(folders: Sequence[Path], out: Path, drop: Sequence[str] = (), replace: bool = False) -> None:
    """One evaluation folder (runs, traces, report) from several of the same scenario (config, days, seeds), the
    runs of the policies in ``drop`` left out (recorded as ``dropped``); with ``replace`` a policy in several
    folders keeps the runs of the last (recorded as ``replaced``: policy → the folders whose runs it replaced)."""
    docs = []
    for f in folders:
        path = f / "metrics.json"
        if not path.exists():
            raise ValueError(f"no metrics.json in {f}")
        docs.append(json.loads(path.read_text()))
    ref = docs[0]["scenario"]
    ref_config = GeoSKConfig.from_dict(ref["config"])
    for f, d in zip(folders[1:], docs[1:]):
        # configs compare as scenarios: a record written before a key existed reads with that key's default
        if GeoSKConfig.from_dict(d["scenario"]["config"]) != ref_config:
            raise ValueError(f"{f} has another scenario (config differs from {folders[0]})")
        for key in ("days", "seeds", "epoch"):
            if d["scenario"][key] != ref[key]:
                raise ValueError(f"{f} has another scenario ({key} differs from {folders[0]})")
    for d in docs:
        d["runs"] = [r for r in d["runs"] if r["policy"] not in drop]
    # policies in order of first appearance: a replaced policy keeps its place
    order = {p: i for i, p in enumerate(dict.fromkeys(r["policy"] for d in docs for r in d["runs"]))}
    replaced: dict[str, list[str]] = {}
    if replace:
        last = {r["policy"]: i for i, d in enumerate(docs) for r in d["runs"]}
        for i, (f, d) in enumerate(zip(folders, docs)):
            for p in dict.fromkeys(r["policy"] for r in d["runs"] if last[r["policy"]] != i):
                replaced.setdefault(p, []).append(str(f))
            d["runs"] = [r for r in d["runs"] if last[r["policy"]] == i]
    rows, seen, commands = [], set(), []
    for f, d in zip(folders, docs):
        commands.append(d["scenario"].get("command", f"(from {f})"))
        for r in d["runs"]:
            key = (r["policy"], r["seed"])
            if key in seen:
                raise ValueError(f"{key[0]} seed {key[1]} appears in more than one folder")
            seen.add(key)
            rows.append(r)
    rows.sort(key=lambda r: order[r["policy"]])  # stable: each policy's runs stay in their seed order
    # all or nothing; the sources are read before out changes (it may be one of them)
    with StagedOutput(out) as stage:
        for f, d in zip(folders, docs):
            for r in d["runs"]:
                t = f / "traces" / trace_file_name(r["policy"], r["seed"])
                if t.is_file():
                    (stage.path / "traces").mkdir(exist_ok=True)
                    shutil.copy2(t, stage.path / "traces" / t.name)
        doc = {"scenario": {**ref, "policies": list(dict.fromkeys(r["policy"] for r in rows)),
                            "command": "\n".join(dict.fromkeys(commands))},
               "ideal_dv": docs[0].get("ideal_dv"), "runs": rows, "summary": summarize(rows),
               "merged_from": [str(f) for f in folders]}
        if drop:
            doc["dropped"] = list(drop)
        if replaced:
            doc["replaced"] = replaced
        if doc["ideal_dv"] is None:
            doc["ideal_dv"] = track_yardstick(GeoSKConfig.from_dict(ref["config"]), float(ref["days"]))
        (stage.path / "metrics.json").write_text(json.dumps(doc, indent=1, default=str) + "\n")
        write_report(stage.path, plots=(stage.path / "traces").is_dir(), title=ref.get("title", "GeoSK-v0 evaluation"))
        stage.commit()


def merge(folders: Sequence[str | Path], out: str | Path, drop: Sequence[str] = (),
          replace: bool = False) -> BenchmarkResult:
    """One result from several folders: single-scenario folders of the same scenario, or suite folders of the same
    suite, seeds and lengths (every policy of each, one leaderboard; each run keeps its source, sha256 and
    command). ``drop``: policies whose runs are left out (a network re-released under another name, runs made
    stale by a change), named in the record as ``dropped``. ``replace``: a policy in several folders keeps the runs
    of the last one (re-flown after a change), named in the record as ``replaced``; without it such a policy is an
    error. ValueError naming what differs or a policy to drop that is in no folder; ``out`` is written all or
    nothing per folder."""
    folders = [Path(f) for f in folders]
    out = Path(out)
    drop = list(dict.fromkeys(drop))
    if len(folders) < 2:
        raise ValueError("merge needs at least two folders")
    suites = [(f / SUITE_INDEX).is_file() for f in folders]
    if not any(suites):
        present = {r["policy"] for f in folders if (f / "metrics.json").is_file()
                   for r in json.loads((f / "metrics.json").read_text())["runs"]}
        unknown = [p for p in drop if p not in present]
        if unknown:
            raise ValueError(f"cannot drop {unknown}: no runs of them in {[str(f) for f in folders]} "
                             f"(policies: {sorted(present)})")
        with OutputLock(out):
            _merge_scenario(folders, out, drop, replace)
        return BenchmarkResult.from_folder(out)
    if not all(suites):
        raise ValueError("cannot merge suite folders with single-scenario folders: "
                         + ", ".join(str(f) for f, s in zip(folders, suites) if not s) + " hold no suite.json")
    recs = [json.loads((f / SUITE_INDEX).read_text()) for f in folders]
    r0 = recs[0]
    for f, r in zip(folders[1:], recs[1:]):
        for key in ("suite", "seeds", "days"):
            if r.get(key) != r0.get(key):
                raise ValueError(f"{f} is another run ({key} {r.get(key)!r}, {folders[0]} has {r0.get(key)!r})")
        if [s["name"] for s in r["scenarios"]] != [s["name"] for s in r0["scenarios"]]:
            raise ValueError(f"{f} has other scenarios than {folders[0]}")
        for s, s0 in zip(r["scenarios"], r0["scenarios"]):
            if s.get("days") != s0.get("days"):
                raise ValueError(f"{f}: {s['name']} runs {s.get('days')} days, {s0.get('days')} in {folders[0]}")
    for f, r in zip(folders, recs):
        if r.get("done") != [s["name"] for s in r["scenarios"]]:
            raise ValueError(f"{f} is a partial run (no results for "
                             f"{[s['name'] for s in r['scenarios'] if s['name'] not in r.get('done', [])]})")
    names = [s["name"] for s in r0["scenarios"]]
    policies = list(dict.fromkeys(p for r in recs for p in r["policies"]))
    unknown = [p for p in drop if p not in policies]
    if unknown:
        raise ValueError(f"cannot drop {unknown}: not a policy of {[str(f) for f in folders]} (policies: {policies})")
    policies = [p for p in policies if p not in drop]
    dup = sorted({p for p in policies if sum(p in r["policies"] for r in recs) > 1})
    if dup and not replace:
        raise ValueError(f"policy(ies) {dup} appear in more than one folder (replace: the last folder's runs)")
    replaced = {p: [str(f) for f, r in zip(folders, recs) if p in r["policies"]][:-1] for p in dup}
    with OutputLock(out):
        for n in names:
            _merge_scenario([f / n for f in folders], out / n, drop, replace)
        record = {**r0, "policies": policies, "command": "\n".join(r.get("command", "") for r in recs),
                  "not_run": {n: {k: v for r in recs for k, v in r.get("not_run", {}).get(n, {}).items()}
                              for n in names},
                  "done": names, "merged_from": [str(f) for f in folders],
                  "dropped": list(dict.fromkeys([*(p for r in recs for p in r.get("dropped", [])), *drop])),
                  "replaced": {**{k: v for r in recs for k, v in r.get("replaced", {}).items()}, **replaced},
                  "left_out_of_default": {k: v for k, v in r0.get("left_out_of_default", {}).items()
                                          if k not in policies}}
        record["benchmark_result"], record["label"] = suite_label(record)
        _write_record(out, record)
        write_suite_page(out, scenarios=True)
    return BenchmarkResult.from_folder(out)
