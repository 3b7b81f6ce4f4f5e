"""What a user can hand the benchmark as a policy, and how it becomes one: :class:`PolicyRef`.

A policy is given as one of

=====================================  ===========================================================================
``"tpm-case2b"``, ``"mpc"``, ``"ppo"``  a built-in name (a baseline, ``NAME+nav``, a released agent;
                                       :mod:`agents.benchmark.registry`)
``"runs/ppo-2025"``, ``"model.zip"``   a ``train.py`` run folder or a model file (a name that looks like a path)
``"mypkg.policies:MyPolicy"``          an importable module and an attribute in it
``"path/to/my_policy.py:MyPolicy"``    a Python file and an attribute in it
a policy object                        anything with ``predict(obs, state=None, episode_start=None,
                                       deterministic=True) -> (action, state)``, flown as given on every scenario
a factory                              a class or function called with the scenario's ``GeoSKConfig`` (or with
                                       nothing, if it takes no argument) that returns a policy object
=====================================  ===========================================================================

The attribute named by ``module:Name`` / ``file.py:Name`` is used as a factory if it is callable (a class, a
function) and as a policy object otherwise. **Importing a module or a file, like loading an agent zip, runs its
code**: give only code you trust.

A policy object may declare how its actions are played with a ``policy_env`` attribute (a mapping of
``action_mode`` and/or ``action_frame``; a class attribute works for a factory), e.g.
``policy_env = {"action_mode": "pulse", "action_frame": "EME2000"}`` for thrust arcs in inertial axes; the
default is GeoSK-v0's (``throttle``, ``RSW``). Any other scenario key is refused, as for the built-in policies.

A :class:`PolicyRef` is picklable when its target is (names and import strings always are), so that the worker
processes and Ray tasks rebuild the same policy; an object that does not pickle runs with ``workers=1`` only.
"""
from __future__ import annotations

import hashlib
import importlib
import importlib.util
import inspect
import pickle
import re
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

from geosk_env.config import GeoSKConfig

MODULE_REF = re.compile(r"^(?P<module>[A-Za-z_][\w.]*):(?P<attr>[A-Za-z_][\w.]*)$")
FILE_REF = re.compile(r"^(?P<file>.+\.py):(?P<attr>[A-Za-z_][\w.]*)$")
KINDS = ("name", "import", "object")


@dataclass(frozen=True)
class PolicyRef:
    """A policy as the runner passes it around: ``kind`` "name" (a built-in name or a run folder / model path),
    "import" (``module:Name`` or ``file.py:Name``) or "object" (a policy object or a factory, in ``target``).
    ``name`` is its label in every table and file."""

    name: str
    kind: str
    target: Any

    def __post_init__(self):
        if self.kind not in KINDS:
            raise ValueError(f"unknown policy reference kind {self.kind!r}; valid: {KINDS}")
        if not isinstance(self.name, str) or not self.name.strip():
            raise ValueError(f"a policy needs a non-empty name, got {self.name!r}")

    @property
    def source(self) -> str:
        """What a run records as ``policy_source`` for a user policy (the import string, or the object's type)."""
        if self.kind == "import":
            return str(self.target)
        if self.kind == "object":
            t = self.target
            what = t if inspect.isclass(t) or inspect.isfunction(t) else type(t)
            return f"python object {getattr(what, '__module__', '?')}.{getattr(what, '__qualname__', repr(what))}"
        return str(self.target)


def is_import_ref(text: str) -> bool:
    """True for ``module:Name`` and ``file.py:Name`` strings (a path-like run folder has no ``:Name``)."""
    return bool(isinstance(text, str) and (FILE_REF.match(text) or MODULE_REF.match(text)))


def policy_ref(policy: Any, name: str | None = None) -> PolicyRef:
    """A :class:`PolicyRef` for anything the module docstring lists; ValueError naming what it is not."""
    if isinstance(policy, PolicyRef):
        return policy if name is None else PolicyRef(name, policy.kind, policy.target)
    if isinstance(policy, str):
        if not policy.strip():
            raise ValueError("a policy name must be a non-empty string, got ''")
        kind = "import" if is_import_ref(policy) else "name"
        return PolicyRef(name or policy, kind, policy)
    if isinstance(policy, Path):
        return PolicyRef(name or str(policy), "name", str(policy) if "/" in str(policy) else f"./{policy}")
    if hasattr(policy, "predict") and callable(policy.predict) and not inspect.isclass(policy):
        return PolicyRef(name or type(policy).__name__, "object", policy)
    if callable(policy):
        return PolicyRef(name or getattr(policy, "__name__", type(policy).__name__), "object", policy)
    raise ValueError(f"not a policy: {policy!r} (give a name, a run folder, 'module:Class', 'file.py:Class', an "
                     "object with predict(obs), or a factory GeoSKConfig -> policy)")


def check_picklable(ref: PolicyRef) -> None:
    """ValueError if a policy object cannot be sent to a worker process (run it with ``workers=1``)."""
    if ref.kind != "object":
        return
    try:
        pickle.dumps(ref.target)
    except Exception as exc:  # noqa: BLE001 (any pickling failure means the same to the user)
        raise ValueError(f"policy {ref.name!r} ({ref.source}) cannot be sent to worker processes ({exc}); run it "
                         "with workers=1, or give it as 'module:Class' so that each worker imports it") from None


# -- importing user code ----------------------------------------------------------------------------------------
def _load_file_module(path: Path) -> Any:
    if not path.is_file():
        raise ValueError(f"policy file not found: {path}")
    key = "geosk_user_policy_" + hashlib.sha256(str(path.resolve()).encode()).hexdigest()[:16]
    if key in sys.modules:
        return sys.modules[key]
    spec = importlib.util.spec_from_file_location(key, path)
    if spec is None or spec.loader is None:
        raise ValueError(f"cannot load {path} as a Python module")
    module = importlib.util.module_from_spec(spec)
    sys.modules[key] = module
    try:
        spec.loader.exec_module(module)
    except Exception as exc:
        del sys.modules[key]
        raise ValueError(f"importing the policy file {path} failed: {type(exc).__name__}: {exc}") from exc
    return module


def import_target(ref: str) -> tuple[Any, Path | None]:
    """The object named by ``module:Name`` or ``file.py:Name`` and the file it came from (ValueError naming the
    module, file or attribute that is missing)."""
    m = FILE_REF.match(ref) or MODULE_REF.match(ref)
    if m is None:
        raise ValueError(f"{ref!r} is not 'module:Name' nor 'path/to/file.py:Name'")
    if "file" in m.groupdict():
        path = Path(m["file"])
        module = _load_file_module(path)
    else:
        try:
            module = importlib.import_module(m["module"])
        except ImportError as exc:
            raise ValueError(f"cannot import module {m['module']!r} for policy {ref!r}: {exc}") from None
        except Exception as exc:
            raise ValueError(f"importing module {m['module']!r} for policy {ref!r} failed: "
                             f"{type(exc).__name__}: {exc}") from exc
        path = Path(inspect.getsourcefile(module) or "") if getattr(module, "__file__", None) else None
    obj: Any = module
    for part in m["attr"].split("."):
        if not hasattr(obj, part):
            names = sorted(n for n in dir(module) if not n.startswith("_"))
            raise ValueError(f"{ref!r}: {getattr(module, '__name__', module)!r} has no attribute {part!r} "
                             f"(it has: {', '.join(names[:20]) or 'nothing public'})")
        obj = getattr(obj, part)
    return obj, path


def declared_policy_env(obj: Any, name: str) -> dict[str, Any]:
    """The ``policy_env`` a policy object or factory declares (module docstring); {} if none."""
    env = getattr(obj, "policy_env", None)
    if env is None:
        return {}
    if not isinstance(env, dict):
        raise ValueError(f"{name}: policy_env must be a mapping of action_mode / action_frame, got {env!r}")
    return dict(env)


def call_factory(factory: Callable[..., Any], cfg: GeoSKConfig, name: str) -> Any:
    """``factory(cfg)``, or ``factory()`` for one that takes no argument."""
    try:
        sig = inspect.signature(factory)
        takes = any(p.kind in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD, p.VAR_POSITIONAL)
                    for p in sig.parameters.values())
    except (TypeError, ValueError):  # a builtin without a signature: try the scenario
        takes = True
    try:
        return factory(cfg) if takes else factory()
    except Exception as exc:
        raise ValueError(f"building policy {name!r} failed: {type(exc).__name__}: {exc}") from exc


def check_is_policy(obj: Any, name: str, source: str) -> Any:
    """``obj`` if it has a callable ``predict``; ValueError naming it otherwise."""
    if not (hasattr(obj, "predict") and callable(getattr(obj, "predict"))):
        raise ValueError(f"{name!r} ({source}) is not a policy: {type(obj).__name__} has no predict(obs) method "
                         "(agents.policies.base.Policy is the interface)")
    return obj


def file_sha256(path: Path | None) -> dict[str, str]:
    """{file name: sha256} of the file user code came from ({} if unknown)."""
    if path is None or not Path(path).is_file():
        return {}
    return {Path(path).name: hashlib.sha256(Path(path).read_bytes()).hexdigest()}
