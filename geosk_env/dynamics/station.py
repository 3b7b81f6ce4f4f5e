"""Station geometry: the station point, longitude/latitude/radius of a state, RSW deviations.

The station point is fixed in ITRF (geocentric latitude, east longitude, radius; default 0°N 143°E,
42 165.75 km, Ikenaga et al. 2017 §3). Its EME2000 state at any time comes from the ITRF→EME2000 transformation,
velocity included (the point is at rest in ITRF). Deviations are expressed in the station's RSW frame
(Ikenaga et al. 2017 eq. 1, applied to the target point's state: "target point centered coordinate system").
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from .frames import FrameTable, eme2000_to_itrf_pv, itrf_to_eme2000_pv, rot_itrf_to_eme2000_nb
from .rsw import rsw_basis  # re-exported: the one RSW basis lives in rsw.py
from .timescales import Epoch


@dataclass(frozen=True)
class StationPoint:
    """A point fixed in ITRF: geocentric latitude and east longitude [deg], radius [m]."""

    longitude_deg: float = 143.0
    latitude_deg: float = 0.0
    radius_m: float = 42165750.0

    def __post_init__(self):
        for name in ("longitude_deg", "latitude_deg", "radius_m"):
            v = getattr(self, name)
            if not isinstance(v, (int, float, np.floating, np.integer)) or not math.isfinite(v):
                raise ValueError(f"station {name} must be a finite number, got {v!r}")
        if not -90.0 <= self.latitude_deg <= 90.0:
            raise ValueError(f"station latitude must be within [-90, 90] deg, got {self.latitude_deg}")
        if self.radius_m < 6.4e6:
            raise ValueError(f"station radius must be above the Earth's surface, got {self.radius_m} m")

    @property
    def r_itrf_m(self) -> np.ndarray:
        lon, lat = math.radians(self.longitude_deg), math.radians(self.latitude_deg)
        return self.radius_m * np.array([math.cos(lat) * math.cos(lon), math.cos(lat) * math.sin(lon), math.sin(lat)])

    def state_eme2000(self, epoch: Epoch, t_s, eop: str = "simple") -> tuple[np.ndarray, np.ndarray]:
        """EME2000 position [m] and velocity [m/s] at ``t_s`` (scalar → (3,), array → (N, 3)); erfa path.

        ``eop``: sub-daily EOP mode (frames module), as the propagator's ``ForceModel.eop``."""
        t = np.asarray(t_s, dtype=float)
        tt = np.atleast_1d(t)
        r_itrf = np.broadcast_to(self.r_itrf_m, (tt.size, 3))
        r, v = itrf_to_eme2000_pv(epoch, tt, r_itrf, np.zeros((tt.size, 3)), eop=eop)
        if t.ndim == 0:
            return r[0], v[0]
        return r, v


@numba.njit(cache=True)
def station_state_eme2000_nb(frame_meta, frame_values, r_itrf, t_s, rot_work, out_r, out_v):
    """Fast station state from the interpolation table: r = R r_itrf, v = Ṙ r_itrf.

    Ṙ by a central difference over ±0.5 s: the rotation is dominated by the Earth's spin (7.3e-5 rad/s),
    whose second-order difference error is ~(ωh)²/6 ≈ 2e-10 relative, far below the GPS velocity noise.
    """
    h = 0.5
    rot_itrf_to_eme2000_nb(frame_meta, frame_values, t_s + h, rot_work)
    for i in range(3):
        out_v[i] = rot_work[i, 0] * r_itrf[0] + rot_work[i, 1] * r_itrf[1] + rot_work[i, 2] * r_itrf[2]
    rot_itrf_to_eme2000_nb(frame_meta, frame_values, t_s - h, rot_work)
    for i in range(3):
        out_v[i] -= rot_work[i, 0] * r_itrf[0] + rot_work[i, 1] * r_itrf[1] + rot_work[i, 2] * r_itrf[2]
        out_v[i] /= 2.0 * h
    rot_itrf_to_eme2000_nb(frame_meta, frame_values, t_s, rot_work)
    for i in range(3):
        out_r[i] = rot_work[i, 0] * r_itrf[0] + rot_work[i, 1] * r_itrf[1] + rot_work[i, 2] * r_itrf[2]


@numba.njit(cache=True)
def lon_lat_radius_nb(frame_meta, frame_values, t_s, r_eme2000, rot_work, out):
    """Geocentric east longitude [rad, (−π, π]], latitude [rad] and radius [m] of an EME2000 position."""
    rot_itrf_to_eme2000_nb(frame_meta, frame_values, t_s, rot_work)
    x = rot_work[0, 0] * r_eme2000[0] + rot_work[1, 0] * r_eme2000[1] + rot_work[2, 0] * r_eme2000[2]
    y = rot_work[0, 1] * r_eme2000[0] + rot_work[1, 1] * r_eme2000[1] + rot_work[2, 1] * r_eme2000[2]
    z = rot_work[0, 2] * r_eme2000[0] + rot_work[1, 2] * r_eme2000[1] + rot_work[2, 2] * r_eme2000[2]
    rr = math.sqrt(x * x + y * y + z * z)
    out[0] = math.atan2(y, x)
    out[1] = math.asin(z / rr)
    out[2] = rr


@numba.njit(cache=True)
def lon_lat_radius_batch_nb(frame_meta, frame_values, t_s, r_eme2000, out):
    """:func:`lon_lat_radius_nb` over M times (M,) and EME2000 positions (M, 3) into out (M, 3) [rad, rad, m]."""
    rot = np.empty((3, 3))
    for k in range(t_s.shape[0]):
        lon_lat_radius_nb(frame_meta, frame_values, t_s[k], r_eme2000[k], rot, out[k])


@numba.njit(cache=True)
def station_pv_pole_batch_nb(frame_meta, frame_values, r_itrf, t_s, out_x, out_pole):
    """Station EME2000 states (M, 6) (:func:`station_state_eme2000_nb`) and the x, y components (M, 2) of the ITRF
    pole (z axis) in EME2000 at TT seconds t_s (M,), through the frame table."""
    rot = np.empty((3, 3))
    for k in range(t_s.shape[0]):
        station_state_eme2000_nb(frame_meta, frame_values, r_itrf, t_s[k], rot, out_x[k, 0:3], out_x[k, 3:6])
        rot_itrf_to_eme2000_nb(frame_meta, frame_values, t_s[k], rot)
        out_pole[k, 0] = rot[0, 2]
        out_pole[k, 1] = rot[1, 2]


def lon_lat_radius_table(frame_table: FrameTable, t_s, r_eme2000_m) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Geocentric east longitude [deg, (−180, 180]], latitude [deg], radius [m] through a propagator's frame table
    (the env's own interpolated ITRF↔EME2000 rotation: what its observations use; :func:`lon_lat_radius` is the
    ERFA reference path, ~100× slower). ValueError if a time is outside the table's span."""
    t = np.ascontiguousarray(np.atleast_1d(np.asarray(t_s, dtype=float)))
    r = np.ascontiguousarray(np.atleast_2d(np.asarray(r_eme2000_m, dtype=float)))
    if r.shape != (t.size, 3):
        raise ValueError(f"lon_lat_radius_table: positions must have shape ({t.size}, 3) for {t.size} times, "
                         f"got {r.shape}")
    bad = t[(t < frame_table.t_start_s) | (t > frame_table.t_end_s)]
    if bad.size:
        raise ValueError(f"lon_lat_radius_table: t = {bad[0]} s is outside the frame table span "
                         f"[{frame_table.t_start_s}, {frame_table.t_end_s}] s (TT seconds since {frame_table.epoch.utc_iso})")
    out = np.empty((t.size, 3))
    lon_lat_radius_batch_nb(frame_table.meta, frame_table.values, t, r, out)
    return np.degrees(out[:, 0]), np.degrees(out[:, 1]), out[:, 2]


def lon_lat_radius(epoch: Epoch, t_s, r_eme2000_m) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Geocentric east longitude [deg, (−180, 180]], latitude [deg], radius [m] (erfa path, vectorized)."""
    t = np.atleast_1d(np.asarray(t_s, dtype=float))
    r = np.atleast_2d(np.asarray(r_eme2000_m, dtype=float))
    r_itrf, _ = eme2000_to_itrf_pv(epoch, t, r, np.zeros_like(r))
    radius = np.linalg.norm(r_itrf, axis=1)
    lon = np.degrees(np.arctan2(r_itrf[:, 1], r_itrf[:, 0]))
    lat = np.degrees(np.arcsin(r_itrf[:, 2] / radius))
    return lon, lat, radius


def wrap_deg(angle_deg):
    """Wrap an angle difference to (−180, 180] degrees."""
    return (np.asarray(angle_deg) + 180.0) % 360.0 - 180.0


def rsw_deviation(r, v, r_ref, v_ref) -> tuple[np.ndarray, np.ndarray]:
    """Position and velocity deviation of (r, v) from (r_ref, v_ref), in the reference's RSW frame.

    The velocity deviation is the inertial velocity difference projected on RSW (not the rotating-frame
    derivative); both are what a navigation fix relative to the target point gives.
    """
    basis = rsw_basis(r_ref, v_ref)
    dr = np.asarray(r, float) - np.asarray(r_ref, float)
    dv = np.asarray(v, float) - np.asarray(v_ref, float)
    return np.einsum("...ij,...j->...i", basis, dr), np.einsum("...ij,...j->...i", basis, dv)


__all__ = ["StationPoint", "station_state_eme2000_nb", "lon_lat_radius_nb", "lon_lat_radius_batch_nb",
           "station_pv_pole_batch_nb",
           "lon_lat_radius_table", "lon_lat_radius", "wrap_deg",
           "rsw_basis", "rsw_deviation", "FrameTable"]
