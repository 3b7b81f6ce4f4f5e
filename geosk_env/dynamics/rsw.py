"""The RSW (radial, along-track, cross-track) basis of a state: the one implementation used everywhere.

Ikenaga et al. 2017 eq. 1: R̂ = r/|r|, Ŵ = r × v/|r × v|, Ŝ = Ŵ × R̂. Rows R̂, Ŝ, Ŵ form the matrix B with
u_rsw = B · u_eme2000 and u_eme2000 = Bᵀ · u_rsw. The thrust direction (``forces.py``), the observation and
GPS-noise frames (``observe.py``) and the station deviations (``station.py``) all call :func:`rsw_axes_nb`.
"""
from __future__ import annotations

import math

import numba
import numpy as np


@numba.njit(cache=True, inline="always")
def rsw_axes_nb(r, v):
    """(R̂x, R̂y, R̂z, Ŝx, Ŝy, Ŝz, Ŵx, Ŵy, Ŵz) of the state (r, v) (3-vectors, EME2000 or any inertial frame).

    Returned as scalars so that the propagator's right-hand side needs no scratch array.
    """
    rn = math.sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2])
    rx, ry, rz = r[0] / rn, r[1] / rn, r[2] / rn
    wx = r[1] * v[2] - r[2] * v[1]
    wy = r[2] * v[0] - r[0] * v[2]
    wz = r[0] * v[1] - r[1] * v[0]
    wn = math.sqrt(wx * wx + wy * wy + wz * wz)
    wx, wy, wz = wx / wn, wy / wn, wz / wn
    sx = wy * rz - wz * ry
    sy = wz * rx - wx * rz
    sz = wx * ry - wy * rx
    return rx, ry, rz, sx, sy, sz, wx, wy, wz


@numba.njit(cache=True)
def rsw_rows_nb(r, v, out):
    """Rows R̂, Ŝ, Ŵ of the RSW frame of (r, v) into ``out`` (3, 3)."""
    rx, ry, rz, sx, sy, sz, wx, wy, wz = rsw_axes_nb(r, v)
    out[0, 0], out[0, 1], out[0, 2] = rx, ry, rz
    out[1, 0], out[1, 1], out[1, 2] = sx, sy, sz
    out[2, 0], out[2, 1], out[2, 2] = wx, wy, wz


@numba.njit(cache=True)
def _rsw_rows_batch_nb(r, v, out):
    for k in range(r.shape[0]):
        rsw_rows_nb(r[k], v[k], out[k])


def rsw_basis(r, v) -> np.ndarray:
    """Rows R̂, Ŝ, Ŵ of the RSW frame of (r, v); shapes (..., 3) → (..., 3, 3); u_rsw = basis @ u."""
    r = np.asarray(r, dtype=float)
    v = np.asarray(v, dtype=float)
    if r.shape[-1:] != (3,) or v.shape[-1:] != (3,):
        raise ValueError(f"rsw_basis needs 3-vectors, got shapes {r.shape} and {v.shape}")
    r, v = np.broadcast_arrays(r, v)
    shape = r.shape[:-1]
    rf = np.ascontiguousarray(r.reshape(-1, 3))
    vf = np.ascontiguousarray(v.reshape(-1, 3))
    out = np.empty((rf.shape[0], 3, 3))
    _rsw_rows_batch_nb(rf, vf, out)
    return out.reshape(shape + (3, 3))
