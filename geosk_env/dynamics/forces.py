"""Force units other than the geopotential: third bodies, solar radiation pressure, low thrust.

Each unit is a small compiled function over arrays (``*_nb``) that writes an acceleration in EME2000; the
propagator's right-hand side (``kernel.py``) composes the units that the configuration switches on.
"""
from __future__ import annotations

import math

import numba

from .rsw import rsw_axes_nb


@numba.njit(cache=True)
def third_body_accel_nb(r_sat, r_body, gm_body, out_acc):
    """Third-body perturbation [m/s²] on a geocentric satellite, without cancellation.

    Battin (1999), *An Introduction to the Mathematics and Methods of Astrodynamics*, Sec. 8.4, eq. (8.61):
    with d = r − s and q = r·(r − 2s)/(s·s),  a = −μ/|d|³ (r + f(q) s),  f(q) = q(3 + 3q + q²)/(1 + (1 + q)^{3/2}).
    This equals μ[(s − r)/|s − r|³ − s/|s|³] but keeps full precision when |r| ≪ |s|.
    """
    dx = r_sat[0] - r_body[0]
    dy = r_sat[1] - r_body[1]
    dz = r_sat[2] - r_body[2]
    ss = r_body[0] * r_body[0] + r_body[1] * r_body[1] + r_body[2] * r_body[2]
    q = (r_sat[0] * (r_sat[0] - 2.0 * r_body[0]) + r_sat[1] * (r_sat[1] - 2.0 * r_body[1])
         + r_sat[2] * (r_sat[2] - 2.0 * r_body[2])) / ss
    fq = q * (3.0 + 3.0 * q + q * q) / (1.0 + (1.0 + q) * math.sqrt(1.0 + q))  # sqrt: pow() is ~5× slower
    d2 = dx * dx + dy * dy + dz * dz
    k = -gm_body / (d2 * math.sqrt(d2))
    out_acc[0] += k * (r_sat[0] + fq * r_body[0])
    out_acc[1] += k * (r_sat[1] + fq * r_body[1])
    out_acc[2] += k * (r_sat[2] + fq * r_body[2])


@numba.njit(cache=True)
def lighting_ratio_conical_nb(r_sat, r_sun, r_occulting, r_sun_radius):
    """Fraction of the solar disk visible from ``r_sat`` past a spherical occulting body at the origin.

    Conical umbra/penumbra model: apparent radii of the Sun and the occulting body seen from the satellite
    and their angular separation; in penumbra the visible fraction is one minus the overlap of two disks
    (Montenbruck & Gill 2000, Sec. 3.4.2, eqs. 3.85–3.87 in the small-angle planar form; the same expressions
    as Orekit's ``AbstractRadiationForceModel``/``ConicallyShadowedLightFluxModel``).
    """
    sx = r_sun[0] - r_sat[0]
    sy = r_sun[1] - r_sat[1]
    sz = r_sun[2] - r_sat[2]
    proj = -(sx * r_sat[0] + sy * r_sat[1] + sz * r_sat[2])  # (sun − sat)·(0 − sat)
    if proj <= 0.0:
        # the occulting body's centre is 90° or more from the Sun: no overlap is possible (its apparent
        # radius is < 90°), full light; this skips the trigonometry on the sunlit half of the orbit
        return 1.0
    d_sun = math.sqrt(sx * sx + sy * sy + sz * sz)
    d_occ = math.sqrt(r_sat[0] * r_sat[0] + r_sat[1] * r_sat[1] + r_sat[2] * r_sat[2])
    cos_sep = proj / (d_sun * d_occ)
    cos_sep = min(1.0, max(-1.0, cos_sep))
    sep = math.acos(cos_sep)  # angle between the Sun and the occulting body's centre, seen from the satellite
    a_occ = math.asin(min(1.0, r_occulting / d_occ))
    a_sun = math.asin(min(1.0, r_sun_radius / d_sun))
    if sep - a_occ + a_sun <= 1.0e-10:
        return 0.0  # umbra
    if sep - a_occ - a_sun >= -1.0e-10:
        return 1.0  # full light
    # penumbra (or annular): area of the solar disk hidden by the occulting disk
    s2 = sep * sep
    aS2 = a_sun * a_sun
    aE2 = a_occ * a_occ
    alpha1 = (s2 - (aE2 - aS2)) / (2.0 * sep)
    alpha2 = (s2 + (aE2 - aS2)) / (2.0 * sep)
    almost1 = 1.0 - 1.0e-16
    x1 = min(almost1, max(-almost1, alpha1 / a_sun))
    x2 = min(almost1, max(-almost1, alpha2 / a_occ))
    p1 = aS2 * math.acos(x1) - alpha1 * math.sqrt(max(0.0, aS2 - alpha1 * alpha1))
    p2 = aE2 * math.acos(x2) - alpha2 * math.sqrt(max(0.0, aE2 - alpha2 * alpha2))
    return 1.0 - (p1 + p2) / (math.pi * aS2)


@numba.njit(cache=True)
def srp_accel_nb(r_sat, r_sun, mass, cr_area, p_ref_dref2, r_occulting, r_sun_radius, shadow, out_acc):
    """Cannonball solar radiation pressure [m/s²] along Sun → satellite; returns the lighting ratio used.

    a = ν P_ref (D_ref/|r − r_sun|)² C_r A/m û, û = (r − r_sun)/|r − r_sun| (Montenbruck & Gill 2000, eq. 3.75),
    with the flux scaled by the true satellite–Sun distance; ν from the conical shadow when ``shadow``.
    """
    ux = r_sat[0] - r_sun[0]
    uy = r_sat[1] - r_sun[1]
    uz = r_sat[2] - r_sun[2]
    d2 = ux * ux + uy * uy + uz * uz
    nu = 1.0
    if shadow:
        nu = lighting_ratio_conical_nb(r_sat, r_sun, r_occulting, r_sun_radius)
        if nu == 0.0:
            return 0.0
    k = nu * p_ref_dref2 * cr_area / (mass * d2 * math.sqrt(d2))
    out_acc[0] += k * ux
    out_acc[1] += k * uy
    out_acc[2] += k * uz
    return nu


FRAME_RSW = 0
FRAME_EME2000 = 1


@numba.njit(cache=True)
def thrust_direction_eme2000_nb(r, v, frame, d1, d2, d3, out_dir):
    """Unit thrust direction in EME2000 from components (d1, d2, d3) in ``frame`` (already normalized).

    RSW (Ikenaga et al. 2017 eq. 1, :func:`rsw.rsw_axes_nb`) of the instantaneous osculating state.
    """
    if frame == FRAME_EME2000:
        out_dir[0] = d1
        out_dir[1] = d2
        out_dir[2] = d3
        return
    rx, ry, rz, sx, sy, sz, wx, wy, wz = rsw_axes_nb(r, v)
    out_dir[0] = d1 * rx + d2 * sx + d3 * wx
    out_dir[1] = d1 * ry + d2 * sy + d3 * wy
    out_dir[2] = d1 * rz + d2 * sz + d3 * wz


@numba.njit(cache=True)
def shadow_boundaries_nb(r_sat, r_sun, r_occulting, r_sun_radius):
    """(g_penumbra, g_umbra) = (sep − a_occ − a_sun, sep − a_occ + a_sun) [rad]: zero at the contacts.

    g_penumbra < 0 inside the penumbra cone, g_umbra < 0 inside the umbra (same angles as
    :func:`lighting_ratio_conical_nb`); their zeros are where the SRP acceleration has a kink.
    """
    sx = r_sun[0] - r_sat[0]
    sy = r_sun[1] - r_sat[1]
    sz = r_sun[2] - r_sat[2]
    d_sun = math.sqrt(sx * sx + sy * sy + sz * sz)
    d_occ = math.sqrt(r_sat[0] * r_sat[0] + r_sat[1] * r_sat[1] + r_sat[2] * r_sat[2])
    cos_sep = -(sx * r_sat[0] + sy * r_sat[1] + sz * r_sat[2]) / (d_sun * d_occ)
    sep = math.acos(min(1.0, max(-1.0, cos_sep)))
    a_occ = math.asin(min(1.0, r_occulting / d_occ))
    a_sun = math.asin(min(1.0, r_sun_radius / d_sun))
    return sep - a_occ - a_sun, sep - a_occ + a_sun
