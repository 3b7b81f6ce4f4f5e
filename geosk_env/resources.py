"""The configuration files shipped with geosk (TPM cases, LQR, PPO/SAC defaults, scenarios), found by name.

One source: the top-level ``configs/`` folder of the repository. ``pyproject.toml`` installs it as the package
``geosk_configs``, so a wheel carries the same files, read with :mod:`importlib.resources`. From a source checkout
(``PYTHONPATH=<checkout>`` or an editable install) the checkout's own ``configs/`` is used, so that a worktree
never reads another tree's files.

>>> packaged_config("tpm_case2.yaml")      # Path of the file, wherever geosk is installed
"""
from __future__ import annotations

from importlib import resources
from pathlib import Path

CONFIG_PACKAGE = "geosk_configs"  # the installed name of configs/ (pyproject.toml [tool.setuptools] package-dir)
_ROOT = Path(__file__).resolve().parents[1]  # the checkout root, or site-packages when installed


def configs_dir() -> Path:
    """The folder of the shipped configuration files (the checkout's ``configs/``, else package ``geosk_configs``)."""
    if (_ROOT / "pyproject.toml").is_file() and (_ROOT / "configs" / "__init__.py").is_file():
        return _ROOT / "configs"  # a source checkout: geosk_env sits beside pyproject.toml and configs/
    root = resources.files(CONFIG_PACKAGE)
    if not isinstance(root, Path):  # e.g. a zip import: the policies read the files by path
        raise FileNotFoundError(f"the package {CONFIG_PACKAGE} is not a folder on disk ({root!r})")
    return root


def packaged_configs() -> list[str]:
    """File names of every shipped configuration (``*.yaml``), sorted."""
    return sorted(p.name for p in configs_dir().glob("*.yaml"))


def packaged_config(name: str) -> Path:
    """Path of the shipped configuration file ``name`` (e.g. ``"ppo.yaml"``); FileNotFoundError listing them."""
    path = configs_dir() / name
    if Path(name).name != name or not path.is_file():
        raise FileNotFoundError(f"no packaged config {name!r}; shipped: {', '.join(packaged_configs())}")
    return path


def resolve_config_path(path: str | Path) -> Path:
    """``path`` if it exists; else, for a bare file name of a shipped config (``sac.yaml``), that file; else ``path``
    unchanged (the caller's not-found error names it). Lets an installed ``geosk-train --config sac.yaml`` work; a
    benchmark scenario's name (``test-143e-2027``) is its file in ``configs/scenarios/``."""
    p = Path(path)
    if p.exists() or p.name != str(path):
        return p
    if (configs_dir() / SCENARIO_DIR / f"{p.name}.yaml").is_file():  # a benchmark scenario by name
        return configs_dir() / SCENARIO_DIR / f"{p.name}.yaml"
    try:
        return packaged_config(p.name)
    except FileNotFoundError:
        return p


SCENARIO_DIR = "scenarios"  # configs/scenarios/<name>.yaml: the benchmark's named scenarios


def scenario_names() -> list[str]:
    """Every shipped scenario (``configs/scenarios/*.yaml``), sorted."""
    return sorted(p.stem for p in (configs_dir() / SCENARIO_DIR).glob("*.yaml"))


def scenario_file(ref: str | Path) -> Path:
    """The file of a shipped scenario ``name`` (``test-105w-2028-spt100``) or the scenario file ``ref`` itself (a
    path: it contains a separator or ends in ``.yaml``/``.yml``); ValueError listing the shipped names,
    FileNotFoundError naming a missing file."""
    text = str(ref)
    if isinstance(ref, Path) or "/" in text or "\\" in text or text.endswith((".yaml", ".yml")):
        p = Path(text)
        if not p.is_file():
            raise FileNotFoundError(f"scenario file not found: {p}")
        return p
    p = configs_dir() / SCENARIO_DIR / f"{text}.yaml"
    if Path(text).name != text or not text or not p.is_file():
        raise ValueError(f"unknown scenario {text!r}; valid: {', '.join(scenario_names())} (or a scenario file, "
                         "path/to/scenario.yaml)")
    return p
