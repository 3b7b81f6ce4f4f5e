"""The results model: what an evaluation produced, as frozen dataclasses with to/from JSON.

>>> result = BenchmarkResult.from_folder("reports/mine")     # a suite folder or a single-scenario folder
>>> result.benchmark_result, result.label                    # False, "not a benchmark result: 2 days, seeds 0"
>>> result.leaderboard[0].policy, result.runs("mpc")[0].dv_over_ideal

The files on disk (``metrics.json`` per scenario, ``suite.json``, ``leaderboard.json``) are the one contract between
the process pool, Ray and the reports: every backend writes the same rows, the reports read them, and
:meth:`BenchmarkResult.from_folder` turns them into these objects (``agents.benchmark.api.evaluate`` returns one).

What counts as a benchmark result, and the label of what does not: :mod:`agents.benchmark.protocol`.
"""
from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Mapping

from .leaderboard import build_leaderboard, rank, run_complete, scenario_entries
from .protocol import scenario_label

@dataclass(frozen=True)
class Yardstick:
    """A scenario's yardsticks per year over the run's own span: the ideal ΔV (EME2000 equator, N–S + E–W), the
    steady-state physical limit, and the episode bound (the least this episode allows)."""

    days: float
    ideal_mps_per_year: float | None
    physical_limit_mps_per_year: float | None
    episode_bound_mps_per_year: float | None

    @classmethod
    def from_record(cls, ideal: Mapping[str, Any] | None, days: float) -> "Yardstick":
        ideal = ideal or {}
        pl = ideal.get("physical_limit") or {}
        get = lambda d, k: None if d.get(k) is None else float(d[k])  # noqa: E731
        return cls(float(days), get(ideal, "total_mps_per_year"), get(pl, "total_mps_per_year"),
                   get(pl, "episode_bound_mps_per_year") or None)


@dataclass(frozen=True)
class RunResult:
    """One (policy, scenario, seed) run: the headline metrics, and every metric of its ``metrics.json`` row."""

    policy: str
    scenario: str
    seed: int
    days_flown: float
    complete: bool                     # flew the whole span asked for
    dv_mps_per_year: float
    dv_over_ideal: float | None
    dv_over_bound: float | None        # ΔV / the episode bound (>= 1 for every physical run)
    max_abs_lon_err_deg: float
    max_abs_lat_err_deg: float
    violations: int
    time_outside_window_frac: float
    policy_source: str
    metrics: Mapping[str, Any] = field(default_factory=dict, compare=False, repr=False)


@dataclass(frozen=True)
class ScenarioResult:
    """Every run on one scenario, with its yardstick and the command that reproduces the folder."""

    name: str
    days: float
    seeds: tuple[int, ...]
    command: str
    yardstick: Yardstick
    runs: tuple[RunResult, ...]
    folder: str


@dataclass(frozen=True)
class Stat:
    mean: float
    min: float
    max: float

    @classmethod
    def of(cls, d: Mapping[str, float] | None) -> "Stat | None":
        return None if not d else cls(float(d["mean"]), float(d["min"]), float(d["max"]))


@dataclass(frozen=True)
class LeaderboardRow:
    """One row of the suite-wide (or, for a single scenario, the scenario's) board."""

    rank: int | None
    policy: str
    status: str
    dv_over_ideal: Stat | None
    dv_over_bound: Stat | None
    dv_mps_per_year: Stat | None
    max_window_err_deg: Stat | None
    violations: int

    @classmethod
    def from_entry(cls, e: Mapping[str, Any]) -> "LeaderboardRow":
        return cls(e.get("rank"), e["policy"], e["status"], Stat.of(e.get("dv_over_ideal")),
                   Stat.of(e.get("dv_over_bound")), Stat.of(e.get("dv_mps_per_year")),
                   Stat.of(e.get("max_window_err_deg")), int(e["violations"]["total"]))


def _run(scenario: str, row: Mapping[str, Any], y: Yardstick, asked_days: float, dt_s: float) -> RunResult:
    dv = float(row["dv_mps_per_year"])
    return RunResult(
        policy=row["policy"], scenario=scenario, seed=int(row["seed"]), days_flown=float(row["days"]),
        complete=run_complete(row["days"], asked_days, dt_s), dv_mps_per_year=dv,
        dv_over_ideal=dv / y.ideal_mps_per_year if y.ideal_mps_per_year else None,
        dv_over_bound=dv / y.episode_bound_mps_per_year if y.episode_bound_mps_per_year else None,
        max_abs_lon_err_deg=float(row["max_abs_lon_err_deg"]), max_abs_lat_err_deg=float(row["max_abs_lat_err_deg"]),
        violations=int(row["violations"]), time_outside_window_frac=float(row["time_outside_window_frac"]),
        policy_source=str(row.get("policy_source", "")), metrics=dict(row))


def scenario_result(name: str, doc: Mapping[str, Any], folder: str) -> ScenarioResult:
    """A :class:`ScenarioResult` from a scenario's ``metrics.json`` document."""
    sc = doc["scenario"]
    y = Yardstick.from_record(doc.get("ideal_dv"), float(sc["days"]))
    dt_s = float(sc.get("config", {}).get("control_interval_s", 0.0))
    runs = tuple(_run(name, r, y, float(sc["days"]), dt_s) for r in doc["runs"])
    return ScenarioResult(name, float(sc["days"]), tuple(int(s) for s in sc["seeds"]), str(sc.get("command", "")),
                          y, runs, folder)


@dataclass(frozen=True)
class BenchmarkResult:
    """What one evaluation produced: per-run metrics with their yardsticks, the leaderboard, and the label."""

    suite: str | None                  # None: a single-scenario evaluation
    benchmark_result: bool
    label: str                         # "" for a benchmark result, else "not a benchmark result: ..."
    seeds: tuple[int, ...]
    scenarios: tuple[ScenarioResult, ...]
    leaderboard: tuple[LeaderboardRow, ...]
    folder: str
    command: str = ""

    def runs(self, policy: str | None = None, scenario: str | None = None) -> list[RunResult]:
        """Every run, or those of one policy and/or one scenario."""
        return [r for s in self.scenarios for r in s.runs
                if (policy is None or r.policy == policy) and (scenario is None or r.scenario == scenario)]

    def row(self, policy: str) -> LeaderboardRow:
        for r in self.leaderboard:
            if r.policy == policy:
                return r
        raise KeyError(f"no policy {policy!r} on the leaderboard; it has {[r.policy for r in self.leaderboard]}")

    # -- JSON ------------------------------------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    def to_json(self, indent: int | None = 1) -> str:
        return json.dumps(self.to_dict(), indent=indent, default=str)

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> "BenchmarkResult":
        def stat(x):
            return None if x is None else Stat(**x)

        scen = tuple(ScenarioResult(
            s["name"], float(s["days"]), tuple(s["seeds"]), s["command"], Yardstick(**s["yardstick"]),
            tuple(RunResult(**r) for r in s["runs"]), s["folder"]) for s in d["scenarios"])
        board = tuple(LeaderboardRow(b["rank"], b["policy"], b["status"], stat(b["dv_over_ideal"]),
                                     stat(b["dv_over_bound"]), stat(b["dv_mps_per_year"]),
                                     stat(b["max_window_err_deg"]), int(b["violations"])) for b in d["leaderboard"])
        return cls(d["suite"], bool(d["benchmark_result"]), d["label"], tuple(d["seeds"]), scen, board, d["folder"],
                   d.get("command", ""))

    @classmethod
    def from_json(cls, text: str) -> "BenchmarkResult":
        return cls.from_dict(json.loads(text))

    @classmethod
    def from_folder(cls, folder: str | Path) -> "BenchmarkResult":
        """The result of an evaluation folder: a suite folder (``suite.json``) or a single-scenario folder."""
        folder = Path(folder)
        if (folder / "suite.json").is_file():
            board = build_leaderboard(folder)
            scen = []
            for s in board["scenarios"]:
                path = folder / s["name"] / "metrics.json"
                if path.is_file() and s["name"] not in board["partial"]:
                    scen.append(scenario_result(s["name"], json.loads(path.read_text()), str(folder / s["name"])))
            return cls(board["suite"], board["benchmark_result"], board["label"], tuple(board["seeds"]), tuple(scen),
                       tuple(LeaderboardRow.from_entry(e) for e in board["suite_board"]), str(folder),
                       board["command"])
        path = folder / "metrics.json"
        if not path.is_file():
            raise FileNotFoundError(f"no metrics.json nor suite.json in {folder}")
        doc = json.loads(path.read_text())
        sc = doc["scenario"]
        label = sc.get("label") or scenario_label(float(sc["days"]), sc["seeds"])
        s = scenario_result("scenario", doc, str(folder))
        board = rank(scenario_entries(doc)) if doc.get("ideal_dv") else []
        return cls(None, False, label, tuple(sc["seeds"]), (s,), tuple(LeaderboardRow.from_entry(e) for e in board),
                   str(folder), str(sc.get("command", "")))
