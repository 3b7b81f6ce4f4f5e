"""What counts as a benchmark result, and the label every report carries when a run is not one.

A **benchmark result** is a run of one of the benchmark's own suites (``configs/suites.yaml``, its scenario files
unchanged) at every scenario's own length with the protocol's noise seeds (:data:`PROTOCOL_SEEDS`) at least.
Anything else — shorter scenarios, other seeds, a user's suite or scenario file, named scenarios, a single-scenario
evaluation — is labelled in every report and leaderboard as "not a benchmark result: <why>" (:func:`suite_label`,
:func:`scenario_label`), e.g. "not a benchmark result: 2 days, seed 0".
"""
from __future__ import annotations

from typing import Any, Mapping, Sequence

PROTOCOL_SEEDS = (0, 1, 2)
SHIPPED_SUITES_FILE = "suites.yaml"
NOT_BENCHMARK = "not a benchmark result"


def _days(x: float) -> str:
    return f"{x:g} day" + ("" if x == 1 else "s")


def _seeds(seeds: Sequence[int]) -> str:
    if not seeds:
        return "no seeds"
    return "seeds " + ",".join(map(str, seeds)) if len(seeds) != 1 else f"seed {seeds[0]}"


def suite_label(rec: Mapping[str, Any]) -> tuple[bool, str]:
    """(is a benchmark result, the label) of a suite run's record (``suite.json``; module docstring)."""
    why = []
    source = rec.get("source")
    if source is None:  # a record written before sources were recorded: by its name
        source = (SHIPPED_SUITES_FILE if rec.get("suite") in ("train", "validation", "test") else
                  "" if rec.get("suite") == "scenarios" else "a suite file")
    if rec.get("suite") == "scenarios" or not source:
        why.append("named scenarios, not a suite")
    elif source != SHIPPED_SUITES_FILE:
        why.append(f"a user suite ({source})")
    elif not rec.get("shipped", True):
        why.append("scenario files that are not the benchmark's")
    if rec.get("days") is not None:
        own = {float(s.get("own_days", s.get("days", 0.0))) for s in rec.get("scenarios", [])}
        if own != {float(rec["days"])}:
            why.append(_days(float(rec["days"])))
    if not set(PROTOCOL_SEEDS) <= {int(s) for s in rec.get("seeds", [])}:
        why.append(_seeds(list(rec.get("seeds", []))))
    return (not why, "" if not why else f"{NOT_BENCHMARK}: " + ", ".join(why))


def scenario_label(days: float, seeds: Sequence[int], full_days: float = 365.0) -> str:
    """The label of a single-scenario evaluation (``evaluate.py`` without ``--suite``): never a benchmark result."""
    why = ["one scenario, not a suite (the benchmark: evaluate.py --suite test)"]
    if float(days) != float(full_days):
        why.append(_days(float(days)))
    if not set(PROTOCOL_SEEDS) <= {int(s) for s in seeds}:
        why.append(_seeds(list(seeds)))
    return f"{NOT_BENCHMARK}: " + ", ".join(why)
