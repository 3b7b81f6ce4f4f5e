"""Receding-horizon convex MPC for low-thrust GEO station keeping: the benchmark's reference controller.

>>> from agents.policies.mpc import MPCPolicy
>>> policy = NavFilteredPolicy(MPCPolicy(cfg, "configs/mpc.yaml"), cfg)   # registry name ``mpc``
>>> action, state = policy.predict(obs)

Problem solved at every planning epoch t (every ``replan_hours``, in whole control intervals), a second-order cone program::

    min   Σ_k ‖Δv_k‖₂  +  ρ Σ_k (s^λ_k + s^φ_k)                        (minimum fuel, L1-penalised slack)
    s.t.  δ_{k+1} = A δ_k + B Δv_k,  δ_0 = 0                           (thrust response, CW, zero-order hold)
          ‖Δv_k‖₂ ≤ F/m · Δt                                          (thruster bound, throttle mode)
          |r₀·λ_free,k+1 + δ_S,k+1| ≤ r₀·λ_t + s^λ_k,  s^λ_k ≥ 0       (longitude error target)
          |r₀·φ_free,k+1 + δ_W,k+1| ≤ r₀·φ_t + s^φ_k,  s^φ_k ≥ 0       (latitude error target)
          k = 0 … N−1,  N = horizon_days·86400/Δt

* **Free motion** (λ_free, φ_free): the estimated state propagated without thrust over the horizon by the project's
  own propagator (the env's full force model by default, looser tolerances), sampled at the end of every control
  interval; λ, φ are the geocentric longitude and latitude errors of that free trajectory relative to the station
  point, from its deviation in the station RSW frame (the station frame comes from ITRF, so φ is measured from the
  TRUE equator of date, as the env measures it). Nothing about the drift is linearised.
* **Thrust response** δ: only the small displacement caused by the planned thrust is linear — the
  Clohessy–Wiltshire equations (Clohessy & Wiltshire 1960; Vallado 2013 §6.8) about the station point, ω the
  Earth's rotation rate, discretised exactly for a zero-order hold over Δt (the env's ``throttle`` mode holds
  |a|·F over the whole interval). For the Δv of one planning horizon (≤ 0.3 m/s) the CW response differs from the
  full model's by ~1e-4 relative (J₂ changes the in-plane rate by 2e-5), far below the navigation error.
  Δv_k [m/s] = u_k·Δt is the thrust acceleration vector of interval k in the station RSW frame; the action sent
  to the env is the same vector rotated into the satellite's own RSW frame (they differ by the deviation angle,
  ≤ 1e-3 rad) and divided by F/m.
* **Objective**: Σ‖Δv_k‖₂, the ΔV (an SOCP). With the Euclidean norm (not L1 per axis) an in-plane correction
  added to a cross-track arc costs only its second-order share, ‖(w, s)‖ ≈ w + s²/2w: the solver folds the
  east–west and eccentricity control into the north–south arcs by itself, and places those arcs where a
  cross-track push changes the inclination vector most (the nodes of the orbit relative to the equator of date;
  Soop, *Handbook of Geostationary Orbits*, 1994, §4–5, on the inclination and eccentricity vectors; the
  minimum-fuel receding-horizon formulation of e.g. Weiss, Kalabić & Di Cairano, "Station keeping and momentum
  management of low-thrust satellites using MPC", Aerospace Science and Technology 76, 2018, and Gazzino et al.,
  "Long-term electric-propulsion geostationary station-keeping via integer programming", JGCD 42(5), 2019).
* **Error target**: λ_t = φ_t = ``target_fraction`` × the env window half-widths (0.5 → ±0.05° in the ±0.1°
  default window) minus ``nav_margin_deg`` for the navigation and prediction error between two plannings. With a
  radial window in the env config a radial row |R_free + δ_R| ≤ target_fraction × radial half-width is added.
  ``lon_target_fraction`` / ``lat_target_fraction`` set one axis apart: ``mpc-lat022`` (``configs/mpc_lat022.yaml``)
  is the MPC held to the released PPO's latitude, ±0.026° − 0.004° = ±0.022°, its longitude as ``mpc``.
  Slack keeps the problem feasible whatever the state (an injection far outside the target, a thrust bound too
  weak for the drift): the violation is then minimised, never an exception.
* **Solver**: Clarabel (Goulart & Chen 2024, interior point for conic programs). The matrix A of the constraints
  and the cost are the same at every planning; only the right-hand side changes (free motion, thrust bound), so one
  solver object is built per policy and updated in place (``DefaultSolver.update(b=…)``: its symbolic
  factorisation is reused — an interior-point method has no warm start of the iterate). A failed solve (status not
  Solved / AlmostSolved, or a non-finite solution) keeps playing the rest of the previous plan, or zero thrust when
  none is left, and counts it in :attr:`MPCPolicy.solver_failures`.
  Speed: the program is scaled so that its unknowns are O(1)–O(10) (Δv and velocities in mm/s, positions in km),
  which needs fewer interior-point iterations and no iterative refinement (``solver_refine_max_iter: 0``), and the
  velocities are eliminated from the dynamics rows (exact: :class:`ConvexPlanner`, ``position_only``; 3N equality
  rows instead of 6N). A solve that does not end Solved/AlmostSolved is repeated once with the default refinement
  (:attr:`ConvexPlanner.retries`) before it counts as a failure. The thrust rotation of every step is one compiled
  call (:func:`station_to_satellite_rsw_nb`). The measurements behind these choices, and those not taken:
  docs/baselines.md ("`mpc`"); ``python benchmarks/bench_mpc.py`` compares the forms side by side.

Estimator: the policy plans from the observation it is given. The registry puts it behind the navigation filter
(:class:`agents.nav.NavFilteredPolicy`: the raw GPS velocity noise, 0.05 m/s, propagated over a day, would put
~10 km of along-track error into the prediction). The absolute EME2000 state is rebuilt from obs[0:6] and the
station state at t = k·Δt after the config epoch, as the target point method does (needs ``epoch_range_days = 0``).
Measured over 30 days (default scenario, seed 0): 9.93 m/s/yr behind the filter, 14.88 on the raw fix.

Parameters: ``configs/mpc.yaml`` (the defaults of :class:`MPCConfig`, tested equal): a 1-day horizon (the daily
structure — the nodes, the eccentricity's daily libration — lies inside one day), re-planning every 3 h, the error
target 0.5 × the window minus a 0.004° navigation margin. Minimum fuel drives the state to the target's edge and
holds it there, so a wider target is cheaper. Each setting's measured effect: docs/baselines.md ("`mpc`").

Env settings required (checked, ValueError naming the key otherwise): ``action_mode = "throttle"`` (with
``thrusters``: either mode), ``action_frame = "RSW"``, ``epoch_range_days = 0``. Everything else (thrust, mass,
station, window, force model, control interval) is taken from the env config: no retuning per scenario.

With the operations track's ``thrusters`` the decision is each thruster's Δv (a linear programme), and the other
options enter as docs/operations.md ("Baselines on the thrusters") describes: firing rules by rounding the
programme's on-times (:meth:`MPCPolicy._round_firings`), the shadow ahead as zero bounds
(:meth:`MPCPolicy.firing_window`), announced failures as zero bounds with a re-plan, and every plan after a
failure made over ``failure_horizon_days`` (2): the diagonal pair left fires at alternate nodes, and its along-track
pushes cancel only over more than a day.

Per-row policy state: step index k, steps since the last plan, an "initialized" flag, then the Δv of the next
2 × (``replan_hours`` / Δt) intervals of the current plan (station RSW, m/s; the second half is the fallback;
with thrusters one Δv per thruster), then with thrusters each thruster's health and, under firing rules, its
firing history (last end, ran-to-end flag, the last ``max_per_day`` starts and their ring index) and its owed
on-time.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, Mapping

import numba
import numpy as np
import scipy.sparse as sp

from geosk_env.dynamics.constants import SECONDS_PER_DAY
from geosk_env.config import GeoSKConfig, load_config
from geosk_env.dynamics.checks import check_number
from geosk_env.dynamics.propagator import FORCE_MODEL_PRESETS, ForceModel, Propagator
from geosk_env.dynamics.rsw import rsw_rows_nb
from geosk_env.dynamics.constants import R_EARTH_EQUATORIAL_WGS84, R_SUN
from geosk_env.dynamics.forces import lighting_ratio_conical_nb
from geosk_env.dynamics.ideal_dv import sun_unit_eme2000
from geosk_env.dynamics.station import StationPoint, rsw_basis
from geosk_env.dynamics.timescales import Epoch
from geosk_env.observe import OBS_DIM
from geosk_env.ops.firing import firing_rules_nb

from ..config import ConfigIO
from .base import Policy, absolute_state, station_states
from .relmotion import OMEGA_STATION, cw_matrices, discretize_zoh

DAY_S = SECONDS_PER_DAY  # s
# Scaling of the conic program (Clarabel also equilibrates): Δv in mm/s, positions in km, velocities in mm/s, so
# that the entries of A and of the solution are O(1)..O(10) (the error targets ~34 km, Δv ≤ 30 mm/s per interval).
# Positions in km rather than m: 12.8–14.1 interior-point iterations instead of 16.5–17.0 on the same problems, and
# an accurate enough linear solve without iterative refinement (benchmarks/bench_mpc.py).
DV_UNIT = 1.0e-3   # m/s per decision unit
DV_RESIDUE_FRACTION = 1e-5  # planned Δv below this fraction of a full-thrust interval is solver residue: coast
VEL_UNIT = 1.0e-3  # m/s per state velocity unit
POS_UNIT = 1.0e3   # m per state position unit


@dataclass(frozen=True)
class MPCConfig(ConfigIO):
    """Settings of :class:`MPCPolicy` (``configs/mpc.yaml``; unknown keys raise ValueError naming them)."""

    horizon_days: float = 1.0        # prediction/control horizon (= configs/mpc.yaml)
    failure_horizon_days: float | None = 2.0  # thrusters: the horizon of every plan after an announced failure
                                              # (None: horizon_days)
    replan_hours: float = 3.0        # time between two plannings (rounded to whole control intervals, ≥ 1)
    target_fraction: float = 0.5     # error target as a fraction of the env window half-widths (0.5: ±0.05°)
    lon_target_fraction: float | None = None  # per-axis overrides of target_fraction (None: target_fraction), e.g.
    lat_target_fraction: float | None = None  # the MPC at another controller's error bounds (configs/mpc_lat022.yaml)
    nav_margin_deg: float = 0.004    # subtracted from the longitude/latitude targets (navigation + prediction)
    slack_weight: float = 10.0       # ρ: cost of 1 m of target violation per sample, in mm/s of Δv
    planning_force_model: Any = None  # None: the env's force model; or a preset name / ForceModel mapping
    planning_rtol: float = 1.0e-10   # free-motion propagation tolerances (the fix error dominates, see tpm.py)
    planning_atol_m: float = 1.0e-2
    solver_max_iter: int = 100
    solver_tol: float = 1.0e-7       # Clarabel tol_gap_abs/rel and tol_feas
    solver_refine_max_iter: int = 0  # Clarabel iterative refinement steps per KKT solve (0: off; retry with 10)

    CONFIG_NAME = "MPC config"

    def __post_init__(self):
        s = object.__setattr__
        for name in ("horizon_days", "replan_hours", "target_fraction", "slack_weight", "planning_rtol",
                     "planning_atol_m", "solver_tol"):
            s(self, name, check_number(f"MPC {name}", getattr(self, name), positive=True))
        s(self, "nav_margin_deg", check_number("MPC nav_margin_deg", self.nav_margin_deg, nonnegative=True))
        for name in ("lon_target_fraction", "lat_target_fraction", "failure_horizon_days"):
            if getattr(self, name) is not None:
                s(self, name, check_number(f"MPC {name}", getattr(self, name), positive=True))
        for name in ("target_fraction", "lon_target_fraction", "lat_target_fraction"):
            v = getattr(self, name)
            if v is not None and v > 1.0:
                raise ValueError(f"MPC {name} must be in (0, 1] (a fraction of the window), got {v}")
        for name, lo in (("solver_max_iter", 1), ("solver_refine_max_iter", 0)):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < lo:
                raise ValueError(f"MPC {name} must be an integer >= {lo}, got {v!r}")
            s(self, name, int(v))
        fm = self.planning_force_model
        if isinstance(fm, str):
            if fm not in FORCE_MODEL_PRESETS:
                raise ValueError(f"unknown MPC planning_force_model preset {fm!r}; valid: {sorted(FORCE_MODEL_PRESETS)}")
        elif isinstance(fm, Mapping):
            s(self, "planning_force_model", ForceModel.from_dict(fm))
        elif fm is not None and not isinstance(fm, ForceModel):
            raise ValueError(f"MPC planning_force_model must be null, a preset name or a mapping, got {fm!r}")


class ConvexPlanner:
    """The conic program of the module docstring for one env config, built once, re-solved with a new right side.

    ``solve(lon_free_m, lat_free_m, rad_free_m, dv_max_mps)``: free errors (N,) at the end of each interval, in
    metres (r₀·angle; radial in m, ignored without a radial target), and the per-interval Δv bound. Returns
    ``(dv (N, 3) [m/s, station RSW], info dict)``; ``dv`` is None when the solver failed.

    ``pos_unit`` [m] (positions' unit inside the program), ``position_only`` (velocities eliminated from the
    dynamics rows) and ``refine_max_iter`` (0: no iterative refinement, a failed solve retried with 10) only change
    how the same program is solved; ``pos_unit=1, position_only=False, refine_max_iter=10`` is the original form
    (benchmarks/bench_mpc.py's ``old``).
    """

    def __init__(self, n_steps: int, dt_s: float, lon_max_m: float, lat_max_m: float, rad_max_m: float | None,
                 slack_weight: float, max_iter: int = 100, tol: float = 1e-7, refine_max_iter: int = 0,
                 pos_unit: float = POS_UNIT, position_only: bool = True, thruster_dirs: np.ndarray | None = None):
        import clarabel

        # thruster_dirs (K, 3): body-fixed thrusters (unit RSW directions). The decision per interval is then each
        # thruster's Δv w_k ≥ 0 (K), Δv_k = Gᵀ w_k, cost Σ w (the propellant), w ≤ its own bound: a linear program.
        self.dirs = None if thruster_dirs is None else np.asarray(thruster_dirs, dtype=float)
        kt = 0 if self.dirs is None else self.dirs.shape[0]
        self.k_thr = kt

        self.n, self.dt_s = n, dt = int(n_steps), float(dt_s)
        self.lon_max_m, self.lat_max_m, self.rad_max_m = float(lon_max_m), float(lat_max_m), rad_max_m
        a_c, b_c = cw_matrices(OMEGA_STATION)
        ad, bd = discretize_zoh(a_c, b_c, dt)
        # scaled: δ = (pos [m], vel [VEL_UNIT]); input Δv [DV_UNIT] = u·dt  →  B_scaled = S⁻¹ bd / dt · DV_UNIT
        self.pos_unit = pu = float(pos_unit)
        sc = np.array([pu] * 3 + [VEL_UNIT] * 3)
        self.ad = ad * sc[None, :] / sc[:, None]
        self.bv = bd / dt * DV_UNIT / sc[:, None]
        n = self.n
        nw = 3 if rad_max_m is not None else 2  # window axes: S, W (and R)
        self.position_only = bool(position_only)
        nd = 3 if self.position_only else 6  # unknowns per δ_{k+1}: positions only, or positions and velocities
        # variable layout
        nu = 3 if kt == 0 else kt      # decision entries per interval: Δv_k, or each thruster's Δv
        self.nu = nu
        self.i_v = 0                   # Δv_k (3N), or w_k (K·N)
        self.i_tau = nu * n            # τ_k ≥ ‖Δv_k‖ (N; none with thrusters)
        n_tau = n if kt == 0 else 0
        self.i_d = nu * n + n_tau      # δ_{k+1} (nd·N): positions first
        self.i_s = self.i_d + nd * n   # slacks (nw·N)
        nx = self.i_s + nw * n
        self.nx, self.nw, self.nd = nx, nw, nd
        rows, cols, vals = [], [], []
        b_parts, cones = [], []
        r = 0

        def add(rr, cc, vv):
            rows.append(rr), cols.append(cc), vals.append(vv)

        g_t = None if kt == 0 else self.dirs.T  # (3, K): Δv_k = G_t w_k

        def add_input(rr, mat_row, k_int):
            """Row ``rr`` gets −mat_row · Δv_{k_int}: on Δv's 3 columns, or through G_t on the thrusters' K."""
            if kt == 0:
                for j in range(3):
                    if mat_row[j] != 0.0:
                        add(rr, self.i_v + 3 * k_int + j, -mat_row[j])
            else:
                coef = mat_row @ g_t
                for m in range(kt):
                    if coef[m] != 0.0:
                        add(rr, self.i_v + kt * k_int + m, -coef[m])

        # 1) dynamics (zero cone)
        if self.position_only:
            # the velocities eliminated (exact): with A = [[Arr, Arv], [Avr, Avv]], B = [Br; Bv] and Arv invertible,
            # v_k = Arv⁻¹ (p_{k+1} − Arr p_k − Br Δv_k), so that
            #   p_1 = Br Δv_0,   p_{k+2} = M1 p_{k+1} + M0 p_k + Br Δv_{k+1} + U0 Δv_k
            # with T = Arv Avv Arv⁻¹, M1 = Arr + T, M0 = Arv Avr − T Arr, U0 = Arv Bv − T Br (p_0 = v_0 = 0):
            # 3N rows and unknowns instead of 6N, 18 % less time per solve (benchmarks/bench_mpc.py)
            arr, arv, avr, avv = self.ad[:3, :3], self.ad[:3, 3:], self.ad[3:, :3], self.ad[3:, 3:]
            br, bvv = self.bv[:3], self.bv[3:]
            t_m = arv @ avv @ np.linalg.inv(arv)

            def clean(m):  # rounding-level entries where the in-plane/cross-track blocks are decoupled → 0
                return np.where(np.abs(m) > 1e-12 * np.abs(m).max(), m, 0.0)

            m1, m0, u0, br = clean(arr + t_m), clean(arv @ avr - t_m @ arr), clean(arv @ bvv - t_m @ br), clean(br)
            for k in range(n):  # rows of p_{k+1}
                for i in range(3):
                    add(r + i, self.i_d + 3 * k + i, 1.0)
                    if kt == 0:
                        for j in range(3):
                            for mat, col in ((br, self.i_v + 3 * k + j),
                                             (m1, self.i_d + 3 * (k - 1) + j if k >= 1 else -1),
                                             (u0, self.i_v + 3 * (k - 1) + j if k >= 1 else -1),
                                             (m0, self.i_d + 3 * (k - 2) + j if k >= 2 else -1)):
                                if col >= 0 and mat[i, j] != 0.0:
                                    add(r + i, col, -mat[i, j])
                    else:
                        for j in range(3):
                            for mat, col in ((m1, self.i_d + 3 * (k - 1) + j if k >= 1 else -1),
                                             (m0, self.i_d + 3 * (k - 2) + j if k >= 2 else -1)):
                                if col >= 0 and mat[i, j] != 0.0:
                                    add(r + i, col, -mat[i, j])
                        add_input(r + i, br[i], k)
                        if k >= 1:
                            add_input(r + i, u0[i], k - 1)
                r += 3
        else:  # the original form δ_{k+1} − A δ_k − B Δv_k = 0: the reference the tests check the eliminated one against
            for k in range(n):
                for i in range(6):
                    add(r + i, self.i_d + 6 * k + i, 1.0)
                    if k > 0:
                        for j in range(6):
                            if self.ad[i, j] != 0.0:
                                add(r + i, self.i_d + 6 * (k - 1) + j, -self.ad[i, j])
                    add_input(r + i, self.bv[i], k)
                r += 6
        b_parts.append(np.zeros(nd * n))
        cones.append(clarabel.ZeroConeT(nd * n))
        # 2) nonnegative rows: τ_k ≤ dv_max (thrusters: 0 ≤ w ≤ its bound); ±(free + δ_axis) − s ≤ max; s ≥ 0
        self.r_tau = r
        if kt == 0:
            for k in range(n):
                add(r + k, self.i_tau + k, 1.0)
            r += n
        else:
            for j in range(kt * n):
                add(r + j, self.i_v + j, 1.0)       # w ≤ bound
                add(r + kt * n + j, self.i_v + j, -1.0)  # −w ≤ 0
            r += 2 * kt * n
        self.r_win = r
        axes = [(1, self.lon_max_m), (2, self.lat_max_m)] + ([(0, float(rad_max_m))] if rad_max_m is not None else [])
        self.axes = axes
        for a_i, (comp, _) in enumerate(axes):
            for k in range(n):
                for sign in (1.0, -1.0):
                    add(r, self.i_d + nd * k + comp, sign)
                    add(r, self.i_s + a_i * n + k, -1.0)
                    r += 1
        self.r_slack = r
        for j in range(nw * n):
            add(r + j, self.i_s + j, -1.0)
        r += nw * n
        n_nonneg = r - self.r_tau
        cones.append(clarabel.NonnegativeConeT(n_nonneg))
        # 3) second-order cones: (τ_k, Δv_k) ∈ SOC(4)   (s = b − A x = (τ_k, Δv_k))
        self.r_soc = r
        for k in range(n if kt == 0 else 0):
            add(r, self.i_tau + k, -1.0)
            for j in range(3):
                add(r + 1 + j, self.i_v + 3 * k + j, -1.0)
            r += 4
            cones.append(clarabel.SecondOrderConeT(4))
        self.m = r
        self.A = sp.csc_matrix((np.array(vals), (np.array(rows), np.array(cols))), shape=(r, nx))
        self.A.sort_indices()
        q = np.zeros(nx)
        if kt == 0:
            q[self.i_tau:self.i_tau + n] = 1.0
        else:
            q[self.i_v:self.i_v + kt * n] = 1.0  # the propellant: every thruster's Δv
        q[self.i_s:self.i_s + nw * n] = float(slack_weight) * pu
        self.q = q
        self.P = sp.csc_matrix((nx, nx))
        self.b = np.zeros(r)
        self.cones = cones
        st = clarabel.DefaultSettings()
        st.verbose = False
        st.max_iter = int(max_iter)
        st.tol_gap_abs = st.tol_gap_rel = st.tol_feas = float(tol)
        st.presolve_enable = False  # keep the row layout fixed, so that update(b=...) is allowed
        # iterative refinement of each KKT solve: 0 (off) halves the time per iteration; with positions in km the
        # plans stay within 1e-5 m/s of a 1e-10-tolerance solve. A solve that does not end Solved/AlmostSolved is
        # repeated once with Clarabel's default refinement (10 steps) before it counts as a failure.
        st.iterative_refinement_enable = int(refine_max_iter) > 0
        st.iterative_refinement_max_iter = max(1, int(refine_max_iter))
        self._settings = st
        self._clarabel = clarabel
        self.solver = self._new_solver(careful=False)
        self._careful = None  # the retry solver (default refinement), built on the first retry
        self.retries = 0
        self.last_info: dict[str, Any] = {}

    def set_rhs(self, free_m: list[np.ndarray], dv_max_mps) -> None:
        """``dv_max_mps``: the Δv of a full-thrust interval (with thrusters: (K,), one per thruster, or (N, K), one
        per interval and thruster)."""
        n = self.n
        b = self.b
        if self.k_thr == 0:
            b[self.r_tau:self.r_tau + n] = dv_max_mps / DV_UNIT
        else:  # (K,) the same every interval, or (N, K) one per interval (the eclipses' zero bounds)
            kn = self.k_thr * n
            dv = np.broadcast_to(np.asarray(dv_max_mps, dtype=float), (n, self.k_thr))
            b[self.r_tau:self.r_tau + kn] = dv.reshape(-1) / DV_UNIT
            b[self.r_tau + kn:self.r_tau + 2 * kn] = 0.0
        r = self.r_win
        for a_i, (_, lim) in enumerate(self.axes):
            f = np.asarray(free_m[a_i], dtype=float)
            blk = np.empty(2 * n)
            blk[0::2] = lim - f   # +(f + δ) − s ≤ lim
            blk[1::2] = lim + f   # −(f + δ) − s ≤ lim
            b[r:r + 2 * n] = blk / self.pos_unit
            r += 2 * n

    def _new_solver(self, careful: bool):
        st = self._settings
        if careful:  # the same tolerances, Clarabel's default iterative refinement
            st = self._clarabel.DefaultSettings()
            for k in ("verbose", "max_iter", "tol_gap_abs", "tol_gap_rel", "tol_feas", "presolve_enable"):
                setattr(st, k, getattr(self._settings, k))
        return self._clarabel.DefaultSolver(self.P, self.q, self.A, self.b, self.cones, st)

    def _solve_with(self, careful: bool):
        """(solution or None, error string or None): one Clarabel solve of the current right side b."""
        try:
            solver = self.solver if not careful else self._careful
            if solver is not None and solver.is_data_update_allowed():
                solver.update(b=self.b)
            else:  # first retry, or a Clarabel build without in-place updates: (re)build, same result
                solver = self._new_solver(careful)
                if careful:
                    self._careful = solver
                else:
                    self.solver = solver
            return solver.solve(), None
        except Exception as exc:  # noqa: BLE001 — a solver failure must never end an episode
            return None, f"exception: {exc}"

    def _solution(self, sol) -> np.ndarray | None:
        """The solution vector of a usable solve (status Solved/AlmostSolved, finite), else None."""
        if sol is None or str(sol.status) not in ("Solved", "AlmostSolved"):
            return None
        x = np.asarray(sol.x, dtype=float)
        return x if x.shape == (self.nx,) and bool(np.all(np.isfinite(x))) else None

    def solve(self, lon_free_m, lat_free_m, rad_free_m, dv_max_mps):
        free = [lon_free_m, lat_free_m] + ([rad_free_m] if self.rad_max_m is not None else [])
        self.set_rhs(free, dv_max_mps)
        sol, err = self._solve_with(careful=False)
        iters = 0 if sol is None else int(sol.iterations)
        x = self._solution(sol)
        retried = False
        if x is None and not self._settings.iterative_refinement_enable:
            self.retries += 1
            retried = True
            sol, err = self._solve_with(careful=True)
            iters += 0 if sol is None else int(sol.iterations)
            x = self._solution(sol)
        if sol is None:
            self.last_info = {"status": err, "iterations": iters, "retried": retried}
            return None, self.last_info
        n = self.n
        info = {"status": str(sol.status), "iterations": iters, "solve_time_s": float(sol.solve_time),
                "retried": retried}
        if x is None:
            self.last_info = info
            return None, info
        if self.k_thr:
            return self._thruster_solution(x, np.asarray(dv_max_mps, dtype=float), info)
        dv = x[self.i_v:self.i_v + 3 * n].reshape(n, 3) * DV_UNIT
        # the interior point may end a hair outside the cone: never command more than the bound
        nrm = np.linalg.norm(dv, axis=1)
        over = nrm > dv_max_mps
        if over.any():
            dv[over] *= (dv_max_mps / nrm[over])[:, None]
        # an interior point leaves the intervals that should coast at a residue, not at 0, and the env would count
        # each as a thrusting step (duty cycle, arcs). Below DV_RESIDUE_FRACTION of a full-thrust interval the
        # interval coasts: 3e-7 m/s for Next-ETS, below the plan's own precision (within ~1e-5 m/s of a tight
        # reference solve); one-year closed-loop plans hold nothing between 1e-9 and 1e-5 m/s.
        residue = np.minimum(nrm, dv_max_mps) < DV_RESIDUE_FRACTION * dv_max_mps
        info["dv_residue_mps"] = float(np.sum(nrm[residue]))
        dv[residue] = 0.0
        info["dv_mps"] = float(np.sum(np.linalg.norm(dv, axis=1)))
        info["slack_m"] = float(np.sum(x[self.i_s:self.i_s + self.nw * n])) * self.pos_unit
        self.last_info = info
        return dv, info


    def _thruster_solution(self, x: np.ndarray, dv_max: np.ndarray, info: dict[str, Any]):
        """Each thruster's Δv (N, K) [m/s] of a thrusters plan, within [0, its bound], the solver's residue coasting."""
        w = np.clip(x[self.i_v:self.i_v + self.k_thr * self.n].reshape(self.n, self.k_thr) * DV_UNIT, 0.0, dv_max)
        residue = w < DV_RESIDUE_FRACTION * dv_max
        info["dv_residue_mps"] = float(np.sum(w[residue]))
        w[residue] = 0.0
        info["dv_mps"] = float(np.sum(w))
        info["slack_m"] = float(np.sum(x[self.i_s:self.i_s + self.nw * self.n])) * self.pos_unit
        self.last_info = info
        return w, info


# state columns
C_K, C_SINCE, C_INIT, C_PLAN = 0, 1, 2, 3
ECLIPSE_GRID_S = 30.0  # the grid the MPC finds the shadow ahead on [s] (1/60 of a 30-min interval)


@numba.njit(cache=True)
def lit_fraction_nb(r_sat, r_sun, r_occ, r_sun_radius, out):
    """The lit fraction of the solar disk (M,) seen from ``r_sat`` (M, 3) with the Sun at ``r_sun`` (M, 3), EME2000
    [m] (the force model's conical shadow)."""
    for i in range(r_sat.shape[0]):
        out[i] = lighting_ratio_conical_nb(r_sat[i], r_sun[i], r_occ, r_sun_radius)


@numba.njit(cache=True)
def station_to_satellite_rsw_nb(x_station, rel, dv, out):
    """``out`` (3,) = ``dv`` (3,) given in the station RSW frame of ``x_station`` (6,), in the satellite's own RSW
    frame at the estimate station + ``rel`` (6,) [m, m/s, station RSW axes]: the arithmetic of
    :func:`agents.policies.base.absolute_state` and ``rsw_basis`` in one compiled call (it runs at every thrusting
    step; the numpy version cost ~10 % of the policy's time in small-array calls)."""
    bs = np.empty((3, 3))
    rsw_rows_nb(x_station[:3], x_station[3:], bs)
    r = np.empty(3)
    v = np.empty(3)
    w = np.empty(3)
    for i in range(3):  # EME2000 = basisᵀ · RSW
        r[i] = x_station[i] + (bs[0, i] * rel[0] + bs[1, i] * rel[1] + bs[2, i] * rel[2])
        v[i] = x_station[3 + i] + (bs[0, i] * rel[3] + bs[1, i] * rel[4] + bs[2, i] * rel[5])
        w[i] = bs[0, i] * dv[0] + bs[1, i] * dv[1] + bs[2, i] * dv[2]
    bsat = np.empty((3, 3))
    rsw_rows_nb(r, v, bsat)
    for i in range(3):
        out[i] = bsat[i, 0] * w[0] + bsat[i, 1] * w[1] + bsat[i, 2] * w[2]


class MPCPolicy(Policy):
    """Receding-horizon minimum-fuel MPC (module docstring) in throttle mode (either mode on thrusters), RSW thrust.

    ``MPCPolicy(env_config, mpc_config)``: the env config (``GeoSKConfig``, YAML path or mapping; ``action_mode
    = "throttle"``, ``action_frame = "RSW"``, ``epoch_range_days = 0``) and an :class:`MPCConfig`, mapping or YAML
    path (``configs/mpc.yaml``). Diagnostics: :attr:`plans` (one record per planning), :attr:`solver_failures`.
    """

    reads_ops_extras = True  # the thrusters' health flags

    def __init__(self, env_config: GeoSKConfig | str | Path | dict | None = None,
                 mpc_config: MPCConfig | str | Path | Mapping | None = None, max_episode_steps: int | None = None):
        super().__init__(env_config)
        c = self.env_config
        # body-fixed thrusters (the operations track): the plan is each thruster's Δv, the command its fraction of a
        # full-thrust interval, which is the throttle or the on-time fraction (the same impulse)
        self.units = () if c.thrusters is None else c.thrusters.resolve(c.spacecraft_model.thrust_n)
        if c.action_mode != "throttle" and not self.units:
            raise ValueError(f"MPCPolicy needs the env's action_mode='throttle', got {c.action_mode!r}")
        if c.action_frame != "RSW":
            raise ValueError(f"MPCPolicy needs the env's action_frame='RSW', got {c.action_frame!r}")
        if c.epoch_range_days != 0.0:
            raise ValueError("MPCPolicy reconstructs the time as k·Δt from the config epoch: it needs "
                             f"epoch_range_days = 0, got {c.epoch_range_days}")
        self.cfg: MPCConfig = load_config(MPCConfig, mpc_config)
        cfg = self.cfg
        self.n_horizon = max(1, int(round(cfg.horizon_days * DAY_S / self.dt_s)))
        self.replan_steps = min(max(1, int(round(cfg.replan_hours * 3600.0 / self.dt_s))), self.n_horizon)
        # the state keeps two re-planning intervals of the plan: the second is the fallback of a failed solve
        self.n_keep = min(self.n_horizon, 2 * self.replan_steps)
        self.nu = 3 if not self.units else len(self.units)  # plan entries per interval
        self.STATE_DIM = C_PLAN + self.nu * self.n_keep
        # the operations options: announced health flags (their column in the observation) and on/off firing rules
        from geosk_env.engine import obs_extra_names

        extra = obs_extra_names(c)
        heads = [i for i, e in enumerate(extra) if e.startswith("thruster_ok_")]
        self.health_col = OBS_DIM + heads[0] if heads else None
        self.rules = c.firing if (self.units and c.firing is not None and c.firing.active) else None
        self.ring_len = 0 if self.rules is None else max(1, self.rules.max_per_day)
        if self.units:  # each thruster's health, then (with rules) its firing history and owed on-time
            k = self.nu
            self._c_fire = self.STATE_DIM + k
            self._c_acc = self._c_fire + 3 * k + k * self.ring_len
            self.STATE_DIM += k + (0 if self.rules is None else 4 * k + k * self.ring_len)
        w = c.window
        r0 = self.station_radius_m
        f_lon = cfg.target_fraction if cfg.lon_target_fraction is None else cfg.lon_target_fraction
        f_lat = cfg.target_fraction if cfg.lat_target_fraction is None else cfg.lat_target_fraction
        lon_t = f_lon * w.lon_halfwidth_deg - cfg.nav_margin_deg
        lat_t = f_lat * w.lat_halfwidth_deg - cfg.nav_margin_deg
        if lon_t <= 0.0 or lat_t <= 0.0:
            raise ValueError(f"MPC nav_margin_deg ({cfg.nav_margin_deg}) leaves no error target: target fractions × "
                             f"window half-widths = {f_lon * w.lon_halfwidth_deg}°, {f_lat * w.lat_halfwidth_deg}°")
        self.lon_target_deg, self.lat_target_deg = lon_t, lat_t
        rad_max = None if w.radial_halfwidth_m is None else cfg.target_fraction * w.radial_halfwidth_m
        fm = cfg.planning_force_model
        fm = c.force_model_resolved if fm is None else (FORCE_MODEL_PRESETS[fm] if isinstance(fm, str) else fm)
        n_steps = c.steps_per_episode if max_episode_steps is None else int(max_episode_steps)
        # with thrusters, every plan after an announced failure looks further ahead (failure_horizon_days): the
        # diagonal pair a failure leaves corrects the inclination at alternate nodes, its along-track pushes
        # cancelling over more than a day, which a one-day plan does not see
        fh = cfg.horizon_days if cfg.failure_horizon_days is None else cfg.failure_horizon_days
        n_fail = max(1, int(round(fh * DAY_S / self.dt_s)))
        self.n_horizon_failed = n_fail if (self.units and n_fail > self.n_horizon) else None
        longest = max(self.n_horizon, self.n_horizon_failed or 0)
        self.span_end_s = (n_steps + 2 + longest) * self.dt_s + 3600.0
        integ = replace(c.integrator, rtol=min(cfg.planning_rtol, 1e-6), atol_position_m=cfg.planning_atol_m,
                        atol_velocity_mps=cfg.planning_atol_m * 1e-4)
        self.prop = Propagator(c.epoch, (0.0, self.span_end_s), fm, c.spacecraft_model, integ)
        self.station = StationPoint(c.station_lon_deg, c.station_lat_deg, c.station_radius_m)
        self._r_itrf = np.ascontiguousarray(self.station.r_itrf_m)
        self._planner_args = (self.dt_s, r0 * math.radians(lon_t), r0 * math.radians(lat_t), rad_max,
                              cfg.slack_weight, cfg.solver_max_iter, cfg.solver_tol, cfg.solver_refine_max_iter)
        self._thruster_dirs = np.array([u.unit for u in self.units]) if self.units else None
        self.planner = ConvexPlanner(self.n_horizon, *self._planner_args, thruster_dirs=self._thruster_dirs)
        self._planner_failed: ConvexPlanner | None = None  # built at the first plan after a failure
        self.unit_thrust_n = np.array([u.thrust_n for u in self.units])
        # eclipse_no_fire: the shadow ahead, from the station's path (within ~40 km of the satellite: < 15 s of
        # contact time) and the Sun (ERFA), on a grid of ECLIPSE_GRID_S
        self.no_fire = c.eclipse_no_fire if self.units else None
        self._epoch = Epoch.from_utc_iso(str(c.epoch))
        self.plans: list[dict[str, Any]] = []
        self.solver_failures = 0

    # -- geometry ---------------------------------------------------------------------------------------------
    def station_state(self, t_s) -> np.ndarray:
        """Station EME2000 states (M, 6) at TT seconds t_s (M,) after the epoch (the env's fast path)."""
        return station_states(self.prop.frame_table, self._r_itrf, t_s)

    def state_eme2000(self, obs_row: np.ndarray, t_s: float) -> tuple[np.ndarray, np.ndarray]:
        """(EME2000 state (6,) rebuilt from obs[0:6], station RSW basis (3, 3) at t)."""
        return absolute_state(self.station_state(t_s)[0], self.relative_state(obs_row.reshape(1, -1))[0])

    def free_errors(self, x: np.ndarray, t_s: float, mass_kg: float, n: int | None = None) -> np.ndarray:
        """Free-motion deviation (N, 3) [m, station RSW at each t_k] at the ends of the next N intervals (N: the
        horizon's), and the corresponding longitude/latitude errors as r₀·angle [m] in columns S, W (radial R
        kept in metres)."""
        n = self.n_horizon if n is None else int(n)
        t_out = t_s + self.dt_s * np.arange(1, n + 1)
        y0 = np.concatenate([x, [mass_kg]]).reshape(1, 7)
        out, _ = self.prop.propagate_batch(y0, np.array([t_s]), np.array([t_out[-1]]), t_out=t_out.reshape(1, -1))
        st = self.station_state(t_out)
        basis = rsw_basis(st[:, :3], st[:, 3:])
        d = np.einsum("nij,nj->ni", basis, out[0, :, :3] - st[:, :3])
        r0 = self.station_radius_m
        xr = r0 + d[:, 0]
        lon = np.arctan2(d[:, 1], xr)
        lat = np.arctan2(d[:, 2], np.hypot(xr, d[:, 1]))
        return np.stack([d[:, 0], r0 * lon, r0 * lat], axis=1)

    def firing_window(self, t_start_s: np.ndarray) -> np.ndarray:
        """The fraction (M,) of each control interval from ``t_start_s`` (M,) in which a thruster can deliver:
        pulse mode fires from the interval's start, so the lit time before the first moment without power; throttle
        fires all through it, so the lit fraction."""
        t_start_s = np.asarray(t_start_s, dtype=float)
        m, g = t_start_s.size, int(round(self.dt_s / ECLIPSE_GRID_S))
        t = (t_start_s[:, None] + np.linspace(0.0, self.dt_s, g + 1)[None, :]).reshape(-1)
        r_sat = self.station_state(t)[:, :3]
        # the Sun at the intervals' ends, linear between (it moves 0.02° in 30 min; ERFA costs 80 µs a point)
        t_ends = np.concatenate([t_start_s, t_start_s[-1:] + self.dt_s])
        u, d = sun_unit_eme2000(self._epoch, t_ends)
        r_ends = u * d[:, None]
        w = np.linspace(0.0, 1.0, g + 1)[None, :, None]
        r_sun = ((1.0 - w) * r_ends[:-1, None, :] + w * r_ends[1:, None, :]).reshape(-1, 3)
        lit = np.empty(t.size)
        lit_fraction_nb(np.ascontiguousarray(r_sat), np.ascontiguousarray(r_sun), R_EARTH_EQUATORIAL_WGS84, R_SUN,
                        lit)
        ok = (lit > self.no_fire.min_power_fraction).reshape(m, g + 1)
        if self.env_config.action_mode == "throttle":
            return (ok[:, :-1] & ok[:, 1:]).mean(axis=1)
        dark = ~ok
        first = np.where(dark.any(axis=1), dark.argmax(axis=1), g + 1)  # the first grid point without power
        return np.clip((first - 1) / g, 0.0, 1.0)  # up to the last lit point before it

    # -- planning ---------------------------------------------------------------------------------------------
    def plan(self, obs_row: np.ndarray, t_s: float, mass_kg: float,
             working: np.ndarray | None = None) -> dict[str, Any]:
        """One planning at t: the Δv (N, 3) [m/s, station RSW] of the horizon (with thrusters: each thruster's
        Δv (N, K), zero for those not ``working``, over ``failure_horizon_days`` once one is not), or None (solver
        failure)."""
        failed = working is not None and self.n_horizon_failed is not None and not np.all(working)
        rec: dict[str, Any] = {"t_s": t_s}
        planner, n = self.planner, self.n_horizon
        if failed:
            if self._planner_failed is None:
                self._planner_failed = ConvexPlanner(self.n_horizon_failed, *self._planner_args,
                                                     thruster_dirs=self._thruster_dirs)
            planner, n = self._planner_failed, self.n_horizon_failed
            rec["horizon_steps"] = n
        if t_s + n * self.dt_s > self.span_end_s:
            rec["status"] = "beyond_span"
            rec["dv"] = None
            return rec
        x, _ = self.state_eme2000(obs_row, t_s)
        free = self.free_errors(x, t_s, mass_kg, n)
        dv_max = (self.unit_thrust_n if self.units else self.thrust_n) / mass_kg * self.dt_s
        if working is not None:
            dv_max = dv_max * working
        if self.units and self.no_fire is not None:  # the eclipses ahead: each interval's firing time
            dv_max = np.outer(self.firing_window(t_s + self.dt_s * np.arange(n)), dv_max)
        dv, info = planner.solve(free[:, 1], free[:, 2], free[:, 0], dv_max)
        rec.update(info)
        rec["dv"] = dv
        return rec

    # -- policy interface -------------------------------------------------------------------------------------
    def initial_state(self, n: int) -> np.ndarray:
        return np.zeros((n, self.STATE_DIM))

    def _act(self, obs: np.ndarray, state: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        if self.units:
            return self._act_thrusters(obs, state)
        obs = obs[:, :OBS_DIM]
        n = obs.shape[0]
        actions = np.zeros((n, 3))
        mass = self.mass_kg(obs)
        ns, nk = self.replan_steps, self.n_keep
        for b in range(n):
            st = state[b]
            if st[C_INIT] == 0.0:
                st[:] = 0.0
                st[C_INIT] = 1.0
                st[C_SINCE] = ns  # plan at the first step
            t = st[C_K] * self.dt_s
            if st[C_SINCE] >= ns:
                rec = self.plan(obs[b], t, float(mass[b]))
                rec["row"] = b
                dv = rec.pop("dv")
                if dv is None:
                    self.solver_failures += 1
                    # keep the rest of the previous plan (already shifted in the state); beyond it, zero
                    rest = st[C_PLAN:].reshape(nk, 3)
                    used = int(min(st[C_SINCE], nk))
                    keep = np.zeros((nk, 3))
                    keep[:nk - used] = rest[used:]
                    st[C_PLAN:] = keep.reshape(-1)
                else:
                    rec["dv_first"] = dv[:ns].copy()
                    st[C_PLAN:] = dv[:nk].reshape(-1)
                st[C_SINCE] = 0.0
                self.plans.append(rec)
            j = int(st[C_SINCE])
            dv_k = np.zeros(3) if j >= nk else st[C_PLAN + 3 * j:C_PLAN + 3 * j + 3]
            if np.any(dv_k != 0.0):
                # station RSW → the satellite's own RSW (the env's thrust frame), at the current estimate
                u_sat = np.empty(3)
                station_to_satellite_rsw_nb(self.station_state(t)[0], self.relative_state(obs[b:b + 1])[0],
                                            np.ascontiguousarray(dv_k), u_sat)
                actions[b] = u_sat / self.dt_s * float(mass[b]) / self.thrust_n
            st[C_SINCE] += 1.0
            st[C_K] += 1.0
        nrm = np.linalg.norm(actions, axis=1)
        big = nrm > 1.0
        if big.any():
            actions[big] /= nrm[big, None]
        return actions, state

    def _act_thrusters(self, obs: np.ndarray, state: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`_act` with body-fixed thrusters: the plan's Δv of each thruster over its full-thrust interval.

        With announced failures a thruster flagged failed gets a zero bound, and a change of the flags re-plans at
        once. With firing rules (pulse mode) the plan's on-times are rounded to firings the rules accept
        (:meth:`_round_firings`)."""
        n, k = obs.shape[0], self.nu
        actions = np.zeros((n, k))
        obs19 = obs[:, :OBS_DIM]
        mass = self.mass_kg(obs19)
        ns, nk = self.replan_steps, self.n_keep
        c_ops = C_PLAN + k * nk  # the operations columns of the state (module docstring)
        for b in range(n):
            st = state[b]
            if st[C_INIT] == 0.0:
                st[:] = 0.0
                st[C_INIT] = 1.0
                st[C_SINCE] = ns
                st[c_ops:c_ops + k] = 1.0  # every thruster works
                self._fresh_firing(st)
            working = st[c_ops:c_ops + k]
            if self.health_col is not None:
                flags = (obs[b, self.health_col:self.health_col + k] > 0.5).astype(float)
                if np.any(flags != working):
                    working[:] = flags
                    st[C_SINCE] = ns  # re-plan with the thrusters left
            t = st[C_K] * self.dt_s
            if st[C_SINCE] >= ns:
                rec = self.plan(obs19[b], t, float(mass[b]), working > 0.5)
                rec["row"] = b
                w = rec.pop("dv")
                if w is None:
                    self.solver_failures += 1
                    rest = st[C_PLAN:c_ops].reshape(nk, k)
                    used = int(min(st[C_SINCE], nk))
                    keep = np.zeros((nk, k))
                    keep[:nk - used] = rest[used:]
                    st[C_PLAN:c_ops] = keep.reshape(-1)
                else:
                    rec["dv_first"] = w[:ns].copy()
                    st[C_PLAN:c_ops] = w[:nk].reshape(-1)
                st[C_SINCE] = 0.0
                if self.rules is not None:
                    st[self._c_acc:self._c_acc + k] = 0.0  # the new plan starts from the state the firings left
                self.plans.append(rec)
            j = int(st[C_SINCE])
            if j < nk:
                full = self.unit_thrust_n / float(mass[b]) * self.dt_s  # Δv of a full-thrust interval
                if self.no_fire is not None and self.env_config.action_mode == "throttle":
                    full = full * max(float(self.firing_window(np.array([t]))[0]), 1e-9)  # thrust only where lit
                actions[b] = np.clip(st[C_PLAN + k * j:C_PLAN + k * j + k] / full, 0.0, 1.0) * working
            if self.rules is not None:
                actions[b] = self._round_firings(st, actions[b], t)
            st[C_SINCE] += 1.0
            st[C_K] += 1.0
        return actions, state

    # -- on/off firing rules ------------------------------------------------------------------------------------
    def _fresh_firing(self, st: np.ndarray) -> None:
        if self.rules is None:
            return
        k, r = self.nu, self.ring_len
        c = self._c_fire
        st[c:c + k] = -1e30                      # the end of each thruster's last firing [s]
        st[c + k:c + 2 * k] = 0.0                # it ran to its step's end
        st[c + 2 * k:c + 2 * k + k * r] = -1e30  # the starts of its last max_per_day firings [s]
        st[c + 2 * k + k * r:c + 3 * k + k * r] = 0.0  # the ring index
        st[self._c_acc:self._c_acc + k] = 0.0

    def _round_firings(self, st: np.ndarray, frac: np.ndarray, t_s: float) -> np.ndarray:
        """On-time fractions (K,) the firing rules accept, from the plan's fractions ``frac`` (K,) at step time t.

        The relaxation's rounding: each thruster accumulates its planned on-time; a new firing starts when the
        accumulated time reaches half the minimum on-time (rounded up to the minimum) and the rules allow it, a
        firing that ran to its step's end continues with whatever is owed, and the accumulator carries what was
        not flown (or was flown in excess) until the next re-plan, which starts from the resulting state. The
        rules are those of the env (:func:`geosk_env.ops.firing.firing_rules_nb`, run on a mirror of its
        history), so every command is flown."""
        k, r, dt = self.nu, self.ring_len, self.dt_s
        f = self.env_config.firing
        c, ca = self._c_fire, self._c_acc
        acc = st[ca:ca + k]
        acc += frac
        last_end = st[c:c + k].reshape(1, k).copy()
        to_end = st[c + k:c + 2 * k].reshape(1, k).copy()
        starts = st[c + 2 * k:c + 2 * k + k * r].reshape(1, k, r).copy()
        ring = st[c + 2 * k + k * r:c + 3 * k + k * r].reshape(1, k).astype(np.int64)
        tau = np.zeros((1, k))
        for i in range(k):
            continuing = to_end[0, i] != 0.0 and abs(last_end[0, i] - t_s) <= 1e-6
            owed = acc[i] * dt
            if owed >= dt * (1.0 - 1e-4):  # a whole interval less the solver's residue: the whole step, so
                owed = dt                   # that the next step continues the firing
            if continuing:
                tau[0, i] = min(max(owed, 0.0), dt)
            elif owed >= 0.5 * f.min_on_s and owed > 0.0:
                tau[0, i] = min(max(owed, f.min_on_s), dt)
        t0 = np.array([t_s])
        probe = (last_end.copy(), to_end.copy(), starts.copy(), ring.copy())
        _, code = firing_rules_nb(tau, t0, dt, f.min_on_s, f.min_off_s, f.max_per_day, *probe)
        tau[code != 0] = 0.0  # the rules would refuse it now: keep it owed
        firing_rules_nb(tau, t0, dt, f.min_on_s, f.min_off_s, f.max_per_day, last_end, to_end, starts, ring)
        st[c:c + k] = last_end[0]
        st[c + k:c + 2 * k] = to_end[0]
        st[c + 2 * k:c + 2 * k + k * r] = starts.reshape(-1)
        st[c + 2 * k + k * r:c + 3 * k + k * r] = ring[0]
        acc -= tau[0] / dt
        return tau[0] / dt
