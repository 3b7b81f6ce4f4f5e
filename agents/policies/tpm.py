"""Target point method (TPM) station keeping for GeoSK-v0 (Ikenaga et al. 2017 §3–4; Howell & Pernicka 1993).

Required env settings (checked at construction, ValueError otherwise):

* ``action_mode="pulse"`` — an action a gives full thrust F along a/|a| for |a|·Δt from the start of the step,
  which is how a thrust arc of eq. (6) is played out;
* ``action_frame="EME2000"`` — the planned ΔV is an EME2000 vector (eq. 5), held inertial over the arc (default
  reading); ``action_frame="RSW"`` is accepted as the alternative reading: the direction is converted once, at the
  planning epoch, into the satellite's RSW frame of the fix and then held in that rotating frame;
* ``epoch_range_days = 0`` — the policy reconstructs the time of each observation as t = k·Δt (TT seconds after
  the config ``epoch``), k = the number of ``predict`` calls since ``reset``/``episode_start``. With a random start
  epoch the time is unknown to it (the observation holds only the elapsed fraction obs[OBS_TIME_FRAC]).

Navigation: the policy plans from the noisy GPS fix only. The fix's EME2000 state is rebuilt from
obs[OBS_FIX_DR]·pos_scale and obs[OBS_FIX_DV] (fix − station state in the station RSW frame) and the station
EME2000 state at t (the same ITRF→EME2000 interpolation table the env uses, via the policy's own
:class:`Propagator`). obs is float32: the rebuilt position is good to ~1e-4 m at km deviations, far below the
15 m GPS noise.

Nominal trajectory: the station point's EME2000 trajectory, as the seed ("the reference orbit is computed by
converting the target point defined in ECEF to J2000"). It is NOT a natural orbit (the station radius
42 165.75 km is not the synchronous radius, and the perturbations move a free satellite off it), so eq. (3)'s
A p(t0) + B e(t0) — the linear image of an initial deviation about a natural nominal — is replaced by the
nonlinear free drift of the estimate (our interpretation)::

    m_{t_i} = d_i + B_{t_i t} ΔV,    d_i = r_free(t_i) − r_station(t_i),

with r_free the fix propagated from t to t_i without thrust by the policy's :class:`Propagator` (the env's full
force model by default, or ``planning_force_model``) and B_{t_i t} = ∂r(t_i)/∂v(t) from
:func:`geosk_env.dynamics.stm.stm_finite_difference` about the free trajectory of the fix (t0 = t): central
differences on the velocity (6 perturbed trajectories in one batch call) of the J2 model (``stm_force_model``;
its B differs from the full model's by < 4e-5 relative over 0.35 d, and the J2 finite-difference STM agrees with
the J2 variational equations to 1e-10 — tests/test_stm.py). Minimising eq. (4) gives, in EME2000,

    ΔV = −(Q + B₁ᵀ R B₁ + B₂ᵀ S B₂)⁻¹ (B₁ᵀ R d₁ + B₂ᵀ S d₂),

which equals eq. (5) (:func:`agents.policies.target_point.tpm_delta_v`) when d_i = A_{t_i t0} p0 + B_{t_i t0} e0
(tested). Target epochs t1 = t + Δt1, t2 = t + Δt2 (Table 6: 0.15 d, 0.35 d); weights Table 4 (SI units:
ΔV [m/s], m [m]).

Planning logic (seed Fig. 6 as we read it; Table 6 times):

* a planning epoch comes every Δt_int1 (0.15 d); the first is the first observation of the episode. Planning
  happens at the first control step at or after the scheduled time (steps are Δt apart); the schedule is anchored
  to the scheduled times, so with Δt = 1800 s the 0.15 d = 7.2 steps interval gives 12 600 / 14 400 s spacings
  (mean 12 960 s).
* dead-band: a ΔV is computed only if a position deviation exceeds ``deadband_m`` (2 km) on some station-RSW axis.
  ``deadband_check="current"`` tests the fix's current deviation (obs[OBS_FIX_DR]); ``"predicted"`` (default) also tests
  the predicted free deviations d₁, d₂ at the target epochs (each in the station RSW frame at t_i) — the dead-band
  then acts before the satellite crosses it. Inside the dead-band the next planning is after Δt_int1.
* |ΔV| < ΔV_min (1e-4 m/s): the ΔV is cancelled and the next planning is after Δt_int2 (0.10 d).
* otherwise the ΔV becomes a thrust arc of duration |ΔV|·m/F (eq. 6; m = m0·(1 − obs[OBS_PROPELLANT]/100)),
  started at the planning epoch and held inertial along ΔV/|ΔV|; the next planning is after Δt_int1 (or at the arc
  end if later).
  In pulse mode the policy emits a = û·min(1, remaining arc time/Δt) at each step until the arc is spent.

Alternatives: a direction held fixed in the satellite's RSW frame (``action_frame="RSW"``, rotating with the orbit,
~15°/h — over a 1 h arc the mean thrust direction then differs from û by ~7° and its magnitude by ~0.4 %); not
implemented: an arc centred on the planning epoch (its start would have to be planned half an arc ahead, from a
predicted state). Finite-burn losses of the arc vs the impulse are not corrected. docs/baselines.md measures
what each reading changes.

Per-row policy state (N, 7): step index k, next planning time [s], remaining arc time [s], arc direction (3,), an
"initialized" flag. Every planning is appended to :attr:`TargetPointPolicy.plans` (a list of dicts) for diagnostics.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from geosk_env.dynamics.constants import SECONDS_PER_DAY
from geosk_env.config import GeoSKConfig, load_config
from geosk_env.dynamics.checks import check_number
from geosk_env.dynamics.propagator import FORCE_MODEL_PRESETS, ForceModel, Propagator
from geosk_env.dynamics.station import StationPoint, rsw_basis
from geosk_env.dynamics.stm import DEFAULT_DR_M, DEFAULT_DV_MPS, stm_finite_difference

from ..config import ConfigIO
from .base import Policy, absolute_state, station_states
from .target_point import _weight

DAY_S = SECONDS_PER_DAY  # s
DEADBAND_CHECKS = ("current", "predicted")


def tpm_delta_v_drift(b1t, b2t, d1, d2, Q, R, S) -> np.ndarray:
    """ΔV (3,) minimising ΔVᵀQΔV + m₁ᵀRm₁ + m₂ᵀSm₂ with m_i = d_i + B_{t_i t} ΔV (module docstring).

    ``b1t``, ``b2t`` (3, 3) the B blocks of Φ(t_i, t) [s]; ``d1``, ``d2`` (3,) free deviations [m]; Q, R, S 3×3
    symmetric or their diagonals. Equals :func:`agents.policies.target_point.tpm_delta_v` when d_i = A p0 + B e0.
    """
    Qm, Rm, Sm = _weight(Q, "Q"), _weight(R, "R"), _weight(S, "S")
    b1t, b2t = np.asarray(b1t, float), np.asarray(b2t, float)
    d1, d2 = np.asarray(d1, float), np.asarray(d2, float)
    lhs = Qm + b1t.T @ Rm @ b1t + b2t.T @ Sm @ b2t
    rhs = b1t.T @ Rm @ d1 + b2t.T @ Sm @ d2
    return -np.linalg.solve(lhs, rhs)


@dataclass(frozen=True)
class TPMConfig(ConfigIO):
    """Settings of :class:`TargetPointPolicy` (``configs/tpm_case{1,2,3}[b].yaml``; unknown keys raise ValueError).

    Defaults: Ikenaga et al. 2017 Case 2 (Table 4) and Table 6, i.e. ``configs/tpm_case2.yaml`` (tested equal).
    """

    CONFIG_NAME = "TPM config"

    q_diag: tuple[float, float, float] = (5.0e10, 5.0e10, 4.0e10)   # Q(t), EME2000, ΔV in m/s
    r_diag: tuple[float, float, float] = (1.0, 1.0, 2.0)            # R(t), deviation at t1 in m
    s_diag: tuple[float, float, float] = (1.0, 1.0, 2.0)            # S(t), deviation at t2 in m
    dt_int1_days: float = 0.15   # planning interval
    dt_int2_days: float = 0.10   # interval to the next planning after a cancelled ΔV
    dt1_days: float = 0.15       # target epoch t1 = t + dt1
    dt2_days: float = 0.35       # target epoch t2 = t + dt2
    dv_min_mps: float = 1.0e-4   # ΔV below this is cancelled
    deadband_m: float = 2000.0   # per station-RSW axis
    deadband_check: str = "predicted"   # "current" (fix now) | "predicted" (fix now and free drift at t1, t2)
    planning_force_model: Any = None    # None: the env's force model; or a preset name / ForceModel mapping
    # Model of the STM's perturbed trajectories (the free drift d_i always uses the planning model). J2: B differs
    # from the full model's by < 4e-5 relative, ΔV over 30 days by 4e-6 relative, at less than half the cost.
    stm_force_model: Any = "j2"         # None: the planning model; or a preset name / ForceModel mapping
    stm_dr_m: float = DEFAULT_DR_M      # finite-difference steps of the STM
    stm_dv_mps: float = DEFAULT_DV_MPS
    # Planning propagations (free drift of the fix + STM): tolerances looser than the env's truth model. The fix's
    # own error (15 m, 0.05 m/s: ~1.5 km after 0.35 d) dwarfs the integration error (mm), at half the cost.
    planning_rtol: float = 1.0e-10
    planning_atol_m: float = 1.0e-2

    def __post_init__(self):
        s = object.__setattr__
        for name in ("q_diag", "r_diag", "s_diag"):
            v = getattr(self, name)
            try:
                arr = tuple(float(x) for x in v)
            except (TypeError, ValueError):
                raise ValueError(f"TPM {name} must be 3 numbers, got {v!r}") from None
            if len(arr) != 3 or not all(math.isfinite(x) and x >= 0.0 for x in arr):
                raise ValueError(f"TPM {name} must be 3 finite numbers >= 0, got {v!r}")
            s(self, name, arr)
        for name in ("dt_int1_days", "dt_int2_days", "dt1_days", "dt2_days", "dv_min_mps", "deadband_m",
                     "stm_dr_m", "stm_dv_mps", "planning_rtol", "planning_atol_m"):
            zero_ok = name in ("dv_min_mps", "deadband_m")
            s(self, name, check_number(f"TPM {name}", getattr(self, name), positive=not zero_ok, nonnegative=zero_ok))
        if not self.dt2_days > self.dt1_days:
            raise ValueError(f"TPM dt2_days ({self.dt2_days}) must exceed dt1_days ({self.dt1_days})")
        if self.deadband_check not in DEADBAND_CHECKS:
            raise ValueError(f"unknown TPM deadband_check {self.deadband_check!r}; valid: {DEADBAND_CHECKS}")
        for key in ("planning_force_model", "stm_force_model"):
            fm = getattr(self, key)
            if isinstance(fm, str):
                if fm not in FORCE_MODEL_PRESETS:
                    raise ValueError(f"unknown TPM {key} preset {fm!r}; valid: {sorted(FORCE_MODEL_PRESETS)}")
            elif isinstance(fm, Mapping):
                s(self, key, ForceModel.from_dict(fm))
            elif fm is not None and not isinstance(fm, ForceModel):
                raise ValueError(f"TPM {key} must be null, a preset name or a mapping, got {fm!r}")


# state columns
C_K, C_NEXT, C_REM, C_DIR, C_INIT = 0, 1, 2, 3, 6
STATE_DIM = 7


class TargetPointPolicy(Policy):
    """Target point method on GPS fixes, thrust arcs in pulse mode (module docstring).

    ``TargetPointPolicy(env_config, tpm_config)``: the env config (``GeoSKConfig``, YAML path or mapping; must have
    ``action_mode="pulse"``, ``action_frame="EME2000"``, ``epoch_range_days=0``) and a :class:`TPMConfig`, mapping
    or YAML path (``configs/tpm_case2.yaml``).
    """

    STATE_DIM = STATE_DIM

    def __init__(self, env_config: GeoSKConfig | str | Path | dict | None = None,
                 tpm_config: TPMConfig | str | Path | Mapping | None = None, max_episode_steps: int | None = None):
        super().__init__(env_config)
        c = self.env_config
        if c.action_mode != "pulse":
            raise ValueError(f"TargetPointPolicy needs the env's action_mode='pulse', got {c.action_mode!r}")
        if c.action_frame not in ("EME2000", "RSW"):
            raise ValueError(f"TargetPointPolicy needs the env's action_frame 'EME2000' (or 'RSW'), got {c.action_frame!r}")
        if c.epoch_range_days != 0.0:
            raise ValueError("TargetPointPolicy reconstructs the time as k·Δt from the config epoch: it needs "
                             f"epoch_range_days = 0, got {c.epoch_range_days}")
        self.cfg: TPMConfig = load_config(TPMConfig, tpm_config)
        cfg = self.cfg
        fm = cfg.planning_force_model
        if fm is None:
            fm = c.force_model_resolved
        elif isinstance(fm, str):
            fm = FORCE_MODEL_PRESETS[fm]
        n_steps = c.steps_per_episode if max_episode_steps is None else int(max_episode_steps)
        span_end = (n_steps + 2) * self.dt_s + cfg.dt2_days * DAY_S + 3600.0
        integ = replace(c.integrator, rtol=min(cfg.planning_rtol, 1e-6), atol_position_m=cfg.planning_atol_m,
                        atol_velocity_mps=cfg.planning_atol_m * 1e-4)
        self.prop = Propagator(c.epoch, (0.0, span_end), fm, c.spacecraft_model, integ)
        sfm = cfg.stm_force_model
        if sfm is None:
            self.stm_prop = self.prop
        else:
            sfm = FORCE_MODEL_PRESETS[sfm] if isinstance(sfm, str) else sfm
            self.stm_prop = Propagator(c.epoch, (0.0, span_end), sfm, c.spacecraft_model, integ)
        self.span_end_s = span_end
        self.station = StationPoint(c.station_lon_deg, c.station_lat_deg, c.station_radius_m)
        self._r_itrf = np.ascontiguousarray(self.station.r_itrf_m)
        self.Q, self.R, self.S = (np.diag(cfg.q_diag), np.diag(cfg.r_diag), np.diag(cfg.s_diag))
        self.plans: list[dict[str, Any]] = []

    # -- geometry ---------------------------------------------------------------------------------------------
    def station_state(self, t_s) -> np.ndarray:
        """Station EME2000 states (M, 6) at times t_s (M,) [TT s after the epoch] (the env's fast path)."""
        return station_states(self.prop.frame_table, self._r_itrf, t_s)

    def fix_eme2000(self, obs_row: np.ndarray, t_s: float) -> np.ndarray:
        """The GPS fix's EME2000 state (6,) rebuilt from obs[OBS_FIX_DR], obs[OBS_FIX_DV] and the station state at t."""
        return absolute_state(self.station_state(t_s)[0], self.relative_state(obs_row.reshape(1, -1))[0])[0]

    # -- planning ---------------------------------------------------------------------------------------------
    def plan(self, obs_row: np.ndarray, t_s: float, mass_kg: float) -> dict[str, Any]:
        """One planning at t: dead-band test and ΔV (EME2000, m/s; zeros if none). Returns a record dict."""
        cfg = self.cfg
        rec: dict[str, Any] = {"t_s": t_s, "dv": np.zeros(3), "dv_norm": 0.0, "duration_s": 0.0,
                               "status": "deadband"}
        dev_now = self.relative_state(obs_row.reshape(1, -1))[0, :3]
        t_i = np.array([t_s + cfg.dt1_days * DAY_S, t_s + cfg.dt2_days * DAY_S])
        if t_i[-1] > self.span_end_s:
            rec["status"] = "beyond_span"
            return rec
        need = bool(np.any(np.abs(dev_now) > cfg.deadband_m))
        if not need and cfg.deadband_check == "current":
            return rec
        x = self.fix_eme2000(obs_row, t_s)
        fd = stm_finite_difference(self.stm_prop, x[:3], x[3:], t_s, t_i, mass_kg=mass_kg, dr_m=cfg.stm_dr_m,
                                   dv_mps=cfg.stm_dv_mps, columns="velocity")
        if self.stm_prop is self.prop:
            x_free = fd.x_nominal
        else:  # the free drift always comes from the planning (full) model
            y0 = np.concatenate([x, [mass_kg]]).reshape(1, 7)
            out, _ = self.prop.propagate_batch(y0, np.array([t_s]), np.array([t_i[-1]]), t_out=t_i.reshape(1, -1))
            x_free = out[0, :, :6]
        nom = self.station_state(t_i)
        d = x_free[:, :3] - nom[:, :3]  # free drift − station, EME2000 (2, 3)
        rec["pred_dev_rsw"] = np.stack([rsw_basis(nom[k, :3], nom[k, 3:]) @ d[k] for k in range(2)])
        if cfg.deadband_check == "predicted":
            need = need or bool(np.any(np.abs(rec["pred_dev_rsw"]) > cfg.deadband_m))
        if not need:
            return rec
        dv = tpm_delta_v_drift(fd.phi[0, :3, 3:], fd.phi[1, :3, 3:], d[0], d[1], self.Q, self.R, self.S)
        nrm = float(np.linalg.norm(dv))
        rec["dv"], rec["dv_norm"] = dv, nrm
        if nrm < cfg.dv_min_mps:
            rec["status"] = "cancelled"
            return rec
        rec["status"] = "burn"
        rec["duration_s"] = nrm * mass_kg / self.thrust_n  # eq. (6)
        return rec

    # -- policy interface -------------------------------------------------------------------------------------
    def initial_state(self, n: int) -> np.ndarray:
        return np.zeros((n, STATE_DIM))

    def _act(self, obs: np.ndarray, state: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        cfg = self.cfg
        n = obs.shape[0]
        actions = np.zeros((n, 3))
        mass = self.mass_kg(obs)
        eps = 1e-6
        for b in range(n):
            st = state[b]
            if st[C_INIT] == 0.0:
                st[:] = 0.0
                st[C_INIT] = 1.0
            t = st[C_K] * self.dt_s
            if t >= st[C_NEXT] - eps and st[C_REM] <= 0.0:
                # the schedule is anchored to the planned times (not to the step that executes them), so that the
                # mean planning interval is Δt_int1 even when it is not a multiple of the control interval
                base = st[C_NEXT] if t - st[C_NEXT] < self.dt_s else t
                rec = self.plan(obs[b], t, float(mass[b]))
                rec["row"] = b
                self.plans.append(rec)
                if rec["status"] == "burn":
                    st[C_REM] = rec["duration_s"]
                    u = rec["dv"] / rec["dv_norm"]
                    if self.env_config.action_frame == "RSW":  # hold the planning-epoch RSW direction
                        x = self.fix_eme2000(obs[b], t)
                        u = rsw_basis(x[:3], x[3:]) @ u
                    st[C_DIR:C_DIR + 3] = u
                    st[C_NEXT] = max(base + cfg.dt_int1_days * DAY_S, t + rec["duration_s"])
                elif rec["status"] == "cancelled":
                    st[C_NEXT] = base + cfg.dt_int2_days * DAY_S
                else:
                    st[C_NEXT] = base + cfg.dt_int1_days * DAY_S
            if st[C_REM] > 0.0:
                frac = min(1.0, st[C_REM] / self.dt_s)
                actions[b] = st[C_DIR:C_DIR + 3] * frac
                st[C_REM] = max(0.0, st[C_REM] - frac * self.dt_s)
                if st[C_REM] < 1e-3:  # the env's shortest pulse is 1 ms
                    st[C_REM] = 0.0
            st[C_K] += 1.0
        return actions, state

    def burns(self, row: int | None = None) -> list[dict[str, Any]]:
        """The executed plans (status "burn"), optionally of one batch row."""
        return [p for p in self.plans if p["status"] == "burn" and (row is None or p.get("row") == row)]
