"""Compiled per-step arithmetic of the navigation filter (agents/policies/nav.py) and of the station-point model.

Why: the filter runs once per 30-min env step on ONE row for most evaluated policies (17 520 steps a simulated year);
on (1, ·) arrays NumPy's per-call overhead, not the arithmetic, was the cost (~0.26 ms a step for a few hundred
flops). These kernels do the same formulas row by row over batch-first float arrays; the Python API (validation,
the error messages, the precomputed matrices) stays in nav.py / relmotion.py. The NumPy formulas they replace are
kept in tests/test_nav_compiled.py, which checks the two agree to ~1e-13 relative in every mode.

Cache: numba keys a cached function on its own file only, and these kernels compile in geosk_env's station-state
and RSW kernels; :func:`_check_cache` clears this module's cache files when geosk_env's compiled sources change
(geosk_env/_numba_cache.py does the same for its own package).
"""
from __future__ import annotations

import hashlib
import math
from pathlib import Path

import numba
import numpy as np

from geosk_env import _numba_cache as _geosk_cache

_HERE = Path(__file__).resolve()
_STAMP = _HERE.parent / "__pycache__" / "geosk_nav_nb_sources.sha256"


def _check_cache() -> None:
    try:
        digest = hashlib.sha256(_HERE.read_bytes())
        for p in _geosk_cache._sources():  # the geosk_env modules holding compiled code (what is linked in here)
            digest.update(p.read_bytes())
        current = digest.hexdigest()
        if _STAMP.is_file() and _STAMP.read_text().strip() == current:
            return
        for cache_file in list(_HERE.parent.glob("__pycache__/_nav_nb.*.nbi")) + list(
                _HERE.parent.glob("__pycache__/_nav_nb.*.nbc")):
            cache_file.unlink(missing_ok=True)
        _STAMP.parent.mkdir(exist_ok=True)
        _STAMP.write_text(current)
    except OSError:  # read-only install: numba caches elsewhere (NUMBA_CACHE_DIR) or not at all
        pass


_check_cache()  # before the first call loads a cached kernel

from geosk_env.dynamics.rsw import rsw_rows_nb  # noqa: E402
from geosk_env.dynamics.station import station_state_eme2000_nb  # noqa: E402

# observation layout (geosk_env.observe; nav.py checks these against the env's constants at import)
FIX_DR, FIX_DV, PROPELLANT, PREV_ACTION = 0, 3, 14, 16
LON_ERR, LAT_ERR = 6, 7
# status codes of nav_update_nb (≥ 0: the row whose step time is outside the frame table)
OK = -1
COAST, RESTART = -1, -2  # nav_update_nb's ``which`` besides a gain's index: no new fix; restart at the fix


@numba.njit(cache=True)
def all_finite_nb(x):
    """True if every entry of the 2-D array x is finite (np.isfinite(x).all() costs ~2 µs on one row)."""
    for i in range(x.shape[0]):
        for j in range(x.shape[1]):
            if not math.isfinite(x[i, j]):
                return False
    return True


@numba.njit(cache=True, inline="always")
def station_accel_row_nb(obs_row, radial, tides, srp_per_mass, sun_col, r0_m, out):
    """relmotion.StationAccel for one observation row: out (3,) [m/s², station RSW].

    ``tides`` (K, 3): GM [m³/s²], mean distance [m], first observation column of the body's unit vector. The
    order of the operations is that of the NumPy original (radial, + each tide, − SRP)."""
    out[0] = radial
    out[1] = 0.0
    out[2] = 0.0
    for k in range(tides.shape[0]):
        gm = tides[k, 0]
        dist = tides[k, 1]
        c = int(tides[k, 2])
        d0 = obs_row[c] * dist
        d1 = obs_row[c + 1] * dist
        d2 = obs_row[c + 2] * dist
        r0 = d0 - r0_m
        n3 = math.sqrt(r0 * r0 + d1 * d1 + d2 * d2) ** 3.0
        dd3 = dist ** 3.0
        out[0] += gm * (r0 / n3 - d0 / dd3)
        out[1] += gm * (d1 / n3 - d1 / dd3)
        out[2] += gm * (d2 / n3 - d2 / dd3)
    if srp_per_mass != 0.0:  # pushes away from the Sun
        for j in range(3):
            out[j] -= srp_per_mass * obs_row[sun_col + j]


@numba.njit(cache=True)
def station_accel_nb(obs, radial, tides, srp_per_mass, sun_col, r0_m, out):
    """relmotion.StationAccel over observations (N, 19) into out (N, 3)."""
    for i in range(obs.shape[0]):
        station_accel_row_nb(obs[i], radial, tides, srp_per_mass, sun_col, r0_m, out[i])


@numba.njit(cache=True, inline="always")
def thrust_row_nb(o, fixes, mass, thrust_n, dt_s, action_on, pulse_min_s, span_end_s, throttle, inertial,
                  gamma_full, arc_coefs, frame_meta, frame_values, r_station_itrf, work, dz):
    """NavFilter.thrust_response for one row: dz (6,) = Γ u of the command o[PREV_ACTION] of the step that started
    at (fixes − 1)·Δt (zeros for no thrust or fixes = 0). Returns False, or True if that time is outside
    [0, span_end_s] (``inertial``: the frame table's span; dz is then not set). ``work`` (16, 3) scratch."""
    for k in range(6):
        dz[k] = 0.0
    a0, a1, a2 = o[PREV_ACTION], o[PREV_ACTION + 1], o[PREV_ACTION + 2]
    level = math.sqrt(a0 * a0 + a1 * a1 + a2 * a2)
    if not (level > action_on and fixes > 0.0):
        return False
    u = work[0]
    f_over_m = thrust_n / mass
    clip = max(level, 1.0)  # the env scales norms above 1 to 1
    a0, a1, a2 = a0 / clip, a1 / clip, a2 / clip
    level = min(level, 1.0)
    if throttle:  # |a|·F over the whole step
        u[0], u[1], u[2] = a0 * f_over_m, a1 * f_over_m, a2 * f_over_m
        s = 1.0
    else:  # F along a/|a| for τ = |a|·Δt from the step start
        u[0], u[1], u[2] = a0 / level * f_over_m, a1 / level * f_over_m, a2 / level * f_over_m
        s = max(level * dt_s, pulse_min_s) / dt_s
    if inertial:  # EME2000 direction → station RSW at the step start; its turn during the arc is in Γ
        t = (fixes - 1.0) * dt_s
        if t < 0.0 or t > span_end_s:
            return True
        r_sta, v_sta, rot, basis = work[2], work[3], work[4:7], work[7:10]
        station_state_eme2000_nb(frame_meta, frame_values, r_station_itrf, t, rot, r_sta, v_sta)
        rsw_rows_nb(r_sta, v_sta, basis)
        uu = work[1]
        for k in range(3):
            uu[k] = basis[k, 0] * u[0] + basis[k, 1] * u[1] + basis[k, 2] * u[2]
        u = uu
    if throttle:
        g = gamma_full
    else:  # Γ(s) = Σ E_k s^k by Horner
        g = work[10:16]
        for k in range(6):
            for j in range(3):
                g[k, j] = 0.0
        for c in range(arc_coefs.shape[0] - 1, -1, -1):
            for k in range(6):
                for j in range(3):
                    g[k, j] = (g[k, j] + arc_coefs[c, k, j]) * s
    for k in range(6):
        dz[k] = g[k, 0] * u[0] + g[k, 1] * u[1] + g[k, 2] * u[2]
    return False


@numba.njit(cache=True)
def thrust_response_nb(obs, fixes, mass, thrust_n, dt_s, action_on, pulse_min_s, span_end_s, throttle, inertial,
                       gamma_full, arc_coefs, frame_meta, frame_values, r_station_itrf, dz):
    """:func:`thrust_row_nb` over rows: dz (N, 6). Returns OK or the first row whose step time is out of span."""
    work = np.empty((16, 3))
    for i in range(obs.shape[0]):
        if thrust_row_nb(obs[i], fixes[i], mass[i], thrust_n, dt_s, action_on, pulse_min_s, span_end_s, throttle,
                         inertial, gamma_full, arc_coefs, frame_meta, frame_values, r_station_itrf, work, dz[i]):
            return i
    return OK


@numba.njit(cache=True)
def nav_update_nb(obs, state, phi, gam, gains, gamma_full, arc_coefs, tides, pos_scale_m, vel_scale_mps, omega,
                  mass0_kg, thrust_n, dt_s, radial, srp_per_mass, sun_col, r0_m, action_on, pulse_min_s,
                  span_end_s, zoh_exact, throttle, inertial, natural, frame_meta, frame_values, r_station_itrf,
                  which, z_out, state_out):
    """One filter step (NavFilter.update) for observations (N, 19) and states (N, 11) into z_out (N, 9) and
    state_out (N, 11). Returns OK, or the first row whose thrust step time is outside [0, span_end_s] (inertial).

    Per row: y = the fix with the rotating-frame velocity; z⁻ = Φ z + Γ (u + a_nat) (``zoh_exact``), else
    Φ z + Γ a_nat plus the thrust arc's response (:func:`thrust_row_nb`); z⁺ = z⁻ + L (y − z⁻[:6]) with
    L = ``gains[which[i]]`` (G, n, 6), or z⁻ where ``which`` (N,) is COAST (the observation holds an old fix: the
    filter coasts on its model); a fresh row (initialized flag 0) restarts at the fix, and so does a row whose
    ``which`` is RESTART (a fix after a long outage), keeping its step count."""
    nz = phi.shape[0]
    y = np.empty(6)
    acc = np.empty(3)
    zp = np.empty(nz)
    dz = np.empty(6)
    work = np.empty((16, 3))
    for i in range(obs.shape[0]):
        o = obs[i]
        for j in range(3):
            y[j] = o[FIX_DR + j] * pos_scale_m
            y[3 + j] = o[FIX_DV + j] * vel_scale_mps
        y[3] += omega * y[1]  # ρ̇ = Δv − ω × ρ
        y[4] -= omega * y[0]
        mass = mass0_kg * (1.0 - o[PROPELLANT] / 100.0)
        fresh = state[i, 9] == 0.0
        fixes = 0.0 if fresh else state[i, 10]
        if natural:
            station_accel_row_nb(o, radial, tides, srp_per_mass, sun_col, r0_m, acc)
        else:
            acc[0] = 0.0
            acc[1] = 0.0
            acc[2] = 0.0
        if zoh_exact:
            f_over_m = thrust_n / mass
            for j in range(3):
                acc[j] = o[PREV_ACTION + j] * f_over_m + acc[j]
        for k in range(nz):
            s1 = 0.0
            for j in range(nz):
                s1 += phi[k, j] * state[i, j]
            s2 = 0.0
            for j in range(3):
                s2 += gam[k, j] * acc[j]
            zp[k] = s1 + s2
        if not zoh_exact:  # the thrust of the step just taken
            if thrust_row_nb(o, fixes, mass, thrust_n, dt_s, action_on, pulse_min_s, span_end_s, throttle, inertial,
                             gamma_full, arc_coefs, frame_meta, frame_values, r_station_itrf, work, dz):
                return i
            for k in range(6):
                zp[k] += dz[k]
        if fresh or which[i] == RESTART:
            for k in range(nz):
                z_out[i, k] = 0.0
            for k in range(6):
                z_out[i, k] = y[k]
        elif which[i] == COAST:  # no new fix: the prediction is the estimate
            for k in range(nz):
                z_out[i, k] = zp[k]
        else:
            g = which[i]
            for k in range(6):  # the innovation, in place of y
                y[k] = y[k] - zp[k]
            for k in range(nz):
                s1 = 0.0
                for j in range(6):
                    s1 += gains[g, k, j] * y[j]
                z_out[i, k] = zp[k] + s1
        for k in range(nz):
            state_out[i, k] = z_out[i, k]
        state_out[i, nz] = 1.0
        state_out[i, nz + 1] = fixes + 1.0
    return OK


@numba.njit(cache=True, inline="always")
def _lon_lat_nb(p0, p1, p2, r0_m):
    x = r0_m + p0
    return math.atan2(p1, x), math.atan2(p2, math.hypot(x, p1))


@numba.njit(cache=True)
def filtered_observation_nb(obs, z, pos_scale_m, vel_scale_mps, omega, r0_m, lon_hw_rad, lat_hw_rad, out):
    """NavFilteredPolicy.filtered_observation: out (N, 19) = obs with the filtered position, the filtered INERTIAL
    velocity difference Δv = ρ̇ + ω × ρ, and the longitude/latitude errors moved by the filter's correction."""
    for i in range(obs.shape[0]):
        for j in range(obs.shape[1]):
            out[i, j] = obs[i, j]
        p0 = obs[i, FIX_DR] * pos_scale_m
        p1 = obs[i, FIX_DR + 1] * pos_scale_m
        p2 = obs[i, FIX_DR + 2] * pos_scale_m
        for j in range(3):
            out[i, FIX_DR + j] = z[i, j] / pos_scale_m
        out[i, FIX_DV] = (z[i, 3] - omega * z[i, 1]) / vel_scale_mps
        out[i, FIX_DV + 1] = (z[i, 4] + omega * z[i, 0]) / vel_scale_mps
        out[i, FIX_DV + 2] = z[i, 5] / vel_scale_mps
        lon_f, lat_f = _lon_lat_nb(z[i, 0], z[i, 1], z[i, 2], r0_m)
        lon_r, lat_r = _lon_lat_nb(p0, p1, p2, r0_m)
        out[i, LON_ERR] += (lon_f - lon_r) / lon_hw_rad
        out[i, LAT_ERR] += (lat_f - lat_r) / lat_hw_rad
