"""One look per policy in every figure of every report: a fixed palette keyed by the policy's name.

Every built-in policy has its own (colour, marker, line style) in :data:`BUILTIN_STYLES`, the same in every report;
no two built-in policies share a colour and a marker. Any other policy (a user's, a run folder) gets one of
:data:`USER_STYLES`, picked by a hash of its name (so it too keeps its look from report to report) and moved to the
next free one only if two names of one report collide. The ``oracle`` reference is drawn light (grey, faint) and last.
"""
from __future__ import annotations

import hashlib
from typing import Any, Sequence

# Colours told apart on white (Tol's "muted" and "bright" sets, and a few dark ones); markers; line styles.
_C = {"blue": "#1f77b4", "red": "#d62728", "green": "#2ca02c", "orange": "#ff7f0e", "purple": "#9467bd",
      "brown": "#8c564b", "pink": "#e377c2", "cyan": "#17becf", "olive": "#bcbd22", "navy": "#000075",
      "maroon": "#800000", "teal": "#469990", "magenta": "#f032e6", "gold": "#e6ab02", "black": "#000000",
      "indigo": "#332288", "rose": "#cc6677", "sand": "#997700", "wine": "#882255"}
ORACLE_GREY = "#9a9a9a"

BUILTIN_STYLES: dict[str, dict[str, Any]] = {
    # the yardsticks and the learned agents: strong, distinct colours
    "mpc": {"color": _C["black"], "marker": "D", "ls": "-"},
    "mpc-lat022": {"color": _C["indigo"], "marker": "d", "ls": "--"},
    "ppo": {"color": _C["blue"], "marker": "o", "ls": "-"},
    "sac": {"color": _C["red"], "marker": "s", "ls": "-"},
    # the target point method (Ikenaga et al. 2017's cases), plain and behind the filter
    "tpm-case1": {"color": _C["green"], "marker": "^", "ls": "-"},
    "tpm-case2": {"color": _C["orange"], "marker": "v", "ls": "-"},
    "tpm-case3": {"color": _C["purple"], "marker": "<", "ls": "-"},
    "tpm-case1b": {"color": _C["olive"], "marker": "^", "ls": "--"},
    "tpm-case2b": {"color": _C["brown"], "marker": "v", "ls": "--"},
    "tpm-case3b": {"color": _C["pink"], "marker": "<", "ls": "--"},
    "tpm-case1+nav": {"color": _C["teal"], "marker": "P", "ls": "-."},
    "tpm-case2+nav": {"color": _C["gold"], "marker": "X", "ls": "-."},
    "tpm-case2b+nav": {"color": _C["magenta"], "marker": "X", "ls": ":"},
    "tpm-case3+nav": {"color": _C["sand"], "marker": ">", "ls": "-."},
    "tpm-case1b+nav": {"color": _C["olive"], "marker": "P", "ls": ":"},
    "tpm-case3b+nav": {"color": _C["pink"], "marker": ">", "ls": ":"},
    # the LQRs
    "lqr": {"color": _C["cyan"], "marker": "h", "ls": "-"},
    "lqr-raw": {"color": _C["navy"], "marker": "p", "ls": "--"},
    "lqr+nav": {"color": _C["maroon"], "marker": "*", "ls": "-."},
    "lqr-ss": {"color": _C["rose"], "marker": "H", "ls": "-"},
    "lqr-raw+nav": {"color": _C["navy"], "marker": "*", "ls": ":"},
    "lqr-ss+nav": {"color": _C["rose"], "marker": "8", "ls": ":"},
    # references
    "none": {"color": _C["wine"], "marker": "x", "ls": ":"},
    "none+nav": {"color": _C["wine"], "marker": "1", "ls": ":"},
    "oracle": {"color": ORACLE_GREY, "marker": "o", "ls": ":", "alpha": 0.55, "light": True},
}

_USER_COLOURS = ("#0072b2", "#e69f00", "#009e73", "#cc79a7", "#56b4e9", "#d55e00", "#6a3d9a", "#b15928",
                 "#1b9e77", "#7570b3", "#e7298a", "#66a61e")
_USER_MARKERS = ("o", "s", "^", "D", "v", "P", "X", "*")
_USER_LS = ("-", "--", "-.", ":")
USER_STYLES: tuple[dict[str, Any], ...] = tuple(
    {"color": c, "marker": _USER_MARKERS[(i + j) % len(_USER_MARKERS)], "ls": _USER_LS[(i + j) % len(_USER_LS)]}
    for j in range(2) for i, c in enumerate(_USER_COLOURS))


def _user_index(name: str) -> int:
    return int(hashlib.sha256(name.encode()).hexdigest(), 16) % len(USER_STYLES)


def policy_style(name: str) -> dict[str, Any]:
    """The look of one policy on its own (a user policy by its name's hash)."""
    return dict(BUILTIN_STYLES.get(name) or USER_STYLES[_user_index(name)])


def policy_styles(policies: Sequence[str]) -> dict[str, dict[str, Any]]:
    """The look of every policy of a report: built-in ones fixed, the others by name, collisions moved on."""
    out: dict[str, dict[str, Any]] = {}
    taken: set[int] = set()
    for p in dict.fromkeys(policies):
        if p in BUILTIN_STYLES:
            out[p] = dict(BUILTIN_STYLES[p])
    for p in sorted(x for x in dict.fromkeys(policies) if x not in BUILTIN_STYLES):
        i = _user_index(p)
        for k in range(len(USER_STYLES)):
            if (i + k) % len(USER_STYLES) not in taken:
                i = (i + k) % len(USER_STYLES)
                break
        taken.add(i)
        out[p] = dict(USER_STYLES[i])
    return {p: out[p] for p in dict.fromkeys(policies)}
