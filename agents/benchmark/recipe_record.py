"""What a recipe is, checked before it is scored: its members (one ``train.py`` network per training seed), each
member's training seed and the command that trains it, the released member, and the rule that chose it.

A recipe is a training config and a list of training seeds. Its members are run folders (or released agents) whose
``config.yaml`` must be that config with only ``train.seed`` changed (and the settings of the run's output,
:data:`OUTPUT_ONLY`): a member trained with anything else (another learning rate, more steps) is refused, naming
the keys that differ, so a recipe's spread is the spread of its seeds and nothing else. The recipes the project ships
are in ``configs/recipes.yaml``::

    ppo-recipe:
      config: ppo.yaml                       # configs/ppo.yaml, the python train.py default
      members: [agents/released/recipes/ppo-recipe/seed-0, agents/released/recipes/ppo-recipe/seed-1, ppo, ...]

``evaluate.py --recipe ppo-recipe`` names one of them; ``--recipe NAME=RUN,RUN,...`` is a recipe of your own (its
members' configs must agree with each other except for the seed). The checked recipe (:class:`Recipe`) is recorded
in the suite folder's ``suite.json`` (``recipes``), where the leaderboard reads it.

**Release rule** (:data:`RELEASE_RULE`): the released network of a recipe is, among the recipe's members ranked on
the ``validation`` suite's leaderboard (every run complete, zero violations), those whose every run holds both axes
within :data:`RELEASE_MAX_ERR_DEG` (±0.05°, half the benchmark's ±0.1° window), the one with the lowest mean ΔV /
ideal. Ranking by ΔV alone among the window-holders would reward a lower ΔV bought with a wider error, which the
benchmark does not count as better. :func:`release_choice` applies it to a board.
"""
from __future__ import annotations

import hashlib
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping, Sequence

import yaml

from .registry import released_agents, resolve_rl_path

RECIPES_FILE = Path(__file__).resolve().parents[2] / "configs" / "recipes.yaml"
# settings of a run's output, not of what it trains: members may differ in them (tune.py turns the progress bar off)
OUTPUT_ONLY = ("train.progress_bar", "train.log_interval", "train.checkpoint_freq", "train.keep_replay_buffers")
RELEASE_MAX_ERR_DEG = 0.05  # the benchmark's error target: half the ±0.1° window, on both axes
RELEASE_RULE = ("on the validation suite, among the recipe's members with every run complete, zero violations and "
                f"both axes within ±{RELEASE_MAX_ERR_DEG}° in every run, the one with the lowest mean ΔV / ideal")


@dataclass(frozen=True)
class RecipeMember:
    """One training seed's network: the policy name it is flown under, its seed and the command that trains it."""

    policy: str
    seed: int
    command: str
    config_sha256: str  # of the member's config.yaml as trained
    released: bool      # a released agent (agents/released/<name>/)


@dataclass(frozen=True)
class Recipe:
    name: str
    config: str | None  # the shipped train.py config the members were trained from, or None (a user's recipe)
    members: tuple[RecipeMember, ...]

    @property
    def policies(self) -> list[str]:
        return [m.policy for m in self.members]

    @property
    def seeds(self) -> list[int]:
        return [m.seed for m in self.members]

    @property
    def released(self) -> str | None:
        return next((m.policy for m in self.members if m.released), None)

    def to_dict(self) -> dict[str, Any]:
        return {"config": self.config, "members": [m.__dict__.copy() for m in self.members],
                "released": self.released, "release_rule": RELEASE_RULE}

    @classmethod
    def from_dict(cls, name: str, d: Mapping[str, Any]) -> "Recipe":
        return cls(name, d.get("config"), tuple(RecipeMember(**m) for m in d["members"]))


def shipped_recipes(path: str | Path = RECIPES_FILE) -> dict[str, dict[str, Any]]:
    """The recipe declarations of ``configs/recipes.yaml`` (name → ``config``, ``members``), keys checked."""
    path = Path(path)
    if not path.is_file():
        return {}
    raw = yaml.safe_load(path.read_text()) or {}
    if not isinstance(raw, Mapping):
        raise ValueError(f"{path}: a mapping of recipe names, got {type(raw).__name__}")
    for name, d in raw.items():
        if not isinstance(d, Mapping) or set(d) - {"config", "members", "description"} or "members" not in d:
            raise ValueError(f"{path}: recipe {name!r} takes config, members (a list) and description, got {d!r}")
    return {str(k): dict(v) for k, v in raw.items()}


def _diff(a: Mapping[str, Any], b: Mapping[str, Any], prefix: str = "") -> list[str]:
    """The dotted keys whose values differ (the :data:`OUTPUT_ONLY` settings left out)."""
    out = []
    for k in sorted(set(a) | set(b)):
        x, y = a.get(k), b.get(k)
        if isinstance(x, Mapping) and isinstance(y, Mapping):
            out += _diff(x, y, f"{prefix}{k}.")
        elif x != y and f"{prefix}{k}" not in OUTPUT_ONLY:
            out.append(f"{prefix}{k}")
    return out


def _member_config(name: str, policy: str) -> tuple[Any, str]:
    """(the member's RunConfig, the sha256 of its config.yaml); ValueError if it is not a train.py network."""
    from agents.rl.config import RunConfig

    path = resolve_rl_path(policy)
    cfg_path = None if path is None else (path if path.is_dir() else path.parent) / "config.yaml"
    if cfg_path is None or not cfg_path.is_file():
        raise ValueError(f"recipe {name!r}: member {policy!r} is not a train.py network (no config.yaml"
                         f"{'' if cfg_path is None else ' at ' + str(cfg_path)}): a recipe's members are trained "
                         "networks, one per training seed")
    text = cfg_path.read_bytes()
    try:
        cfg = RunConfig.from_dict(yaml.safe_load(text))
    except ValueError as e:
        raise ValueError(f"recipe {name!r}: member {policy!r}: {cfg_path}: {e}") from None
    return cfg, hashlib.sha256(text).hexdigest()


def resolve_recipe(name: str, members: Sequence[str], config: str | None = None) -> Recipe:
    """The checked :class:`Recipe` (module docstring); ValueError naming a member that breaks a rule."""
    from agents.rl.config import load_run_config

    if not name or not str(name).strip():
        raise ValueError("a recipe needs a name")
    if len(members) < 1 or len(set(members)) != len(members):
        raise ValueError(f"recipe {name!r}: members must be distinct and at least one, got {list(members)}")
    cfgs = [(_m, *_member_config(name, _m)) for _m in members]
    seeds = [c.train.seed for _, c, _ in cfgs]
    dup = sorted({s for s in seeds if seeds.count(s) > 1})
    if dup:
        raise ValueError(f"recipe {name!r}: training seed(s) {dup} appear in more than one member: "
                         + ", ".join(f"{m} (seed {s})" for (m, _, _), s in zip(cfgs, seeds) if s in dup))
    ref = cfgs[0][1].to_dict()
    for m, c, _ in cfgs[1:]:
        d = c.to_dict()
        d["train"]["seed"] = ref["train"]["seed"]
        keys = _diff(ref, d)
        if keys:
            raise ValueError(f"recipe {name!r}: member {m!r} was trained with another config than "
                             f"{cfgs[0][0]!r}, not only another seed: {', '.join(keys)} differ")
    out = []
    released = set(released_agents())
    for (m, c, sha), seed in zip(cfgs, seeds):
        if config is not None:
            want = load_run_config(config, sets=[f"train.seed={seed}"]).to_dict()
            keys = _diff(want, c.to_dict())
            if keys:
                raise ValueError(f"recipe {name!r}: member {m!r} (seed {seed}) is not configs/{config} with "
                                 f"train.seed={seed}: {', '.join(keys)} differ")
            cmd = f"python train.py --config configs/{config} --set train.seed={seed}"
        else:
            path = resolve_rl_path(m)
            cmd = f"python train.py --config {path if path.is_dir() else path.parent}/config.yaml"
        out.append(RecipeMember(m, int(seed), cmd, sha, m in released))
    if sum(x.released for x in out) > 1:
        raise ValueError(f"recipe {name!r}: more than one member is a released agent: "
                         f"{[x.policy for x in out if x.released]}")
    return Recipe(name, config, tuple(out))


def parse_recipe_args(items: Sequence[str], policies: Sequence[str] | None = None,
                      path: str | Path = RECIPES_FILE) -> list[Recipe]:
    """``--recipe`` values: ``NAME`` (a recipe of ``configs/recipes.yaml``) or ``NAME=POLICY,POLICY,...``; each
    checked (:func:`resolve_recipe`); with ``policies``, every member must be one of them."""
    shipped = shipped_recipes(path)
    out: dict[str, Recipe] = {}
    for item in items:
        name, sep, rest = item.partition("=")
        name = name.strip()
        if sep:
            ms = [m.strip() for m in rest.split(",") if m.strip()]
            if not name or not ms:
                raise ValueError(f"--recipe takes NAME or NAME=POLICY,POLICY,... got {item!r}")
            config = None
        elif name in shipped:
            ms, config = [str(m) for m in shipped[name]["members"]], shipped[name].get("config")
        else:
            raise ValueError(f"--recipe {item!r}: not a shipped recipe ({', '.join(shipped) or 'none'}; "
                             "configs/recipes.yaml) and not NAME=POLICY,POLICY,...")
        if name in out:
            raise ValueError(f"--recipe {name!r} given twice")
        if policies is not None:
            if name in policies:
                raise ValueError(f"recipe {name!r} has the name of a policy of the run: give it another")
            missing = [m for m in ms if m not in policies]
            if missing:
                raise ValueError(f"recipe {name!r}: members {missing} are not policies of the run "
                                 f"(policies: {list(policies)})")
        out[name] = resolve_recipe(name, ms, config)
    return list(out.values())


def release_choice(board: Mapping[str, Any], recipe: str) -> str | None:
    """The member :data:`RELEASE_RULE` picks for ``recipe`` on a (validation) suite's leaderboard (its members ranked
    among themselves by ΔV / ideal, ``board["recipes"][recipe]["member_board"]``): the best-ranked member whose worst
    run holds both axes within :data:`RELEASE_MAX_ERR_DEG`; None if no member qualifies."""
    if recipe not in (board.get("recipes") or {}):
        raise ValueError(f"no recipe {recipe!r} on the board of {board.get('suite')!r} "
                         f"(recipes: {sorted(board.get('recipes') or {})})")
    ok = [e for e in board["recipes"][recipe]["member_board"] if e.get("rank") is not None
          and max(e["max_abs_lon_err_deg"]["max"], e["max_abs_lat_err_deg"]["max"]) <= RELEASE_MAX_ERR_DEG]
    return min(ok, key=lambda e: e["rank"])["policy"] if ok else None
