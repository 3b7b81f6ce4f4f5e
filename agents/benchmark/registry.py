"""Named policies for evaluation: the classical baselines, a do-nothing reference, and trained RL agents.

>>> from agents.benchmark.registry import make_policy
>>> policy, env_config = make_policy("tpm-case2", base_env_config)

``make_policy(name, base)`` returns the policy and the env configuration it must run in: the evaluation scenario
``base`` (a :class:`GeoSKConfig`: epoch, episode length, GPS noise, spacecraft, force model, window, ...) with the
settings the policy needs on top (the target point method plays thrust arcs: ``action_mode="pulse"``,
``action_frame="EME2000"``). Every policy therefore sees the same scenario, and with the same env seed the same
injection error and the same GPS noise sequence.

Names (:data:`BASELINES`):

==============  ================================================================================================
``tpm-case1``   target point method, Ikenaga et al. 2017 Table 4 Case 1 (``configs/tpm_case1.yaml``)
``tpm-case2``   Case 2 (``configs/tpm_case2.yaml``)
``tpm-case3``   Case 3 (``configs/tpm_case3.yaml``)
``tpm-caseNb``  the same weights, planning every 0.10 d instead of Table 6's 0.15 d (``configs/tpm_caseNb.yaml``)
``lqr``         steady-state LQR on the Clohessy–Wiltshire model with observer and bias estimate (``configs/lqr.yaml``)
``lqr-raw``     the same LQR without its observer (``observer: false``): the raw GPS fix fed back
``lqr-ss``      the same as ``lqr`` on the Schweighart–Sedwick J2 model
``none``        no thrust (the uncontrolled drift, for reference)
``mpc``         receding-horizon minimum-fuel MPC behind the navigation filter (``configs/mpc.yaml``, agents/policies/mpc.py)
``mpc-lat022``  the same MPC with its latitude target at ±0.022°, the released PPO's largest latitude error
                (``configs/mpc_lat022.yaml``): the MPC at the agent's own error bounds
``oracle``      TRUE-state controller: a bound, not a competitor (``configs/oracle.yaml``, agents/policies/oracle.py)
``NAME+nav``    any name above behind the navigation filter (:class:`agents.policies.nav.NavFilteredPolicy`: the CW
                constant-gain filter of the RL agents, fed the thrust the policy commanded), e.g. ``tpm-case2b+nav``;
                the LQRs then run without their own observer (``lqr+nav``: filter → ``lqr-raw``)
==============  ================================================================================================

Any other name is a trained agent (:func:`agents.rl.policy.load_rl_policy`). How a name resolves
(:func:`resolve_name`), in this order, never depending on the working directory's contents unless it looks like a
path:

1. a name that LOOKS LIKE A PATH — it contains a ``/`` (or the OS separator), ends in ``.zip`` or starts with ``.``
   — is a ``train.py`` run folder or a model ``.zip`` on disk (``./ppo``, ``runs/ppo-2025``, ``model.zip``);
   FileNotFoundError if there is none;
2. otherwise a baseline above (or ``NAME+nav``);
3. otherwise a released agent, ``agents/released/<name>/`` (``ppo``, ``sac``) — a folder ``ppo`` in the working
   directory does not shadow it: write ``./ppo`` for that one.

The scenario is the evaluator's, for every policy: station, epoch, spacecraft, window, force model, noise, control
interval, length, reward are those of ``base``. What a policy may set is how its actions are played,
:data:`POLICY_ENV_KEYS` (``action_mode``, ``action_frame``: the target point method plays inertial thrust arcs, a
trained agent the mode and frame of its training); a policy that would change any other key of the scenario is
refused (ValueError naming the key and both values). :func:`resolve_policy` returns what each run records in
``metrics.json``: the env config as flown and the keys the policy imposed (``policy_env``).
"""
from __future__ import annotations

import inspect
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

from geosk_env.config import GeoSKConfig
from geosk_env.resources import packaged_config

from ..policies.base import Policy
from ..policies.lqr import LQRConfig, LQRPolicy
from ..policies.mpc import MPCPolicy
from ..policies.nav import NavFilteredPolicy
from ..policies.oracle import OraclePolicy
from ..policies.tpm import TargetPointPolicy
from ..policies.zero import ZeroPolicy
from .policyref import (PolicyRef, call_factory, check_is_policy, declared_policy_env, file_sha256,
                        import_target)

RELEASED = Path(__file__).resolve().parents[1] / "released"  # agents/released/, shipped in the wheel (package data)

# The env keys that belong to a policy, not to the scenario: how an action is played (the mode and the frame of the
# thrust command). Every other key of the env config is the scenario's, for every policy.
POLICY_ENV_KEYS = ("action_mode", "action_frame")
TPM_ENV = {"action_mode": "pulse", "action_frame": "EME2000"}
NAV_SUFFIX = "+nav"  # a classical policy behind agents.policies.nav.NavFilteredPolicy
THRUSTERS_SUFFIX = "+thrusters"  # a GeoSK-v0 baseline on an operations scenario's thrusters (ThrusterAllocation)


@dataclass(frozen=True)
class BaselineSpec:
    """A classical policy: the env settings it needs and how to build it from the resolved env config."""

    description: str
    env_overrides: dict[str, Any]
    build: Callable[[GeoSKConfig], Policy]
    nav_build: Callable[[GeoSKConfig], Policy] | None = None  # the policy put behind the filter (default: build)
    thrusters_env: dict[str, Any] | None = None  # its settings on a scenario with thrusters (None: it cannot fly them)
    # its settings when flown through NAME+thrusters (None: env_overrides): the allocation needs an RSW vector
    allocation_env: dict[str, Any] | None = None

    def overrides(self, scenario: GeoSKConfig, name: str) -> dict[str, Any]:
        """The env settings this baseline imposes on ``scenario``; ValueError if it cannot fly the scenario's
        thrusters (it commands GeoSK-v0's thrust vector)."""
        if scenario.thrusters is None:
            return dict(self.env_overrides)
        if self.thrusters_env is None:
            raise ValueError(f"{name} commands a thrust vector and cannot fly this scenario's body-fixed thrusters; "
                             f"'{name}{THRUSTERS_SUFFIX}' flies it with its vector allocated to them")
        return dict(self.thrusters_env)


def _tpm(case: int, variant: str = "") -> BaselineSpec:
    def build(cfg: GeoSKConfig) -> Policy:
        return TargetPointPolicy(cfg, packaged_config(f"tpm_case{case}{variant}.yaml"))

    extra = ", planning every 0.10 d" if variant == "b" else ""
    # through NAME+thrusters its ΔV direction is converted at the planning epoch into the fix's RSW frame and held
    # there over the arc (the method's RSW reading), which the allocation maps to the thrusters
    return BaselineSpec(f"target point method, Ikenaga et al. 2017 Case {case}{extra}", dict(TPM_ENV), build,
                        allocation_env={**TPM_ENV, "action_frame": "RSW"})


def _lqr_builder(model: str, observer: bool) -> Callable[[GeoSKConfig], Policy]:
    def build(cfg: GeoSKConfig) -> Policy:
        lqr_cfg = LQRConfig.from_yaml(packaged_config("lqr.yaml"))
        if model != lqr_cfg.model or observer != lqr_cfg.observer:
            lqr_cfg = LQRConfig.from_dict({**lqr_cfg.to_dict(), "model": model, "observer": observer})
        return LQRPolicy(cfg, lqr_cfg)

    return build


def _lqr(model: str, observer: bool = True) -> BaselineSpec:
    label = "Clohessy-Wiltshire" if model == "cw" else "Schweighart-Sedwick J2"
    nav = "observer + bias estimate" if observer else "raw GPS fix (no observer)"
    # behind the navigation filter the LQR's own observer is off: the filter replaces it
    return BaselineSpec(f"LQR on the {label} model, {nav}", {}, _lqr_builder(model, observer),
                        nav_build=_lqr_builder(model, False))


def _mpc(config: str = "mpc.yaml", what: str = "") -> BaselineSpec:
    """``mpc``: the receding-horizon convex MPC (agents/policies/mpc.py) behind the navigation filter."""
    def build(cfg: GeoSKConfig) -> Policy:
        return NavFilteredPolicy(MPCPolicy(cfg, packaged_config(config)), cfg)

    def raw(cfg: GeoSKConfig) -> Policy:  # behind '+nav' the filter comes from the suffix
        return MPCPolicy(cfg, packaged_config(config))

    # on a scenario's thrusters it plans each thruster's on-time and flies the scenario's mode (on/off: pulse)
    return BaselineSpec("receding-horizon minimum-fuel MPC (SOCP, Clarabel) behind the navigation filter" + what,
                        {"action_mode": "throttle", "action_frame": "RSW"}, build, nav_build=raw,
                        thrusters_env={"action_frame": "RSW"})


def _oracle(cfg: GeoSKConfig) -> Policy:
    return OraclePolicy(cfg, packaged_config("oracle.yaml"))


BASELINES: dict[str, BaselineSpec] = {
    "tpm-case1": _tpm(1),
    "tpm-case2": _tpm(2),
    "tpm-case3": _tpm(3),
    "tpm-case1b": _tpm(1, "b"),
    "tpm-case2b": _tpm(2, "b"),
    "tpm-case3b": _tpm(3, "b"),
    "lqr": _lqr("cw"),
    "lqr-raw": _lqr("cw", observer=False),
    "lqr-ss": _lqr("ss"),
    "none": BaselineSpec("no thrust (uncontrolled drift)", {}, ZeroPolicy),
    "mpc": _mpc(),
    "mpc-lat022": _mpc("mpc_lat022.yaml", ", latitude held to ±0.022° (the released PPO's)"),
    "oracle": BaselineSpec("true-state two-arcs-a-day controller, a bound (agents/policies/oracle.py)",
                           {"action_mode": "pulse", "action_frame": "RSW"}, _oracle),
}


def looks_like_path(name: str) -> bool:
    """True if a policy name is a filesystem path: it contains a ``/`` (or the OS separator), ends in ``.zip`` or
    starts with ``.`` (``./ppo``). Any other name is a baseline or a released agent, whatever the working folder
    holds."""
    return "/" in name or os.sep in name or name.endswith(".zip") or name.startswith(".")


def resolve_rl_path(name: str) -> Path | None:
    """The run folder / model file a non-baseline name refers to, or None (the rule: :func:`looks_like_path`).

    A path-like name is returned as a Path even if nothing is there (loading it then names the missing path); a
    plain name is a released agent or None.
    """
    if looks_like_path(name):
        return Path(name)
    if (RELEASED / name).is_dir():
        return RELEASED / name
    return None


def released_agents() -> list[str]:
    """Every released agent (``agents/released/<name>/`` with a ``config.yaml``), by name."""
    if not RELEASED.is_dir():
        return []
    return sorted(p.name for p in RELEASED.iterdir() if (p / "config.yaml").is_file() and not p.name.startswith("."))


# Baselines that take no ``+nav`` suffix: ``mpc`` already runs behind the filter, ``oracle`` reads the true state.
NO_NAV = {"mpc": "already runs behind the navigation filter", "mpc-lat022": "already runs behind the navigation filter",
          "oracle": "reads the true state, not the fix"}


def baseline_names(nav: bool = True) -> list[str]:
    """Every classical policy name, then (``nav``) each with the ``+nav`` suffix where it has a meaning."""
    names = list(BASELINES)
    return names + [n + NAV_SUFFIX for n in names if n not in NO_NAV] if nav else names


def nav_baseline(name: str) -> str | None:
    """The baseline behind the filter for a ``NAME+nav`` name, None for a name without a ``+`` suffix.

    ValueError naming the name for another suffix, or for ``+nav`` after something that is not a baseline.
    """
    stem, plus, suffix = name.rpartition("+")
    if not plus:
        return None
    if plus + suffix != NAV_SUFFIX:
        raise ValueError(f"unknown policy suffix '+{suffix}' in {name!r}; valid: '{NAV_SUFFIX}' (a classical "
                         "baseline behind the navigation filter, agents/policies/nav.py)")
    if stem not in BASELINES:
        raise ValueError(f"'{NAV_SUFFIX}' puts a classical baseline behind the navigation filter; {stem!r} is not "
                         f"one ({', '.join(BASELINES)}) — trained agents have their own filter (obs.filter)")
    if stem in NO_NAV:
        raise ValueError(f"{name!r}: '{stem}' takes no '{NAV_SUFFIX}' suffix: it {NO_NAV[stem]}; use {stem!r}")
    return stem


@dataclass
class ResolvedPolicy:
    """A policy ready to run: the policy, the env config it flies (the scenario + ``policy_env``), where it came from."""

    name: str
    policy: Policy
    env_config: GeoSKConfig
    policy_env: dict[str, Any] = field(default_factory=dict)  # the POLICY_ENV_KEYS the policy imposes
    source: str = "baseline"  # "baseline", the trained agent's run folder / model file, or the user policy's
    sha256: dict[str, str] = field(default_factory=dict)  # a user policy's source file (an agent's: jobs.py)


def with_policy_env(scenario: GeoSKConfig, policy_env: dict[str, Any], name: str) -> GeoSKConfig:
    """``scenario`` with the policy's own action settings; ValueError if the policy would set a scenario key."""
    bad = sorted(set(policy_env) - set(POLICY_ENV_KEYS))
    if bad:
        raise ValueError(f"{name}: a policy may set only {list(POLICY_ENV_KEYS)} of the env; it asks for {bad}, "
                         "which belong to the scenario")
    mode = policy_env.get("action_mode", scenario.action_mode)
    if scenario.firing is not None and scenario.firing.active and mode != scenario.action_mode:
        raise ValueError(f"{name}: this scenario's thrusters fire on/off under firing rules, so its action_mode "
                         f"{scenario.action_mode!r} is the scenario's; the policy asks for {mode!r}")
    return scenario.with_overrides(**policy_env) if policy_env else scenario


def check_flies_scenario(name: str, scenario: GeoSKConfig, flown: GeoSKConfig) -> None:
    """ValueError naming the key and both values if ``flown`` differs from ``scenario`` outside POLICY_ENV_KEYS."""
    want, got = scenario.to_dict(), flown.to_dict()  # an absent operations option is not a key: .get
    differ = [k for k in (*want, *(k for k in got if k not in want))
              if k not in POLICY_ENV_KEYS and want.get(k) != got.get(k)]
    if differ:
        raise ValueError(f"{name} would not fly the requested scenario: "
                         + "; ".join(f"{k} is {want.get(k)!r} in the scenario but {got.get(k)!r} for the policy"
                                     for k in differ))


def resolve_policy(policy: "str | PolicyRef", scenario: GeoSKConfig) -> ResolvedPolicy:
    """The policy ``policy`` (a name, or a :class:`~agents.benchmark.policyref.PolicyRef`) on ``scenario`` (naming
    rule: module docstring; user policies: :mod:`agents.benchmark.policyref`; errors name the bad value).

    Every policy flies ``scenario`` with at most its own :data:`POLICY_ENV_KEYS` on top; a trained agent is rebuilt
    for the scenario (its navigation filter and scalings from the scenario's station, spacecraft, window and noise)
    and refused if the scenario changes what its actions or observations mean (control interval, layout).
    """
    if isinstance(policy, PolicyRef) and policy.kind != "name":
        out = _resolve_user(policy, scenario)
    else:
        target = policy.target if isinstance(policy, PolicyRef) else policy
        label = policy.name if isinstance(policy, PolicyRef) else policy
        out = _resolve_named(target, scenario)
        out.name = label
    check_flies_scenario(out.name, scenario, out.env_config)
    return out


def _resolve_user(ref: PolicyRef, scenario: GeoSKConfig) -> ResolvedPolicy:
    """A ``module:Name`` / ``file.py:Name`` / object policy on ``scenario``."""
    sha: dict[str, str] = {}
    if ref.kind == "import":
        obj, path = import_target(ref.target)
        sha = file_sha256(path)
    else:
        obj = ref.target
    env = declared_policy_env(obj, ref.name)
    cfg = with_policy_env(scenario, env, ref.name)
    is_instance = hasattr(obj, "predict") and not inspect.isclass(obj)
    if not is_instance and not callable(obj):
        check_is_policy(obj, ref.name, ref.source)  # raises: neither a policy nor a factory
    policy = obj if is_instance else call_factory(obj, cfg, ref.name)
    check_is_policy(policy, ref.name, ref.source)
    if not env:  # a factory's product may declare it instead
        env = declared_policy_env(policy, ref.name)
        cfg = with_policy_env(scenario, env, ref.name)
    return ResolvedPolicy(ref.name, policy, cfg, env, ref.source, sha)


def _resolve_named(name: str, scenario: GeoSKConfig) -> ResolvedPolicy:
    if not isinstance(name, str) or not name:
        raise ValueError(f"a policy name must be a non-empty string, got {name!r}")
    if name.endswith(THRUSTERS_SUFFIX):
        return _resolve_on_thrusters(name, scenario)
    path = resolve_rl_path(name)
    if path is None and name in BASELINES:
        spec = BASELINES[name]
        env = spec.overrides(scenario, name)
        cfg = with_policy_env(scenario, env, name)
        return ResolvedPolicy(name, spec.build(cfg), cfg, env)
    if path is None and nav_baseline(name) is not None:
        spec = BASELINES[nav_baseline(name)]
        env = spec.overrides(scenario, name)
        cfg = with_policy_env(scenario, env, name)
        return ResolvedPolicy(name, NavFilteredPolicy((spec.nav_build or spec.build)(cfg), cfg), cfg, env)
    if path is None:
        released = released_agents()
        raise ValueError(f"unknown policy {name!r}: not a baseline ({', '.join(BASELINES)}; each also "
                         f"with '{NAV_SUFFIX}', and '{THRUSTERS_SUFFIX}' on a scenario with thrusters), not a "
                         f"released agent ({', '.join(released) or 'none'}); a run folder or model file must be written as a path (e.g. ./{name}, runs/{name}); your own "
                         "policy as 'module:Class' or 'path/to/file.py:Class'")
    from ..extras import require_rl

    require_rl(f"the trained agent {name!r}")
    from ..rl.policy import load_rl_policy  # torch and SB3: only when an agent is asked for

    policy = load_rl_policy(path, scenario=scenario)
    out = ResolvedPolicy(name, policy, policy.env_config, dict(policy.policy_env), str(path))
    with_policy_env(scenario, out.policy_env, name)  # refuses a key outside POLICY_ENV_KEYS
    return out


def thrusters_stem(name: str) -> str:
    """NAME of a ``NAME+thrusters`` name; ValueError unless NAME is a classical baseline (or one with ``+nav``)."""
    stem = name[: -len(THRUSTERS_SUFFIX)]
    if resolve_rl_path(stem) is not None or (stem not in BASELINES and nav_baseline(stem) is None):
        raise ValueError(f"'{THRUSTERS_SUFFIX}' takes a classical baseline ({', '.join(BASELINES)}, each also with "
                         f"'{NAV_SUFFIX}'); {stem!r} is not one")
    return stem


def _resolve_on_thrusters(name: str, scenario: GeoSKConfig) -> ResolvedPolicy:
    """``NAME+thrusters``: the baseline NAME planning on the scenario without its operations options (in throttle
    mode), its thrust vector allocated to the scenario's thrusters (:mod:`agents.policies.allocation`)."""
    from ..policies.allocation import ThrusterAllocation

    stem = name[: -len(THRUSTERS_SUFFIX)]
    if scenario.thrusters is None:
        raise ValueError(f"{name!r}: '{THRUSTERS_SUFFIX}' flies a baseline on a scenario's thrusters; this scenario "
                         f"has none (use {stem!r})")
    thrusters_stem(name)
    base = scenario.without_ops().with_overrides(action_mode="throttle")
    spec = BASELINES[nav_baseline(stem) or stem]
    if spec.allocation_env is None:
        inner = _resolve_named(stem, base).policy
    else:
        cfg = with_policy_env(base, spec.allocation_env, stem)
        if stem in BASELINES:
            inner = spec.build(cfg)
        else:  # the filter coasts on the scenario's held fixes (it reads their age); the planner sees the 19
            nav_cfg = cfg if scenario.navigation is None else cfg.with_overrides(
                navigation=scenario.to_dict()["navigation"])
            inner = NavFilteredPolicy((spec.nav_build or spec.build)(cfg), nav_cfg)
    return ResolvedPolicy(name, ThrusterAllocation(inner, scenario), scenario, {})


def make_policy(name: str, base: GeoSKConfig) -> tuple[Policy, GeoSKConfig]:
    """The policy called ``name`` and the env config it runs in (``base`` plus the policy's own action settings)."""
    r = resolve_policy(name, base)
    return r.policy, r.env_config
