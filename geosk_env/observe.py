"""Observation and diagnostics kernel of GeoSK-v0 (batch-first; the single env calls it with N = 1).

From the true state it builds a GPS navigation fix (true state + Gaussian noise in the satellite's RSW
frame, Ikenaga et al. 2017 Table 3) and the observation vector from the FIX and the time only; it also returns the
true diagnostics that go to ``info`` and to the reward.
"""
from __future__ import annotations

import math

import numba
import numpy as np

from .dynamics.constants import SECONDS_PER_DAY
from .dynamics.ephemeris import geocentric_positions_eme2000_nb
from .dynamics.frames import rot_itrf_to_eme2000_nb
from .dynamics.rsw import rsw_rows_nb
from .dynamics.station import lon_lat_radius_nb, station_state_eme2000_nb
from .dynamics.timescales import tdb_minus_tt_s

# --- observation vector (float32), every element dimensionless -----------------------------------------
OBS_NAMES = (
    "fix_dr_R", "fix_dr_S", "fix_dr_W",  # fix − station position, station RSW, / along-track window half-width [m]
    "fix_dv_R", "fix_dv_S", "fix_dv_W",  # fix − station velocity, station RSW, / 1 m/s
    "fix_lon_err", "fix_lat_err",        # fix longitude/latitude error / window half-widths
    "sun_R", "sun_S", "sun_W",           # unit vector to the Sun in the station RSW frame (from time)
    "moon_R", "moon_S", "moon_W",        # unit vector to the Moon in the station RSW frame (from time)
    "propellant_used",                   # (m0 − m)/m0 × 100 (percent of the initial mass)
    "time_frac",                         # elapsed fraction of the episode
    "prev_a_R", "prev_a_S", "prev_a_W",  # the previous action (after norm clipping)
)
OBS_DIM = len(OBS_NAMES)
# Public names for the observation layout (use these, never bare numbers): slices for vectors, ints for scalars.
OBS_FIX_DR = slice(0, 3)        # fix − station position, RSW, / window half-width
OBS_FIX_DV = slice(3, 6)        # fix − station velocity (inertial difference), RSW, / VEL_SCALE_MPS
OBS_LON_ERR = 6                 # fix longitude error / longitude half-width
OBS_LAT_ERR = 7                 # fix latitude error / latitude half-width
OBS_SUN = slice(8, 11)          # unit vector to the Sun, RSW
OBS_MOON = slice(11, 14)        # unit vector to the Moon, RSW
OBS_PROPELLANT = 14             # propellant used, % of the initial mass
OBS_TIME_FRAC = 15              # elapsed fraction of the episode
OBS_PREV_ACTION = slice(16, 19)  # the previous action (after norm clipping)
VEL_SCALE_MPS = 1.0
# first indices of the vector slices, as plain ints for the compiled kernel (numba freezes int globals)
_I_FIX_DR, _I_FIX_DV, _I_SUN, _I_PREV = OBS_FIX_DR.start, OBS_FIX_DV.start, OBS_SUN.start, OBS_PREV_ACTION.start
# Declared bounds of the observation Box: unit vectors and fractions are bounded by construction; the scaled
# deviations get ±1e4 (7.4e5 km or 1e4 m/s: never reached by a geostationary satellite).
# The kernel saturates the scaled deviations at ±OBS_DEV_BOUND, so that an observation never leaves the Box even
# for a scenario far from geostationary (a huge GPS sigma, a tiny window, a large injection offset).
OBS_DEV_BOUND = 1e4
OBS_HIGH = np.array([OBS_DEV_BOUND] * 8 + [1.0] * 6 + [100.0, 1.0] + [1.0] * 3, dtype=np.float32)
OBS_LOW = np.array([-OBS_DEV_BOUND] * 8 + [-1.0] * 6 + [0.0, 0.0] + [-1.0] * 3, dtype=np.float32)

# --- diagnostics (float64), true quantities ------------------------------------------------------------
DIAG_NAMES = (
    "dr_R_m", "dr_S_m", "dr_W_m",        # true position − station, station RSW [m]
    "dv_R_mps", "dv_S_mps", "dv_W_mps",  # true velocity − station, station RSW [m/s]
    "lon_err_deg", "lat_err_deg",        # true geocentric longitude/latitude − station [deg]
    "radial_err_m",                      # true radius − station radius [m]
)
D_DR, D_DV, D_LON, D_LAT, D_RAD = 0, 3, 6, 7, 8
DIAG_DIM = len(DIAG_NAMES)

# --- observe parameters (float64 array ``op``) ---------------------------------------------------------
P_POS_SCALE, P_LON_HW, P_LAT_HW, P_LON0, P_LAT0, P_RADIUS0 = range(6)
P_SIGMA = 6  # 6 values: RSW position [m] then velocity [m/s]
P_TT_MINUS_EPH_REF_DAYS = 12
P_EPOCH_DAYS_J2000_TT = 13
P_SIZE = 14


# the one RSW basis (Ikenaga et al. 2017 eq. 1); the old private name stays for callers outside geosk_env (agents/nav.py)


@numba.njit(cache=True)
def _wrap_pi(a):
    return (a + math.pi) % (2.0 * math.pi) - math.pi


@numba.njit(cache=True)
def observe_one_nb(y, t, m0, time_frac, prev_action, noise, op, r_station_itrf, frame_meta, frame_values,
                   eph_meta, eph_coef, emrat, bias, work, obs, diag, fix):
    """One spacecraft: GPS fix ``fix`` (6,), observation ``obs`` (OBS_DIM,), true diagnostics ``diag`` (DIAG_DIM,).

    ``noise`` (6,) holds standard normal draws (scaled here by the sigmas in ``op``), so that the random stream
    stays in Python (the env's ``np_random``) and a batch matches N single environments. ``work`` (23, 3) scratch.
    """
    rot = work[0:3]
    b_sat = work[3:6]
    b_sta = work[6:9]
    r_s = work[9]
    v_s = work[10]
    llr = work[11]
    bodies = work[12:22]
    r = y[0:3]
    v = y[3:6]
    station_state_eme2000_nb(frame_meta, frame_values, r_station_itrf, t, rot, r_s, v_s)
    rsw_rows_nb(r_s, v_s, b_sta)
    # --- truth ---
    for i in range(3):
        dr = 0.0
        dv = 0.0
        for j in range(3):
            dr += b_sta[i, j] * (r[j] - r_s[j])
            dv += b_sta[i, j] * (v[j] - v_s[j])
        diag[D_DR + i] = dr
        diag[D_DV + i] = dv
    lon_lat_radius_nb(frame_meta, frame_values, t, r, rot, llr)
    diag[D_LON] = math.degrees(_wrap_pi(llr[0] - op[P_LON0]))
    diag[D_LAT] = math.degrees(llr[1] - op[P_LAT0])
    diag[D_RAD] = llr[2] - op[P_RADIUS0]
    # --- GPS fix: noise in the satellite's own RSW frame ---
    rsw_rows_nb(r, v, b_sat)
    for j in range(3):
        er = 0.0
        ev = 0.0
        for i in range(3):
            er += b_sat[i, j] * op[P_SIGMA + i] * noise[i]
            ev += b_sat[i, j] * op[P_SIGMA + 3 + i] * noise[3 + i]
        fix[j] = r[j] + er
        fix[3 + j] = v[j] + ev
    pos_scale = op[P_POS_SCALE]
    for i in range(3):
        dr = 0.0
        dv = 0.0
        for j in range(3):
            dr += b_sta[i, j] * (fix[j] - r_s[j])
            dv += b_sta[i, j] * (fix[3 + j] - v_s[j])
        obs[_I_FIX_DR + i] = dr / pos_scale
        obs[_I_FIX_DV + i] = dv / VEL_SCALE_MPS
    lon_lat_radius_nb(frame_meta, frame_values, t, fix[0:3], rot, llr)
    obs[OBS_LON_ERR] = math.degrees(_wrap_pi(llr[0] - op[P_LON0])) / op[P_LON_HW]
    obs[OBS_LAT_ERR] = math.degrees(llr[1] - op[P_LAT0]) / op[P_LAT_HW]
    for i in range(8):  # saturate at the Box bounds (never reached near the station; see OBS_DEV_BOUND)
        obs[i] = min(max(obs[i], -OBS_DEV_BOUND), OBS_DEV_BOUND)
    # --- geometry known from the time: Sun and Moon directions in the station RSW frame ---
    days_tt = op[P_EPOCH_DAYS_J2000_TT] + t / SECONDS_PER_DAY
    dt_tdb = op[P_TT_MINUS_EPH_REF_DAYS] + (t + tdb_minus_tt_s(days_tt)) / SECONDS_PER_DAY
    geocentric_positions_eme2000_nb(eph_meta, eph_coef, emrat, bias, dt_tdb, _SUN_MOON_MASK, bodies)
    for k in range(2):
        nrm = math.sqrt(bodies[k, 0] ** 2 + bodies[k, 1] ** 2 + bodies[k, 2] ** 2)
        for i in range(3):
            obs[_I_SUN + 3 * k + i] = (b_sta[i, 0] * bodies[k, 0] + b_sta[i, 1] * bodies[k, 1]
                                  + b_sta[i, 2] * bodies[k, 2]) / nrm
    obs[OBS_PROPELLANT] = (m0 - y[6]) / m0 * 100.0
    obs[OBS_TIME_FRAC] = time_frac
    for i in range(3):
        obs[_I_PREV + i] = prev_action[i]


OBS_WORK_ROWS = 23
if OBS_MOON.start != OBS_SUN.stop:  # the Sun/Moon loop of observe_one_nb writes them as one block
    raise ImportError("observation layout: OBS_MOON must follow OBS_SUN")
_SUN_MOON_MASK = np.array([1, 1, 0, 0, 0, 0, 0, 0, 0, 0], dtype=np.int64)


@numba.njit(cache=True)
def station_states_nb(t, r_station_itrf, frame_meta, frame_values, out):
    """Station EME2000 states (N, 6) at times t (N,)."""
    rot = np.empty((3, 3))
    for b in range(t.shape[0]):
        station_state_eme2000_nb(frame_meta, frame_values, r_station_itrf, t[b], rot, out[b, 0:3], out[b, 3:6])


@numba.njit(cache=True)
def rsw_to_eme2000_nb(r, v, vec_rsw, out):
    """Rotate a vector from the RSW frame of (r, v) into EME2000."""
    b = np.empty((3, 3))
    rsw_rows_nb(r, v, b)
    for j in range(3):
        out[j] = b[0, j] * vec_rsw[0] + b[1, j] * vec_rsw[1] + b[2, j] * vec_rsw[2]
