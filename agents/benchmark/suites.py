"""The benchmark's scenario suites: named scenarios (``configs/scenarios/<name>.yaml``) grouped in ``configs/suites.yaml``.

>>> suite = load_suite("test")                       # Suite(name, description, scenarios)
>>> [s.name for s in suite.scenarios]
>>> cfg = suite.scenarios[0].evaluation_config()     # the GeoSKConfig a policy is evaluated on
>>> load_scenario("my_scenario.yaml"), load_suite("my_suite.yaml")   # a user's files, in the same formats

A scenario file holds GeoSK-v0 config keys only (:class:`GeoSKConfig`), so that a training config can start from it
(``env: {config: configs/scenarios/train-143e-2024.yaml}``). Evaluated, it runs from its ``epoch`` for its
``episode_days``, with ``epoch_range_days = 0`` and no termination on a window exit
(:func:`agents.benchmark.episodes.evaluation_config`).

The protocol and the suites' contents: ``docs/benchmark.md``. The rule that keeps ``test`` held out
(:func:`held_out_from`): no test scenario's time span overlaps that of any ``train`` or ``validation`` scenario
(training draws start epochs over ``[epoch, epoch + epoch_range_days]`` and runs ``episode_days`` from each), and the
suite as a whole has a station longitude and a spacecraft that no ``train`` scenario has.

Loading only: running a suite is :func:`agents.benchmark.api.run_suite`. Every policy flies every scenario
(``agents.benchmark.registry.resolve_policy``: a trained agent is rebuilt for the scenario's station, spacecraft,
window and noise); :func:`off_scenario` says why one cannot (a trained agent whose control interval is not the
scenario's). The policies a suite run leaves out of its default set, with the reasons, are data in
``configs/suites.yaml`` (``left_out_by_default``, :func:`left_out_by_default`).
"""
from __future__ import annotations

import re
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any, Mapping, Sequence

import yaml

from geosk_env.dynamics.constants import SECONDS_PER_DAY
from geosk_env.config import GeoSKConfig
from geosk_env.dynamics.timescales import Epoch
from geosk_env.resources import configs_dir

from .episodes import evaluation_config
from .jobs import check_unique
from .policyref import policy_ref
from .registry import (BASELINES, THRUSTERS_SUFFIX, looks_like_path, nav_baseline, resolve_policy, resolve_rl_path,
                       thrusters_stem)

SUITES_FILE = "suites.yaml"
SCENARIO_DIR = "scenarios"
SUITE_NAMES = ("train", "validation", "test")  # the suites the protocol needs (others may be added)
NAME_RE = re.compile(r"^[a-z0-9][a-z0-9-]*$")
# env keys a policy may set for itself (its action interface); every other key is the scenario's
POLICY_KEYS = ("action_mode", "action_frame")  # = agents.benchmark.registry.POLICY_ENV_KEYS
DAY_S = SECONDS_PER_DAY  # s


@dataclass(frozen=True)
class Scenario:
    """One named scenario: a GeoSK-v0 config file (``configs/scenarios/<name>.yaml``, or a user's) and its config.
    ``shipped``: one of the benchmark's own files."""

    name: str
    path: Path
    config: GeoSKConfig
    shipped: bool = True

    @property
    def days(self) -> float:
        """Evaluation length [days]: the file's ``episode_days``."""
        return float(self.config.episode_days)

    def evaluation_config(self) -> GeoSKConfig:
        """The config a policy is evaluated on: from ``epoch`` for ``days``, no epoch range, no termination."""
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
    """A named, ordered set of scenarios. ``source``: ``configs/suites.yaml`` for the benchmark's own suites, the
    file it came from for a user's, ``""`` for an ad-hoc list (``--scenario``)."""

    name: str
    description: str
    scenarios: tuple[Scenario, ...]
    source: str = SUITES_FILE
    policies: tuple[str, ...] = ()  # the suite's default policy set (empty: evaluate.py's)

    @property
    def shipped(self) -> bool:
        """One of the benchmark's own suites, with the benchmark's own scenario files."""
        return self.source == SUITES_FILE and all(s.shipped for s in self.scenarios)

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


def looks_like_file(ref: str) -> bool:
    """A scenario or suite given as a file: it ends in ``.yaml``/``.yml`` or contains a path separator."""
    return ref.endswith((".yaml", ".yml")) or "/" in ref or "\\" in ref


def load_scenario(ref: str | Path, relative_to: Path | None = None) -> Scenario:
    """A shipped scenario by name, or a scenario file (a GeoSK-v0 config YAML: every key a :class:`GeoSKConfig` key,
    unknown keys refused); ValueError listing the shipped names, FileNotFoundError naming a missing file.
    ``relative_to``: the folder a relative file path is read from (a suite file's)."""
    text = str(ref)
    if isinstance(ref, Path) or looks_like_file(text):
        path = Path(text)
        if relative_to is not None and not path.is_absolute():
            path = relative_to / path
        if not path.is_file():
            raise FileNotFoundError(f"scenario file not found: {path}")
        return Scenario(path.stem, path, GeoSKConfig.from_yaml(path), shipped=False)
    if not NAME_RE.match(text) or not (scenarios_dir() / f"{text}.yaml").is_file():
        raise ValueError(f"unknown scenario {text!r}; valid: {', '.join(scenario_names())} (or a scenario file, "
                         "path/to/scenario.yaml)")
    path = scenarios_dir() / f"{text}.yaml"
    return Scenario(text, path, GeoSKConfig.from_yaml(path))


LEFT_OUT_KEY = "left_out_by_default"  # in configs/suites.yaml: the policies a suite run leaves out by default


def _read_suites_file(path: Path) -> dict[str, Any]:
    if not path.is_file():
        raise FileNotFoundError(f"suite file not found: {path}")
    try:
        raw = yaml.safe_load(path.read_text()) or {}
    except yaml.YAMLError as exc:
        raise ValueError(f"{path}: not valid YAML: {' '.join(str(exc).split())}") from None
    if not isinstance(raw, Mapping):
        raise ValueError(f"{path}: must map suite names to {{description, scenarios}}, got {type(raw).__name__}")
    return dict(raw)


def _suites_raw() -> dict[str, Any]:
    raw = _read_suites_file(configs_dir() / SUITES_FILE)
    raw.pop(LEFT_OUT_KEY, None)
    return raw


def left_out_by_default() -> dict[str, str]:
    """Policies a suite run leaves out of its default set, with the reason (``configs/suites.yaml``)."""
    raw = _read_suites_file(configs_dir() / SUITES_FILE).get(LEFT_OUT_KEY) or {}
    if not isinstance(raw, Mapping) or not all(isinstance(v, str) for v in raw.values()):
        raise ValueError(f"{SUITES_FILE}: {LEFT_OUT_KEY} must map policy names to reasons")
    return {str(k): " ".join(v.split()) for k, v in raw.items()}


def suite_names() -> list[str]:
    """The suites of ``configs/suites.yaml``, in file order."""
    return list(_suites_raw())


def _suite_from_entry(name: str, entry: Any, where: str, source: str, relative_to: Path | None) -> Suite:
    if not isinstance(entry, Mapping) or set(entry) - {"description", "scenarios", "policies"} \
            or "scenarios" not in entry:
        raise ValueError(f"{where} must be a mapping with keys 'scenarios' (a list of names), 'description' and "
                         "optionally 'policies' (its default policy set)")
    pol = entry.get("policies", [])
    if not isinstance(pol, list) or not all(isinstance(n, str) and n for n in pol):
        raise ValueError(f"{where}: 'policies' must be a list of policy names, got {pol!r}")
    names = entry["scenarios"]
    if not isinstance(names, list) or not names or not all(isinstance(n, str) for n in names):
        raise ValueError(f"{where}: 'scenarios' must be a non-empty list of scenario names, got {names!r}")
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise ValueError(f"{where}: scenario(s) listed twice: {dup}")
    try:
        scen = tuple(load_scenario(n, relative_to) for n in names)
    except (ValueError, FileNotFoundError) as exc:
        raise ValueError(f"{where}: {exc}") from None
    dup = sorted({s.name for s in scen if [x.name for x in scen].count(s.name) > 1})
    if dup:
        raise ValueError(f"{where}: two scenarios share the name(s) {dup} (the output folders would collide)")
    return Suite(name, " ".join(str(entry.get("description", "")).split()), scen, source, tuple(pol))


def load_suite(ref: str | Path) -> Suite:
    """A shipped suite by name, or a user's suite file (the format of ``configs/suites.yaml``: ``NAME:
    {description, scenarios: [shipped names or scenario files, relative to the suite file]}``; a file with several
    suites takes ``FILE:NAME``). ValueError listing the valid names."""
    text = str(ref)
    if isinstance(ref, Path) or looks_like_file(text.rsplit(":", 1)[0] if ":" in text else text):
        file, _, pick = text.rpartition(":") if re.search(r"\.ya?ml:[^/\\]+$", text) else (text, "", "")
        path = Path(file)
        raw = _read_suites_file(path)
        raw.pop(LEFT_OUT_KEY, None)
        if not raw:
            raise ValueError(f"{path}: no suite in the file")
        if not pick:
            if len(raw) > 1:
                raise ValueError(f"{path} holds several suites ({', '.join(raw)}): give {path}:NAME")
            pick = next(iter(raw))
        if pick not in raw:
            raise ValueError(f"{path}: no suite {pick!r}; it has {', '.join(raw)}")
        return _suite_from_entry(str(pick), raw[pick], f"{path}: suite {pick!r}", str(path), path.parent)
    raw = _suites_raw()
    if text not in raw:
        raise ValueError(f"unknown suite {text!r}; valid: {', '.join(raw)} (or a suite file, path/to/suite.yaml)")
    return _suite_from_entry(text, raw[text], f"{SUITES_FILE}: suite {text!r}", SUITES_FILE, None)


def load_suites() -> dict[str, Suite]:
    return {n: load_suite(n) for n in suite_names()}


def named_scenarios(names: Sequence[str | Path]) -> Suite:
    """An ad-hoc suite ``scenarios`` of the named scenarios or scenario files (``evaluate.py --scenario a,b``)."""
    names = [str(n) for n in names]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise ValueError(f"scenario(s) given twice: {dup}")
    if not names:
        raise ValueError(f"no scenario given; valid: {', '.join(scenario_names())}")
    scen = tuple(load_scenario(n) for n in names)
    dup = sorted({s.name for s in scen if [x.name for x in scen].count(s.name) > 1})
    if dup:
        raise ValueError(f"two scenarios share the name(s) {dup} (the output folders would collide); rename a file")
    return Suite("scenarios", "named scenarios", scen, "")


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
def check_policy_names(policies: Sequence[Any]) -> None:
    """ValueError (the registry's, naming the valid names) for a name that is no baseline, ``NAME+nav``, released agent
    or existing run folder / model file, and for duplicates; before anything runs. User policies are checked by
    :func:`off_scenario` (they are built for each scenario)."""
    refs = [policy_ref(p) for p in policies]
    check_unique([r.name for r in refs], [0])
    for r in refs:
        if r.kind != "name":
            continue
        n = r.target
        if n.endswith(THRUSTERS_SUFFIX) and not looks_like_path(n):
            thrusters_stem(n)  # a baseline on a scenario's thrusters: whether it has them is checked per scenario
            continue
        if looks_like_path(n) or n not in BASELINES and nav_baseline(n) is None:
            if resolve_rl_path(n) is None:
                resolve_policy(n, GeoSKConfig(episode_days=1.0))  # raises the registry's error naming the choices


def off_scenario(policy: Any, scenario: GeoSKConfig) -> str | None:
    """Why ``policy`` cannot fly ``scenario`` (the registry's refusal, e.g. a trained agent whose control interval
    is not the scenario's), or None if it flies it. Every policy flies the scenario with at most its own
    :data:`POLICY_KEYS` (``agents.benchmark.registry.resolve_policy`` refuses anything else); checked on a short copy.
    """
    probe = scenario.with_overrides(episode_days=2 * scenario.control_interval_s / DAY_S)
    try:
        r = resolve_policy(policy_ref(policy), probe)
    except ValueError as exc:
        return str(exc)
    want, got = probe.to_dict(), r.env_config.to_dict()
    # .get: an absent operations option is not in to_dict
    diff = [f"{f.name}={_short(got.get(f.name))} (scenario: {_short(want.get(f.name))})" for f in fields(GeoSKConfig)
            if f.name not in POLICY_KEYS and got.get(f.name) != want.get(f.name)]
    return ("it fixes " + ", ".join(diff)) if diff else None


def _short(v: Any) -> str:
    if isinstance(v, dict):
        return "{" + ", ".join(f"{k}: {x:g}" if isinstance(x, float) else f"{k}: {x}" for k, x in v.items()) + "}"
    return f"{v:g}" if isinstance(v, float) else str(v)


# Rough CPU seconds of one policy-year (benchmarks/bench_suite.py, docs/benchmark.md "Cost"): used only to start the
# longest episodes first, so that the pool does not end on one long episode with the other workers idle.
JOB_COST_S = {"mpc": 27.0, "oracle": 27.0, "sac": 14.0, "ppo": 13.0, "tpm-case2b+nav": 11.0, "tpm-case2+nav": 9.0,
              "tpm-case1+nav": 7.0, "lqr+nav": 4.6, "lqr-raw": 2.8, "lqr": 2.4}
DEFAULT_JOB_COST_S = 8.0  # the plain target point methods (6-8 s); an unknown agent counts as a TPM


