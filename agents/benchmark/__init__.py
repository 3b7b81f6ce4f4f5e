"""The benchmark: any policy on the scenario suites, scored against the ideal ΔV and the episode bound.

>>> from agents.benchmark import evaluate
>>> result = evaluate("mypkg.policies:MyPolicy", suite="test", out="reports/mine")

Layers, each importing only from those below it (``tests/test_imports.py`` fails on a circle):

=============  ====================================================================================================
entry points   ``cli`` (``evaluate.py``: parses arguments, calls the API), ``api`` (:func:`evaluate`, ``run_suite``,
               ``merge``: runs and writes the folders)
rendering      ``pages`` (a scenario's report, a suite's page), ``figures``, ``tables``, ``style`` (one look per
               policy name): pure functions from the results files to files
results        ``results`` (frozen dataclasses, to/from JSON), ``leaderboard`` (entries and the ranking rule),
               ``protocol`` (what is a benchmark result, and the label of what is not), ``stats`` (IQM,
               stratified-bootstrap intervals, probability of improvement over runs), ``recipes`` (a learned
               result over training seeds)
running        ``suites`` (scenario and suite files), ``runner`` (the pool), ``ray_backend``, ``jobs`` (one episode's
               row), ``registry`` (built-in names), ``policyref`` (user policies), ``episodes``, ``metrics``,
               ``staging`` (all-or-nothing folders)
=============  ====================================================================================================
"""
from .api import evaluate, merge
from .policyref import PolicyRef, policy_ref
from .results import BenchmarkResult

__all__ = ["BenchmarkResult", "PolicyRef", "evaluate", "merge", "policy_ref"]
