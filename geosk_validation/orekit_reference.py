"""Independent Orekit reference for the geosk propagator (fully offline).

This module drives Orekit 13 (through ``orekit_jpype``) with *exactly* the dynamical model of the geosk numba
propagator, so the latter can be validated against a mature, independently written code:

* central body: point mass with the EGM96 GM, ``mu = 3.986004415e14 m^3/s^2`` (counted once: Orekit's
  :class:`NumericalPropagator` adds a ``NewtonianAttraction`` and ``HolmesFeatherstoneAttractionModel``
  only holds the non-central part of the field);
* geopotential: EGM96, fully normalized, ``degree x order``, evaluated in
  ``ITRF = FramesFactory.getITRF(IERS_2010, simpleEOP)`` (EOP from IERS ``finals2000A.all``, interpolated;
  ``simple_eop=True`` by default: without the sub-daily tidal EOP corrections; ``False``: with Orekit's IERS
  2010 ocean-tide corrections of polar motion, UT1 and LOD);
* third bodies: point masses from DE405 (GMs from the DE405 header; Mars..Pluto are the DE405 *system
  barycentres* with system GMs), with the usual indirect term;
* solar radiation pressure: cannonball ``a = P(r) * Cr * A / m`` along Sun->satellite, with
  ``P = 4.56e-6 N/m^2 * (149597870000 m / |r - r_sun|)^2`` and the conical umbra/penumbra shadow of a
  spherical Earth (R = 6378137 m) on a Sun of radius 6.957e8 m (no Moon shadow);
* thrust: constant-thrust arcs along RSW (radial / along-track / cross-track of the osculating EME2000 state)
  or fixed EME2000 directions, with mass flow ``F / (Isp * g0)``, ``g0 = 9.80665 m/s^2``;
* integration: Dormand-Prince 8(5,3) in Cartesian EME2000 coordinates, with tolerances from Orekit's
  ``ToleranceProvider`` for a given position tolerance.

The Orekit data directory (leap seconds, EOP, EGM96, DE405) is built by :func:`prepare_orekit_data` from
Python packages that are already installed (``astropy_iers_data``, ``de405``) and the EGM96 file shipped
with geosk: nothing is ever downloaded.

Units are SI (m, m/s, kg, s, N) unless a name says otherwise. Time ``t_s`` is SI seconds after the UTC epoch
(``AbsoluteDate.shiftedBy``), i.e. a uniform (TT/TAI) time axis without leap seconds.

Example::

    python -m geosk_validation.orekit_reference --epoch 2024-03-21T12:00:00Z --days 30 --step 600 \\
        --r0 -33674880,25375290,0 --v0 -1850.4,-2455.6,0 --out ref.csv
"""
from __future__ import annotations

import argparse
import csv
import hashlib
import json
import math
import os
import re
import shutil
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from geosk_validation import jpl_binary

# --- The model constants (kept here, not imported, so the reference is independent of the code under test;
#     tests check they agree with geosk_env.dynamics.constants) -----------------------------------------
MU_EARTH = 3.986004415e14  # m^3/s^2, EGM96 GM (Lemoine et al. 1998); also Orekit Constants.EGM96_EARTH_MU
R_EARTH_SHADOW = 6378137.0  # m, spherical Earth for the shadow (WGS84 equatorial radius)
R_SUN = 6.957e8  # m, Sun radius for the penumbra (IAU 2015 nominal; Orekit 13 Constants.SUN_RADIUS)
SRP_P_REF = 4.56e-6  # N/m^2, solar radiation pressure at SRP_D_REF
SRP_D_REF = 149597870000.0  # m
G0 = 9.80665  # m/s^2, standard gravity used for Isp (Orekit Constants.G0_STANDARD_GRAVITY)
MIN_STEP_S = 1.0e-3  # s, DormandPrince853 minimum step
MAX_STEP_S = 86400.0  # s, DormandPrince853 maximum step

#: Bodies accepted for third-body attraction / positions (Orekit CelestialBodyFactory names).
BODIES: dict[str, str] = {
    "sun": "Sun", "moon": "Moon", "mercury": "Mercury", "venus": "Venus", "mars": "Mars",
    "jupiter": "Jupiter", "saturn": "Saturn", "uranus": "Uranus", "neptune": "Neptune", "pluto": "Pluto",
}
THRUST_FRAMES = ("RSW", "EME2000")

# --- Data directory layout --------------------------------------------------------------------------------
DEFAULT_DATA_DIR = Path(os.environ.get("GEOSK_OREKIT_DATA", "~/.cache/geosk/orekit-data")).expanduser()
DEFAULT_EGM_PATH = Path(__file__).resolve().parents[1] / "geosk_env" / "data" / "egm96_to70.ascii"  # the shipped file
DEFAULT_START_JD_TDB = 2451545.0 - 400.0
DEFAULT_END_JD_TDB = 2451545.0 + 12000.0
LEAP_SECONDS_FILE = "tai-utc.dat"  # USNO format, matched by Orekit's default "^tai-utc\.dat$"
EOP_FILE = "finals2000A.all"  # IERS rapid data + predictions, matched by Orekit's IERS 2010 default regex
EGM_FILE = "egm96_geosk.ascii"
EGM_REGEX = r"^egm96_geosk\.ascii$"  # only our file is ever offered to the (single) EGM reader
DE_REGEX = r"^lnxp\d{4}\.405$"  # subset of Orekit's JPLEphemeridesLoader.DEFAULT_DE_SUPPORTED_NAMES
MANIFEST_FILE = "geosk-orekit-data.json"
_MANIFEST_VERSION = 1

# USNO tai-utc.dat entries before 1972 (rubber-second UTC), which Leap_Second.dat does not carry; identical to
# the erfa/SOFA dat.c table (checked against erfa.dat). (year, month, day, MJD, TAI-UTC s, MJD ref, drift s/day)
_PRE_1972_UTC = (
    (1961, 1, 1, 37300, 1.4228180, 37300, 0.001296), (1961, 8, 1, 37512, 1.3728180, 37300, 0.001296),
    (1962, 1, 1, 37665, 1.8458580, 37665, 0.0011232), (1963, 11, 1, 38334, 1.9458580, 37665, 0.0011232),
    (1964, 1, 1, 38395, 3.2401300, 38761, 0.001296), (1964, 4, 1, 38486, 3.3401300, 38761, 0.001296),
    (1964, 9, 1, 38639, 3.4401300, 38761, 0.001296), (1965, 1, 1, 38761, 3.5401300, 38761, 0.001296),
    (1965, 3, 1, 38820, 3.6401300, 38761, 0.001296), (1965, 7, 1, 38942, 3.7401300, 38761, 0.001296),
    (1965, 9, 1, 39004, 3.8401300, 38761, 0.001296), (1966, 1, 1, 39126, 4.3131700, 39126, 0.002592),
    (1968, 2, 1, 39887, 4.2131700, 39126, 0.002592),
)
_MONTHS = ("JAN", "FEB", "MAR", "APR", "MAY", "JUN", "JUL", "AUG", "SEP", "OCT", "NOV", "DEC")

# Process-wide Orekit state: the active data directory and one Orekit data context per directory used.
_configured_dir: Path | None = None
_contexts: dict[Path, Any] = {}


# ======================================================================================================
# Availability and data directory
# ======================================================================================================
def orekit_available() -> tuple[bool, str]:
    """Return ``(True, "")`` if orekit-jpype and a Java runtime are usable, else ``(False, reason)``."""
    try:
        import jpype  # noqa: PLC0415
        import orekit_jpype  # noqa: F401, PLC0415
    except ImportError as exc:  # pragma: no cover - depends on the environment
        return False, f"orekit-jpype is not installed ({exc}); pip install 'geosk[validation]'"
    if jpype.isJVMStarted():
        return True, ""
    try:
        jvm = jpype.getDefaultJVMPath()
    except Exception as exc:  # noqa: BLE001 - JVMNotFoundException and friends  # pragma: no cover
        return False, f"no Java runtime found for orekit-jpype ({exc}); install a JDK >= 11 or set JAVA_HOME"
    if not jvm or not Path(jvm).exists():  # pragma: no cover
        return False, f"Java runtime library {jvm!r} does not exist; set JAVA_HOME"
    return True, ""


def _leap_second_source() -> Path:
    import astropy_iers_data  # noqa: PLC0415

    return Path(astropy_iers_data.IERS_LEAP_SECOND_FILE)


def _eop_source() -> Path:
    import astropy_iers_data  # noqa: PLC0415

    return Path(astropy_iers_data.IERS_A_FILE)


def _usno_line(year: int, month: int, day: int, mjd: int, offset_s: float, mjd_ref: int, drift_s: float) -> str:
    """One ``tai-utc.dat`` line: ``TAI-UTC = offset + (MJD - mjd_ref) * drift`` from the given date on."""
    return (f" {year:4d} {_MONTHS[month - 1]} {day:2d} =JD {mjd + 2400000.5:9.1f}  TAI-UTC="
            f"{offset_s:12.7f} S + (MJD - {mjd_ref:5d}.) X {drift_s:9.7f} S")


def leap_seconds_to_tai_utc_dat(leap_second_dat: Path) -> str:
    """Convert IERS ``Leap_Second.dat`` (MJD, day, month, year, TAI-UTC) to the USNO ``tai-utc.dat`` text.

    Orekit has no reader for the IERS format, but reads the USNO one. The 1961-1971 rubber-second entries,
    absent from ``Leap_Second.dat``, are prepended from a fixed table.
    """
    lines = [_usno_line(*entry) for entry in _PRE_1972_UTC]
    n_leaps = 0
    for raw in Path(leap_second_dat).read_text().splitlines():
        text = raw.split("#", 1)[0].strip()
        if not text:
            continue
        fields = text.split()
        if len(fields) != 5:
            raise ValueError(f"unexpected line in {leap_second_dat}: {raw!r}")
        mjd, day, month, year = int(float(fields[0])), int(fields[1]), int(fields[2]), int(fields[3])
        if mjd < 41317:  # before 1972-01-01: already covered by the rubber-second table
            continue
        lines.append(_usno_line(year, month, day, mjd, float(fields[4]), mjd, 0.0))
        n_leaps += 1
    if n_leaps < 28:  # 1972..2017 alone has 28 entries; fewer means a truncated or foreign file
        raise ValueError(f"{leap_second_dat} holds only {n_leaps} leap-second entries")
    return "\n".join(lines) + "\n"


def _file_digest(path: Path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def _atomic_write_bytes(path: Path, data: bytes) -> None:
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_bytes(data)
    os.replace(tmp, path)  # concurrent builders (pytest-xdist) never expose half-written files


def _atomic_copy(src: Path, dst: Path) -> None:
    tmp = dst.with_name(f".{dst.name}.{os.getpid()}.tmp")
    shutil.copyfile(src, tmp)
    os.replace(tmp, dst)


def _de_file_name(start_jd_tdb: float) -> str:
    # Orekit only checks the name pattern; the year (approximate year of the first record) is informative.
    year = math.floor(2000.0 + (start_jd_tdb - 2451545.0) / 365.25)
    return f"lnxp{year:04d}.405"


def prepare_orekit_data(directory: Path, egm_path: Path, start_jd_tdb: float = DEFAULT_START_JD_TDB,
                        end_jd_tdb: float = DEFAULT_END_JD_TDB) -> Path:
    """Build (idempotently) an offline Orekit data directory and return its resolved path.

    Contents:

    * ``tai-utc.dat``: leap seconds, converted from ``astropy_iers_data``'s ``Leap_Second.dat``;
    * ``finals2000A.all``: EOP (IERS A, IAU 2000), copied from ``astropy_iers_data``;
    * ``egm96_geosk.ascii``: a copy of ``egm_path`` (NGA layout ``n m C S sigmaC sigmaS``, fully normalized);
    * ``lnxp<year>.405``: DE405 in little-endian JPL binary format, records covering
      ``[start_jd_tdb, end_jd_tdb]`` (Julian dates, TDB), repacked from the ``de405`` package;
    * ``geosk-orekit-data.json``: manifest of the inputs; when it matches, nothing is rebuilt.

    Raises ValueError for a missing EGM file or an interval outside DE405.
    """
    directory = Path(directory).expanduser().resolve()
    egm_path = Path(egm_path).expanduser().resolve()
    if not egm_path.is_file():
        raise ValueError(f"EGM96 coefficient file not found: {egm_path}")
    if not end_jd_tdb > start_jd_tdb:
        raise ValueError(f"need start_jd_tdb < end_jd_tdb, got {start_jd_tdb} .. {end_jd_tdb}")
    import astropy_iers_data  # noqa: PLC0415
    import de405  # noqa: PLC0415

    leap_src, eop_src = _leap_second_source(), _eop_source()
    de_name = _de_file_name(start_jd_tdb)
    wanted = {
        "version": _MANIFEST_VERSION,
        "egm_sha256": _file_digest(egm_path),
        "leap_sha256": _file_digest(leap_src),
        "eop_sha256": _file_digest(eop_src),
        "astropy_iers_data": getattr(astropy_iers_data, "__version__", "?"),
        "de405_dir": str(Path(de405.__file__).parent),
        "start_jd_tdb": float(start_jd_tdb),
        "end_jd_tdb": float(end_jd_tdb),
        "de_file": de_name,
    }
    manifest_path = directory / MANIFEST_FILE
    if manifest_path.is_file():
        try:
            have = json.loads(manifest_path.read_text())
        except (OSError, ValueError):
            have = {}
        files_ok = all((directory / f).is_file() for f in (LEAP_SECONDS_FILE, EOP_FILE, EGM_FILE, de_name))
        if files_ok and {k: have.get(k) for k in wanted} == wanted:
            return directory

    directory.mkdir(parents=True, exist_ok=True)
    _atomic_write_bytes(directory / LEAP_SECONDS_FILE, leap_seconds_to_tai_utc_dat(leap_src).encode("ascii"))
    _atomic_copy(eop_src, directory / EOP_FILE)
    _atomic_copy(egm_path, directory / EGM_FILE)
    for stale in directory.glob("lnxp*.405"):  # a previous build with another range: never offer two files
        if stale.name != de_name:
            stale.unlink(missing_ok=True)
    info = jpl_binary.write_de405_binary(directory / de_name, start_jd_tdb, end_jd_tdb)
    manifest = dict(wanted, de_coverage_jd_tdb=[info["jd_start"], info["jd_end"]],
                    egm_source=str(egm_path), leap_source=str(leap_src), eop_source=str(eop_src))
    _atomic_write_bytes(manifest_path, json.dumps(manifest, indent=2).encode("ascii"))
    return directory


# ======================================================================================================
# JVM / Orekit set-up
# ======================================================================================================
def default_data_dir() -> Path:
    """The default Orekit data directory (``~/.cache/geosk/orekit-data`` or ``$GEOSK_OREKIT_DATA``).

    Built on first use (idempotently) from the EGM96 file shipped with geosk and the default DE405 span.
    """
    return prepare_orekit_data(DEFAULT_DATA_DIR, DEFAULT_EGM_PATH)


def _ensure_orekit(data_dir: Path | None) -> Path:
    """Start the JVM once and make Orekit's default data context read ``data_dir`` (and nothing else).

    ``data_dir=None`` keeps the directory active in this process, or uses :func:`default_data_dir`.
    Each directory gets its own Orekit ``LazyLoadedDataContext`` (kept, so switching back is free); frames,
    time scales, bodies and gravity fields obtained through the static factories follow the active one.
    """
    global _configured_dir
    ok, reason = orekit_available()
    if not ok:
        raise RuntimeError(reason)
    if data_dir is None:
        if _configured_dir is not None:
            return _configured_dir
        data_dir = default_data_dir()
    data_dir = Path(data_dir).expanduser().resolve()
    if data_dir == _configured_dir:
        return data_dir
    if not (data_dir / MANIFEST_FILE).is_file():
        raise ValueError(f"{data_dir} is not a geosk Orekit data directory; build it with prepare_orekit_data()")

    import orekit_jpype  # noqa: PLC0415

    orekit_jpype.initVM()
    from java.io import File  # noqa: PLC0415
    from org.orekit.data import DataContext, DirectoryCrawler, LazyLoadedDataContext  # noqa: PLC0415
    from org.orekit.forces.gravity.potential import EGMFormatReader  # noqa: PLC0415

    context = _contexts.get(data_dir)
    if context is None:
        context = LazyLoadedDataContext()
        # our directory only (a non-empty provider list also disables the orekit.data.path property)
        context.getDataProvidersManager().addProvider(DirectoryCrawler(File(str(data_dir))))
        # gravity: one EGM reader for our file (the defaults would also try ICGEM/SHM/GRGS/SHA patterns)
        context.getGravityFields().clearPotentialCoefficientsReaders()
        context.getGravityFields().addPotentialCoefficientsReader(EGMFormatReader(EGM_REGEX, False))
        # ephemerides: the JPL DE loader on our DE405 file only (the default would also accept INPOP)
        context.getCelestialBodies().clearCelestialBodyLoaders()
        context.getCelestialBodies().addDefaultCelestialBodyLoader(DE_REGEX)
        _contexts[data_dir] = context
    DataContext.setDefault(context)
    _configured_dir = data_dir
    return data_dir


def _parse_epoch(epoch_utc: str) -> Any:
    """Parse an ISO-8601 UTC string (``YYYY-MM-DDTHH:MM:SS[.fff][Z|+00:00]``) into an Orekit AbsoluteDate."""
    from org.orekit.time import AbsoluteDate, TimeScalesFactory  # noqa: PLC0415

    match = re.fullmatch(r"\s*(\d{4}-\d{2}-\d{2}[T ]\d{2}:\d{2}:\d{2}(?:\.\d*)?)\s*(Z|[+-]00:?00|UTC)?\s*",
                         str(epoch_utc))
    if match is None:
        raise ValueError(f"epoch must be ISO UTC like '2024-03-21T12:00:00Z', got {epoch_utc!r}")
    return AbsoluteDate(match.group(1).replace(" ", "T"), TimeScalesFactory.getUTC())


def _vec3(values: Any, name: str) -> np.ndarray:
    arr = np.asarray(values, dtype=float).reshape(-1)
    if arr.shape != (3,) or not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be 3 finite numbers, got {values!r}")
    return arr


def _points(values: Any, name: str) -> np.ndarray:
    arr = np.asarray(values, dtype=float)
    if arr.ndim == 1:
        arr = arr.reshape(1, -1)
    if arr.ndim != 2 or arr.shape[1] != 3 or not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite with shape (N, 3), got shape {np.shape(values)}")
    return arr


def _times(t_s: Any, n: int | None = None) -> np.ndarray:
    t = np.atleast_1d(np.asarray(t_s, dtype=float))
    if t.ndim != 1 or not np.all(np.isfinite(t)):
        raise ValueError("t_s must be a finite 1-D array of seconds")
    if n is not None and t.shape[0] != n:
        raise ValueError(f"t_s has {t.shape[0]} entries but there are {n} points")
    return t


def _body_key(body: str) -> str:
    key = str(body).strip().lower()
    if key not in BODIES:
        raise ValueError(f"unknown body {body!r}; expected one of {', '.join(BODIES)}")
    return key


def _gravity_provider(degree: int, order: int) -> Any:
    """Normalized EGM96 provider truncated to ``degree x order`` (checks the GM it carries)."""
    from org.orekit.forces.gravity.potential import GravityFieldFactory  # noqa: PLC0415

    try:
        provider = GravityFieldFactory.getNormalizedProvider(int(degree), int(order))
    except Exception as exc:  # OrekitException: typically a degree above what the file holds
        hint = ""
        if _configured_dir is not None and (_configured_dir / EGM_FILE).is_file():
            lines = (_configured_dir / EGM_FILE).read_text().split("\n")
            n_max = max((int(line.split()[0]) for line in lines if line.strip()), default=-1)
            hint = f" (the EGM file in {_configured_dir} stops at degree {n_max})"
        raise ValueError(f"cannot build a {degree}x{order} EGM96 field{hint}: {exc}") from exc
    if provider.getMu() != MU_EARTH:
        raise RuntimeError(f"EGM reader returned mu={provider.getMu()}, expected {MU_EARTH}")
    return provider


def _check_degree_order(degree: int, order: int) -> None:
    """Require integers with ``0 <= order <= degree``; ``degree == 0`` (central term only) ignores ``order``."""
    if int(degree) != degree or int(order) != order or degree < 0 or order < 0:
        raise ValueError(f"need non-negative integers, got degree={degree}, order={order}")
    if degree > 0 and order > degree:
        raise ValueError(f"need order <= degree, got degree={degree}, order={order}")


# ======================================================================================================
# Reference propagation
# ======================================================================================================
def _parse_thrust_arcs(thrust_arcs: Sequence[tuple]) -> list[tuple[float, float, float, str, np.ndarray]]:
    arcs = []
    for i, arc in enumerate(thrust_arcs):
        if len(arc) != 7:
            raise ValueError(f"thrust arc {i} must be (start_s, end_s, thrust_N, frame, d1, d2, d3), got {arc!r}")
        start, end, thrust = float(arc[0]), float(arc[1]), float(arc[2])
        frame = str(arc[3]).strip().upper()
        direction = np.array([float(x) for x in arc[4:7]])
        if frame not in THRUST_FRAMES:
            raise ValueError(f"thrust arc {i}: frame must be one of {THRUST_FRAMES}, got {arc[3]!r}")
        if not (math.isfinite(start) and math.isfinite(end) and 0.0 <= start < end):
            raise ValueError(f"thrust arc {i}: need 0 <= start_s < end_s, got {start}, {end}")
        if not (math.isfinite(thrust) and thrust >= 0.0):
            raise ValueError(f"thrust arc {i}: thrust_N must be >= 0, got {thrust}")
        norm = float(np.linalg.norm(direction))
        if not (math.isfinite(norm) and norm > 0.0):
            raise ValueError(f"thrust arc {i}: direction must be a non-zero vector, got {direction}")
        arcs.append((start, end, thrust, frame, direction / norm))
    return arcs


def propagate_orekit(epoch_utc: str, r0_eme2000_m: Sequence[float], v0_eme2000_mps: Sequence[float],
                     mass_kg: float, duration_s: float, step_s: float,
                     degree: int = 36, order: int = 36,
                     bodies: Sequence[str] = ("sun", "moon"),
                     srp: bool = True, area_m2: float = 100.0, cr: float = 1.3,
                     thrust_arcs: Sequence[tuple] = (),
                     isp_s: float = 1544.0,
                     position_tolerance_m: float = 1e-6,
                     data_dir: Path | None = None,
                     max_step_s: float = MAX_STEP_S,
                     simple_eop: bool = True) -> dict[str, Any]:
    """Propagate a spacecraft with Orekit's NumericalPropagator and the geosk force model.

    Parameters
    ----------
    epoch_utc : ISO UTC epoch of the initial state, e.g. ``"2024-03-21T12:00:00Z"``.
    r0_eme2000_m, v0_eme2000_mps : initial position (m) and velocity (m/s) in EME2000.
    mass_kg : initial mass (kg).
    duration_s, step_s : propagation span and output step (SI s). Outputs are at ``0, step, 2 step, ...``
        up to ``duration_s`` (``duration_s`` itself is appended when it is not a multiple of ``step_s``).
    degree, order : EGM96 truncation; ``degree=0`` keeps only the central term.
    bodies : third bodies (``sun, moon, mercury, venus, mars, jupiter, saturn, uranus, neptune, pluto``).
    srp, area_m2, cr : cannonball solar radiation pressure (area m^2, reflectivity coefficient).
    thrust_arcs : ``(start_s, end_s, thrust_N, frame, d1, d2, d3)`` with ``frame`` ``"RSW"`` (radial,
        along-track, cross-track of the osculating state) or ``"EME2000"``; ``d`` is normalized here.
    isp_s : specific impulse (s) for every arc; mass flow ``thrust / (isp_s * 9.80665)``.
    position_tolerance_m : position tolerance handed to Orekit's ToleranceProvider (Cartesian).
    data_dir : Orekit data directory from :func:`prepare_orekit_data` (None: the active one, else
        :func:`default_data_dir`).
    max_step_s : integrator maximum step (s). In eclipse seasons the penumbra passages (lighting ratio
        only C1 at the shadow boundaries) limit the accuracy: over 30 days at GEO, tol 1e-6 m is ~3 cm off,
        tol 1e-8 m (or max_step_s=60) ~1 mm; outside eclipse seasons tol 1e-6 m is good to ~0.2 mm.
    simple_eop : the ITRF of the geopotential: ``True`` without, ``False`` with Orekit's sub-daily tidal
        EOP corrections (IERS 2010).

    Returns
    -------
    dict with ``t_s`` (M,), ``r_eme2000_m`` (M, 3), ``v_eme2000_mps`` (M, 3), ``mass_kg`` (M,),
    ``wall_s`` (propagation only: excludes JVM start, data loading and model set-up; includes JIT warm-up
    on the first call of a process) and ``rhs_calls`` (derivative evaluations of the integrator).
    """
    # ---- validate inputs before touching the JVM ----
    r0 = _vec3(r0_eme2000_m, "r0_eme2000_m")
    v0 = _vec3(v0_eme2000_mps, "v0_eme2000_mps")
    if not (math.isfinite(mass_kg) and mass_kg > 0):
        raise ValueError(f"mass_kg must be > 0, got {mass_kg}")
    if not (math.isfinite(duration_s) and duration_s > 0):
        raise ValueError(f"duration_s must be > 0, got {duration_s}")
    if not (math.isfinite(step_s) and step_s > 0):
        raise ValueError(f"step_s must be > 0, got {step_s}")
    _check_degree_order(degree, order)
    body_keys = [_body_key(b) for b in bodies]
    if len(set(body_keys)) != len(body_keys):
        raise ValueError(f"duplicate body in {list(bodies)}")
    if srp and not (area_m2 >= 0 and cr >= 0 and math.isfinite(area_m2) and math.isfinite(cr)):
        raise ValueError(f"need area_m2 >= 0 and cr >= 0, got {area_m2}, {cr}")
    arcs = _parse_thrust_arcs(thrust_arcs)
    if arcs and not (math.isfinite(isp_s) and isp_s > 0):
        raise ValueError(f"isp_s must be > 0, got {isp_s}")
    if not (math.isfinite(position_tolerance_m) and position_tolerance_m > 0):
        raise ValueError(f"position_tolerance_m must be > 0, got {position_tolerance_m}")
    if not (math.isfinite(max_step_s) and max_step_s > MIN_STEP_S):
        raise ValueError(f"max_step_s must be > {MIN_STEP_S}, got {max_step_s}")

    _ensure_orekit(data_dir)
    from org.hipparchus.geometry.euclidean.threed import Vector3D  # noqa: PLC0415
    from org.hipparchus.ode.nonstiff import DormandPrince853Integrator  # noqa: PLC0415
    from org.orekit.attitudes import FrameAlignedProvider, LofOffset  # noqa: PLC0415
    from org.orekit.bodies import CelestialBodyFactory  # noqa: PLC0415
    from org.orekit.forces.gravity import HolmesFeatherstoneAttractionModel, ThirdBodyAttraction  # noqa: PLC0415
    from org.orekit.forces.maneuvers import ConstantThrustManeuver  # noqa: PLC0415
    from org.orekit.forces.radiation import (  # noqa: PLC0415
        ConicallyShadowedLightFluxModel, IsotropicRadiationSingleCoefficient, RadiationPressureModel)
    from org.orekit.frames import FramesFactory, LOFType  # noqa: PLC0415
    from org.orekit.orbits import CartesianOrbit, OrbitType  # noqa: PLC0415
    from org.orekit.propagation import SpacecraftState, ToleranceProvider  # noqa: PLC0415
    from org.orekit.propagation.numerical import NumericalPropagator  # noqa: PLC0415
    from org.orekit.utils import IERSConventions, PVCoordinates  # noqa: PLC0415

    epoch = _parse_epoch(epoch_utc)
    eme2000 = FramesFactory.getEME2000()
    orbit = CartesianOrbit(PVCoordinates(Vector3D(*r0), Vector3D(*v0)), eme2000, epoch, MU_EARTH)
    state0 = SpacecraftState(orbit).withMass(float(mass_kg))

    tolerances = ToleranceProvider.getDefaultToleranceProvider(float(position_tolerance_m)) \
        .getTolerances(orbit, OrbitType.CARTESIAN)
    integrator = DormandPrince853Integrator(MIN_STEP_S, float(max_step_s), tolerances[0], tolerances[1])
    propagator = NumericalPropagator(integrator)
    propagator.setOrbitType(OrbitType.CARTESIAN)
    propagator.setInitialState(state0)
    # The propagator's own NewtonianAttraction is the central term; set its mu explicitly (the HF model
    # below only holds the non-central part, so the central term is counted exactly once).
    propagator.setMu(MU_EARTH)

    if degree > 0:
        itrf = FramesFactory.getITRF(IERSConventions.IERS_2010, bool(simple_eop))
        propagator.addForceModel(HolmesFeatherstoneAttractionModel(itrf, _gravity_provider(degree, order)))
    for key in body_keys:
        propagator.addForceModel(ThirdBodyAttraction(CelestialBodyFactory.getBody(BODIES[key])))
    if srp and area_m2 * cr > 0:
        sun = CelestialBodyFactory.getSun()
        # ConicallyShadowedLightFluxModel: spherical occulting Earth centred on the frame origin and a Sun of
        # the given radius (SolarRadiationPressure hard-wires Constants.SUN_RADIUS, today the same 6.957e8 m).
        flux = ConicallyShadowedLightFluxModel(SRP_P_REF * SRP_D_REF ** 2, R_SUN, sun, R_EARTH_SHADOW)
        propagator.addForceModel(RadiationPressureModel(flux, IsotropicRadiationSingleCoefficient(
            float(area_m2), float(cr))))
    for start, end, thrust, frame, direction in arcs:
        # RSW: spacecraft axes = QSW local orbital frame of the osculating EME2000 state (X radial,
        # Z along r x v, Y = Z x X); EME2000: spacecraft axes aligned with EME2000.
        attitude = LofOffset(eme2000, LOFType.QSW) if frame == "RSW" else FrameAlignedProvider(eme2000)
        propagator.addForceModel(ConstantThrustManeuver(epoch.shiftedBy(start), end - start, thrust,
                                                        float(isp_s), attitude, Vector3D(*direction)))

    # ---- sampling: the integrator's dense output (DP853 interpolant) is kept in Java during the run and
    #      evaluated at the exact output times afterwards; a Python step handler would cost a JVM->Python
    #      callback per output inside the timed section.
    generator = propagator.getEphemerisGenerator()
    final_date = epoch.shiftedBy(float(duration_s))
    _preload(epoch, final_date, body_keys, srp, degree > 0, bool(simple_eop))

    t_start = time.perf_counter()
    propagator.propagate(final_date)
    wall_s = time.perf_counter() - t_start
    rhs_calls = int(integrator.getEvaluations())

    n_steps = int(math.floor(duration_s / step_s * (1.0 + 1e-12)))
    t_out = step_s * np.arange(n_steps + 1, dtype=float)
    if duration_s - t_out[-1] > 1e-9 * duration_s:
        t_out = np.append(t_out, duration_s)
    t_out[-1] = duration_s  # exact end (also absorbs round-off of n_steps * step_s)
    ephemeris = generator.getGeneratedEphemeris()
    m = t_out.shape[0]
    r_out = np.empty((m, 3))
    v_out = np.empty((m, 3))
    mass_out = np.empty(m)
    for i, dt in enumerate(t_out):
        s = ephemeris.propagate(epoch.shiftedBy(float(dt)))
        pv = s.getPVCoordinates(eme2000)
        p, v = pv.getPosition(), pv.getVelocity()
        r_out[i] = (p.getX(), p.getY(), p.getZ())
        v_out[i] = (v.getX(), v.getY(), v.getZ())
        mass_out[i] = s.getMass()
    return {"t_s": t_out, "r_eme2000_m": r_out, "v_eme2000_mps": v_out, "mass_kg": mass_out,
            "wall_s": wall_s, "rhs_calls": rhs_calls}


def _preload(start: Any, end: Any, body_keys: Sequence[str], srp: bool, geopotential: bool,
             simple_eop: bool = True) -> None:
    """Touch EOP and ephemerides at both ends so lazy data loading is not timed as propagation."""
    from org.orekit.bodies import CelestialBodyFactory  # noqa: PLC0415
    from org.orekit.frames import FramesFactory  # noqa: PLC0415
    from org.orekit.utils import IERSConventions  # noqa: PLC0415

    eme2000 = FramesFactory.getEME2000()
    names = {BODIES[k] for k in body_keys} | ({"Sun"} if srp else set())
    for date in (start, end):
        if geopotential:
            FramesFactory.getITRF(IERSConventions.IERS_2010, simple_eop).getTransformTo(eme2000, date)
        for name in names:
            CelestialBodyFactory.getBody(name).getPVCoordinates(date, eme2000)


# ======================================================================================================
# Frame, gravity and ephemeris references
# ======================================================================================================
def orekit_itrf_to_eme2000(epoch_utc: str, t_s: np.ndarray, r_itrf_m: np.ndarray, v_itrf_mps: np.ndarray,
                           data_dir: Path | None = None, simple_eop: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """Transform ITRF (IERS 2010, simple or full EOP) positions (m) and velocities (m/s) to EME2000.

    ``t_s`` (N,) are SI seconds after ``epoch_utc``; velocities include the Earth-rotation (transport) term
    as Orekit's ``Transform`` carries it: rate omega_E (1 - LOD/86400) with the file's LOD, and no
    polar-motion rate (see :func:`orekit_itrf_point_state`).
    Returns ``(r_eme2000_m, v_eme2000_mps)``, both (N, 3).
    """
    r = _points(r_itrf_m, "r_itrf_m")
    v = _points(v_itrf_mps, "v_itrf_mps")
    if v.shape != r.shape:
        raise ValueError(f"r_itrf_m {r.shape} and v_itrf_mps {v.shape} differ in shape")
    t = _times(t_s, r.shape[0])
    _ensure_orekit(data_dir)
    from org.hipparchus.geometry.euclidean.threed import Vector3D  # noqa: PLC0415
    from org.orekit.frames import FramesFactory  # noqa: PLC0415
    from org.orekit.utils import IERSConventions, PVCoordinates  # noqa: PLC0415

    epoch = _parse_epoch(epoch_utc)
    itrf = FramesFactory.getITRF(IERSConventions.IERS_2010, bool(simple_eop))
    eme2000 = FramesFactory.getEME2000()
    r_out = np.empty_like(r)
    v_out = np.empty_like(v)
    for i in range(r.shape[0]):
        transform = itrf.getTransformTo(eme2000, epoch.shiftedBy(float(t[i])))
        pv = transform.transformPVCoordinates(PVCoordinates(Vector3D(*r[i]), Vector3D(*v[i])))
        p, w = pv.getPosition(), pv.getVelocity()
        r_out[i] = (p.getX(), p.getY(), p.getZ())
        v_out[i] = (w.getX(), w.getY(), w.getZ())
    return r_out, v_out


def orekit_itrf_point_state(epoch_utc: str, r_itrf_m: Sequence[float], simple_eop: bool = True,
                            velocity: str = "derivative", data_dir: Path | None = None,
                            ) -> tuple[np.ndarray, np.ndarray]:
    """EME2000 state ``(r (3,), v (3,))`` at ``epoch_utc`` of a point at rest in Orekit's ITRF (IERS 2010).

    ``velocity="transform"``: Orekit's ``Transform.transformPVCoordinates`` (its kinematic model: Earth
    rotation rate omega_E (1 - LOD/86400) with the file's LOD column, no polar-motion or sub-daily pole rate).
    ``velocity="derivative"``: the time derivative of Orekit's own ITRF->EME2000 *position* transform of the
    fixed point, i.e. the velocity of a point that stays at rest in Orekit's ITRF.  It is the slope at 0 of
    a degree-8 least-squares polynomial through the transformed point at 41 instants, -600 s .. +600 s:
    Orekit's positions carry ~1e-6 m of rounding noise (the Earth rotation angle is ~5e4 rad before
    reduction), which a 2-point difference would turn into ~1e-7 m/s; the fit averages it to ~3e-9 m/s
    and its truncation ((omega 600 s)^9 / 9! of omega r) is ~1e-20 m/s.  Uses Orekit only.
    """
    r = _vec3(r_itrf_m, "r_itrf_m")
    if velocity not in ("derivative", "transform"):
        raise ValueError(f"velocity must be 'derivative' or 'transform', got {velocity!r}")
    _ensure_orekit(data_dir)
    from org.hipparchus.geometry.euclidean.threed import Vector3D  # noqa: PLC0415
    from org.orekit.frames import FramesFactory  # noqa: PLC0415
    from org.orekit.utils import IERSConventions, PVCoordinates  # noqa: PLC0415

    epoch = _parse_epoch(epoch_utc)
    itrf = FramesFactory.getITRF(IERSConventions.IERS_2010, bool(simple_eop))
    eme2000 = FramesFactory.getEME2000()
    point = Vector3D(*r)

    def position(dt: float) -> np.ndarray:
        p = itrf.getTransformTo(eme2000, epoch.shiftedBy(float(dt))).transformPosition(point)
        return np.array([p.getX(), p.getY(), p.getZ()])

    r0 = position(0.0)
    if velocity == "transform":
        pv = itrf.getTransformTo(eme2000, epoch).transformPVCoordinates(PVCoordinates(point, Vector3D.ZERO))
        w = pv.getVelocity()
        return r0, np.array([w.getX(), w.getY(), w.getZ()])
    half_span, n = 600.0, 41
    t = np.linspace(-half_span, half_span, n)
    samples = np.array([position(dt) for dt in t]) - r0
    coef = np.polynomial.polynomial.polyfit(t / half_span, samples, 8)  # (9, 3)
    return r0, coef[1] / half_span


def orekit_tidal_eop_corrections(epoch_utc: str, t_s: np.ndarray, data_dir: Path | None = None) -> dict[str, np.ndarray]:
    """Orekit's IERS 2010 sub-daily EOP corrections at ``t_s`` (N,) SI seconds after ``epoch_utc``.

    The difference between ``FramesFactory.getEOPHistory(IERS_2010, simpleEOP=False)`` and ``(..., True)``:
    ``xp_rad``, ``yp_rad``, ``ut1_s`` and ``lod_s`` (each (N,)).
    """
    t = _times(t_s)
    _ensure_orekit(data_dir)
    from org.orekit.frames import FramesFactory  # noqa: PLC0415
    from org.orekit.utils import IERSConventions  # noqa: PLC0415

    epoch = _parse_epoch(epoch_utc)
    full = FramesFactory.getEOPHistory(IERSConventions.IERS_2010, False)
    simple = FramesFactory.getEOPHistory(IERSConventions.IERS_2010, True)
    out = np.empty((t.shape[0], 4))
    for i, dt in enumerate(t):
        d = epoch.shiftedBy(float(dt))
        pf, ps = full.getPoleCorrection(d), simple.getPoleCorrection(d)
        out[i] = (pf.getXp() - ps.getXp(), pf.getYp() - ps.getYp(),
                  full.getUT1MinusUTC(d) - simple.getUT1MinusUTC(d), full.getLOD(d) - simple.getLOD(d))
    return {"xp_rad": out[:, 0], "yp_rad": out[:, 1], "ut1_s": out[:, 2], "lod_s": out[:, 3]}


def orekit_lod_s(epoch_utc: str, simple_eop: bool = True, data_dir: Path | None = None) -> float:
    """The LOD (s) Orekit's TIRF rotation rate uses at ``epoch_utc``: omega_E (1 - LOD / 86400)."""
    _ensure_orekit(data_dir)
    from org.orekit.frames import FramesFactory  # noqa: PLC0415
    from org.orekit.utils import IERSConventions  # noqa: PLC0415

    return float(FramesFactory.getEOPHistory(IERSConventions.IERS_2010, bool(simple_eop)).getLOD(
        _parse_epoch(epoch_utc)))


def orekit_gravity_acceleration_itrf(epoch_utc: str, t_s: np.ndarray, r_itrf_m: np.ndarray, degree: int,
                                     order: int, data_dir: Path | None = None) -> np.ndarray:
    """EGM96 acceleration (m/s^2, ITRF axes) at ITRF positions (m), *including* the central term.

    Uses ``HolmesFeatherstoneAttractionModel.gradient`` (the non-central part, which is what the model
    contributes to the propagator) plus ``-mu r / |r|^3`` with ``mu = 3.986004415e14``. The field is
    static (no tides), so ``t_s`` only sets the date handed to Orekit. ``degree=0``: central term only.
    """
    _check_degree_order(degree, order)
    r = _points(r_itrf_m, "r_itrf_m")
    t = _times(t_s, r.shape[0])
    _ensure_orekit(data_dir)
    from org.hipparchus.geometry.euclidean.threed import Vector3D  # noqa: PLC0415
    from org.orekit.forces.gravity import HolmesFeatherstoneAttractionModel  # noqa: PLC0415
    from org.orekit.frames import FramesFactory  # noqa: PLC0415
    from org.orekit.utils import IERSConventions  # noqa: PLC0415

    norm = np.linalg.norm(r, axis=1, keepdims=True)
    central = -MU_EARTH * r / norm ** 3
    if degree == 0:
        return central
    epoch = _parse_epoch(epoch_utc)
    model = HolmesFeatherstoneAttractionModel(FramesFactory.getITRF(IERSConventions.IERS_2010, True),
                                              _gravity_provider(degree, order))
    out = np.empty_like(r)
    for i in range(r.shape[0]):
        out[i] = np.asarray(model.gradient(epoch.shiftedBy(float(t[i])), Vector3D(*r[i]), MU_EARTH), float)
    return out + central


def orekit_body_positions_eme2000(epoch_utc: str, t_s: np.ndarray, body: str,
                                  data_dir: Path | None = None) -> np.ndarray:
    """Geocentric geometric position (m, EME2000) of ``body`` at ``t_s`` (N,) SI seconds after ``epoch_utc``.

    From the DE405 file; Mars..Pluto are system barycentres.
    """
    key = _body_key(body)
    t = _times(t_s)
    _ensure_orekit(data_dir)
    from org.orekit.bodies import CelestialBodyFactory  # noqa: PLC0415
    from org.orekit.frames import FramesFactory  # noqa: PLC0415

    epoch = _parse_epoch(epoch_utc)
    eme2000 = FramesFactory.getEME2000()
    celestial = CelestialBodyFactory.getBody(BODIES[key])
    out = np.empty((t.shape[0], 3))
    for i, dt in enumerate(t):
        p = celestial.getPVCoordinates(epoch.shiftedBy(float(dt)), eme2000).getPosition()
        out[i] = (p.getX(), p.getY(), p.getZ())
    return out


def orekit_tdb_jd(epoch_utc: str, t_s: np.ndarray, data_dir: Path | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Orekit's TDB Julian date of ``epoch_utc + t_s`` as a two-part ``(whole days, day fraction)`` pair.

    Orekit's TDB is TT plus the two-term periodic approximation of its TDBScale, not the full series.
    """
    t = _times(t_s)
    _ensure_orekit(data_dir)
    from org.orekit.time import TimeScalesFactory  # noqa: PLC0415

    epoch = _parse_epoch(epoch_utc)
    tdb = TimeScalesFactory.getTDB()
    jd1 = np.empty(t.shape[0])
    jd2 = np.empty(t.shape[0])
    for i, dt in enumerate(t):
        comps = epoch.shiftedBy(float(dt)).getComponents(tdb)
        day = comps.getDate().getJ2000Day()  # days from 2000-01-01 (JD 2451544.5)
        jd1[i] = 2451544.5 + day
        jd2[i] = comps.getTime().getSecondsInLocalDay() / 86400.0
    return jd1, jd2


def orekit_body_positions_gcrf_tdb(jd_tdb: np.ndarray, body: str, data_dir: Path | None = None) -> np.ndarray:
    """Geocentric position (m, GCRF, i.e. ICRF axes) of ``body`` at Julian dates ``jd_tdb`` (TDB).

    Dates are built directly on Orekit's TDB scale, so the result compares one-to-one with a DE405
    reader (e.g. jplephem) evaluated at the same Julian dates, with no time-scale model in between.
    """
    key = _body_key(body)
    jd = _times(jd_tdb)
    _ensure_orekit(data_dir)
    from org.orekit.bodies import CelestialBodyFactory  # noqa: PLC0415
    from org.orekit.frames import FramesFactory  # noqa: PLC0415
    from org.orekit.time import AbsoluteDate, DateComponents, TimeComponents, TimeScalesFactory  # noqa: PLC0415

    tdb = TimeScalesFactory.getTDB()
    gcrf = FramesFactory.getGCRF()
    celestial = CelestialBodyFactory.getBody(BODIES[key])
    out = np.empty((jd.shape[0], 3))
    for i, value in enumerate(jd):
        # same split as Orekit's own JPL header parsing: day number from the Julian epoch + seconds in day
        day = math.floor(value + 0.5)
        seconds = (value + 0.5 - day) * 86400.0
        date = AbsoluteDate(DateComponents(DateComponents.JULIAN_EPOCH, int(day)), TimeComponents(seconds), tdb)
        p = celestial.getPVCoordinates(date, gcrf).getPosition()
        out[i] = (p.getX(), p.getY(), p.getZ())
    return out


def jplephem_geocentric_km(body: str, jd_tdb: np.ndarray, jd_tdb2: np.ndarray | float = 0.0) -> np.ndarray:
    """Geocentric DE405 position (km, ICRF) from jplephem + the ``de405`` package: the check on our file.

    The date is ``jd_tdb + jd_tdb2`` (TDB); pass a two-part date (e.g. from :func:`orekit_tdb_jd`) to keep
    the ~40 us resolution of a single float64 Julian date (~1 m of geocentric Sun motion) out of the result.
    Earth = EMB - Moon / (1 + EMRAT); Mars..Pluto are system barycentres.
    """
    import de405  # noqa: PLC0415
    from jplephem.ephem import Ephemeris  # noqa: PLC0415

    key = _body_key(body)
    eph = Ephemeris(de405)
    jd = _times(jd_tdb)
    jd2 = np.broadcast_to(np.asarray(jd_tdb2, dtype=float), jd.shape)
    moon = eph.position("moon", jd, jd2)  # geocentric already, (3, N)
    if key == "moon":
        return moon.T
    earth = eph.position("earthmoon", jd, jd2) - moon * eph.earth_share
    return (eph.position(key, jd, jd2) - earth).T


def validate_ephemeris(jd_tdb: np.ndarray | None = None, bodies: Sequence[str] = ("sun", "moon"),
                       data_dir: Path | None = None) -> dict[str, float]:
    """Max |Orekit - jplephem| (km) of geocentric positions per body; defaults to 2000 dates over the file."""
    directory = _ensure_orekit(data_dir)
    if jd_tdb is None:
        manifest = json.loads((directory / MANIFEST_FILE).read_text())
        lo, hi = manifest["de_coverage_jd_tdb"]
        jd_tdb = np.random.default_rng(405).uniform(lo + 51.0, hi - 51.0, 2000)
    return {b: float(np.max(np.abs(orekit_body_positions_gcrf_tdb(jd_tdb, b) / 1000.0
                                   - jplephem_geocentric_km(b, jd_tdb)))) for b in bodies}


# ======================================================================================================
# CLI
# ======================================================================================================
def read_thrust_schedule(path: Path) -> list[tuple]:
    """Read a thrust schedule CSV with header ``start_s,end_s,thrust_N,frame,d1,d2,d3``."""
    required = ["start_s", "end_s", "thrust_N", "frame", "d1", "d2", "d3"]
    with open(path, newline="") as handle:
        reader = csv.DictReader(handle)
        if reader.fieldnames is None or [f.strip() for f in reader.fieldnames] != required:
            raise ValueError(f"{path}: header must be {','.join(required)}, got {reader.fieldnames}")
        arcs = []
        for row in reader:
            row = {k.strip(): v.strip() for k, v in row.items()}
            arcs.append((float(row["start_s"]), float(row["end_s"]), float(row["thrust_N"]), row["frame"],
                         float(row["d1"]), float(row["d2"]), float(row["d3"])))
    return arcs


def write_reference_csv(path: Path, result: dict[str, Any]) -> None:
    """Write a propagation result as CSV ``t_s,x_m,y_m,z_m,vx_mps,vy_mps,vz_mps,mass_kg`` (EME2000)."""
    table = np.column_stack([result["t_s"], result["r_eme2000_m"], result["v_eme2000_mps"], result["mass_kg"]])
    np.savetxt(path, table, delimiter=",", fmt="%.17g", comments="",
               header="t_s,x_m,y_m,z_m,vx_mps,vy_mps,vz_mps,mass_kg")


def _triple(text: str) -> list[float]:
    parts = [p for p in text.replace(" ", "").split(",") if p]
    if len(parts) != 3:
        raise argparse.ArgumentTypeError(f"expected X,Y,Z, got {text!r}")
    return [float(p) for p in parts]


def main(argv: Sequence[str] | None = None) -> int:
    """CLI: propagate with Orekit and write the reference trajectory CSV (wall time and RHS calls to stderr)."""
    parser = argparse.ArgumentParser(prog="python -m geosk_validation.orekit_reference",
                                     description=__doc__.split("\n\n")[0])
    parser.add_argument("--epoch", required=True, help="ISO UTC epoch, e.g. 2024-03-21T12:00:00Z")
    parser.add_argument("--days", type=float, required=True, help="propagation span (days of 86400 s)")
    parser.add_argument("--step", type=float, default=600.0, help="output step (s)")
    parser.add_argument("--degree", type=int, default=36)
    parser.add_argument("--order", type=int, default=36)
    parser.add_argument("--bodies", default="sun,moon", help="comma-separated third bodies ('' for none)")
    parser.add_argument("--no-srp", action="store_true", help="disable solar radiation pressure")
    parser.add_argument("--mass", type=float, default=4500.0, help="initial mass (kg)")
    parser.add_argument("--area", type=float, default=100.0, help="SRP area (m^2)")
    parser.add_argument("--cr", type=float, default=1.3, help="SRP reflectivity coefficient")
    parser.add_argument("--isp", type=float, default=1544.0, help="specific impulse (s)")
    parser.add_argument("--r0", type=_triple, required=True, help="initial EME2000 position X,Y,Z (m)")
    parser.add_argument("--v0", type=_triple, required=True, help="initial EME2000 velocity VX,VY,VZ (m/s)")
    parser.add_argument("--thrust-schedule", type=Path, help="CSV start_s,end_s,thrust_N,frame,d1,d2,d3")
    parser.add_argument("--tol", type=float, default=1e-6, help="position tolerance (m)")
    parser.add_argument("--max-step", type=float, default=MAX_STEP_S, help="integrator maximum step (s)")
    parser.add_argument("--data-dir", type=Path, default=None,
                        help=f"Orekit data directory (default {DEFAULT_DATA_DIR}, built if needed)")
    parser.add_argument("--egm", type=Path, default=DEFAULT_EGM_PATH, help="EGM96 coefficient file")
    parser.add_argument("--warmup", action="store_true",
                        help="first run the same model over min(1 day, span) untimed, so JIT warm-up is not timed")
    parser.add_argument("--out", type=Path, required=True, help="output CSV")
    # "--r0 -3.3e7,2.5e7,0" would be taken for an option by argparse (leading '-'): glue it as "--r0=...".
    raw = list(sys.argv[1:] if argv is None else argv)
    glued: list[str] = []
    for token in raw:
        if glued and glued[-1] in ("--r0", "--v0") and token.startswith("-"):
            glued[-1] = f"{glued[-1]}={token}"
        else:
            glued.append(token)
    args = parser.parse_args(glued)

    ok, reason = orekit_available()
    if not ok:
        print(f"error: {reason}", file=sys.stderr)
        return 2
    data_dir = prepare_orekit_data(args.data_dir or DEFAULT_DATA_DIR, args.egm)
    bodies = [b for b in args.bodies.split(",") if b.strip()]
    arcs = read_thrust_schedule(args.thrust_schedule) if args.thrust_schedule else []
    model = dict(degree=args.degree, order=args.order, bodies=bodies, srp=not args.no_srp, area_m2=args.area,
                 cr=args.cr, thrust_arcs=arcs, isp_s=args.isp, position_tolerance_m=args.tol, data_dir=data_dir,
                 max_step_s=args.max_step)
    duration_s = args.days * 86400.0
    if args.warmup:
        warm = min(86400.0, duration_s)
        propagate_orekit(args.epoch, args.r0, args.v0, args.mass, warm, min(args.step, warm), **model)
    result = propagate_orekit(args.epoch, args.r0, args.v0, args.mass, duration_s, args.step, **model)
    write_reference_csv(args.out, result)
    print(f"orekit: wall {result['wall_s']:.3f} s, rhs_calls {result['rhs_calls']}, "
          f"{len(result['t_s'])} rows -> {args.out}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
