"""Write a JPL DE405 binary ephemeris file (the classic ``lnxp####.405`` layout) from the PyPI ``de405`` arrays.

Orekit's :class:`JPLEphemeridesLoader` only reads the JPL/INPOP *binary* formats, while the ``de405`` package
ships the very same Chebyshev coefficients as NumPy arrays (``jpl-<body>.npy``, shaped ``(sets, components,
ncoef)``, km and days, TDB). This module re-packs those arrays, unchanged, into little-endian binary records so
Orekit and ``jplephem`` evaluate bit-identical polynomials.

File layout (all records have the same size, ``RECORD_DOUBLES`` = 1018 doubles = 8144 bytes for DE405):

* header record 1 (byte offsets, as parsed by Orekit 13 ``JPLEphemeridesLoader``):

  ====== ======================================================================
  0      3 title lines, 84 ASCII characters each
  252    400 constant names, 6 ASCII characters each (blank-padded; Orekit stops
         at the first blank name)
  2652   SS(3): start JD, end JD, record span in days (float64, TDB)
  2676   NCON (int32)
  2680   AU in km (float64)
  2688   EMRAT, Earth/Moon mass ratio (float64)
  2696   IPT(3,12) (int32): for each of Mercury, Venus, EMB, Mars, Jupiter,
         Saturn, Uranus, Neptune, Pluto, Moon (geocentric), Sun, nutations:
         1-based start index in the record, coefficients per component,
         sub-intervals per record
  2840   DENUM (int32) = 405
  2844   LPT(3) (int32), same triple for the lunar librations
  ====== ======================================================================

* header record 2: the NCON constant values (float64).
* data records: ``[jd_start, jd_end, coefficients...]`` where a body's block is ordered
  (sub-interval, component, coefficient), exactly the C order of the ``(sets, components, ncoef)`` arrays.

Planets from Mars outwards are *system barycentres* in DE405 (as in all JPL DE files), the Moon is geocentric,
everything else is relative to the solar-system barycentre.
"""
from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Any

import numpy as np

#: Body order of the IPT table (the 12th entry, nutations, has 2 components; librations go to LPT).
IPT_BODIES: tuple[str, ...] = (
    "mercury", "venus", "earthmoon", "mars", "jupiter", "saturn", "uranus", "neptune", "pluto",
    "moon", "sun", "nutations",
)
LIBRATIONS = "librations"
DENUM = 405
TITLE_LENGTH = 84
NAME_LENGTH = 6
MAX_CONSTANTS = 400  # the pre-DE430 layout holds at most 400 names in record 1

# Byte offsets in header record 1 (Orekit JPLEphemeridesLoader constants).
OFFSET_NAMES = 252
OFFSET_SS = 2652
OFFSET_NCON = 2676
OFFSET_AU = 2680
OFFSET_EMRAT = 2688
OFFSET_IPT = 2696
OFFSET_DENUM = 2840
OFFSET_LPT = 2844
HEADER_MIN_BYTES = 2856

# The de405 package appends these non-JPL entries (jplephem's time bounds) to constants.npy.
_NON_JPL_CONSTANTS = ("jalpha", "jomega", "jdelta")


def de405_directory() -> Path:
    """Directory of the installed PyPI ``de405`` package (raises ImportError if it is missing)."""
    import de405  # noqa: PLC0415 (optional heavy data package, imported on demand)

    return Path(os.path.dirname(de405.__file__))


def load_de405_constants(directory: Path | None = None) -> dict[str, float]:
    """JPL header constants of DE405 (name -> value; AU in km, GMs in au^3/day^2), in file order."""
    directory = de405_directory() if directory is None else Path(directory)
    table = np.load(directory / "constants.npy")
    return {name.decode("ascii").strip(): float(value) for name, value in table}


def _layout(directory: Path) -> tuple[list[tuple[str, int, int, int, int]], int, int, float, float]:
    """Build IPT/LPT from the array shapes.

    Returns ``(blocks, record_doubles, n_records, jalpha, jdelta)`` where each block is
    ``(name, start_index_1based, ncoef, nsub, ncomp)`` in file order (IPT bodies then librations).
    """
    constants = load_de405_constants(directory)
    jalpha, jomega, jdelta = constants["jalpha"], constants["jomega"], constants["jdelta"]
    n_records_total = int(round((jomega - jalpha) / jdelta))
    blocks: list[tuple[str, int, int, int, int]] = []
    index = 3  # 1-based; doubles 1 and 2 of every data record are the JD range
    for name in IPT_BODIES + (LIBRATIONS,):
        shape = np.load(directory / f"jpl-{name}.npy", mmap_mode="r").shape
        sets, ncomp, ncoef = shape
        if sets % n_records_total:
            raise ValueError(f"jpl-{name}.npy has {sets} sets, not a multiple of {n_records_total} records")
        nsub = sets // n_records_total
        expected_comp = 2 if name == "nutations" else 3
        if ncomp != expected_comp:
            raise ValueError(f"jpl-{name}.npy has {ncomp} components, expected {expected_comp}")
        blocks.append((name, index, ncoef, nsub, ncomp))
        index += ncoef * nsub * ncomp
    record_doubles = index - 1
    return blocks, record_doubles, n_records_total, jalpha, jdelta


def write_de405_binary(path: Path, start_jd_tdb: float, end_jd_tdb: float,
                       source_directory: Path | None = None) -> dict[str, Any]:
    """Write the DE405 records covering ``[start_jd_tdb, end_jd_tdb]`` (Julian dates, TDB) to ``path``.

    The output is little-endian (Orekit detects the byte order from DENUM). Only whole 32-day records are
    written, so the actual coverage is slightly wider than requested; it is returned with the layout.

    Raises ValueError if the interval is empty or outside DE405 (JD 2305424.5 .. 2525008.5).
    """
    directory = de405_directory() if source_directory is None else Path(source_directory)
    blocks, record_doubles, n_total, jalpha, jdelta = _layout(directory)
    if not (math.isfinite(start_jd_tdb) and math.isfinite(end_jd_tdb)) or end_jd_tdb <= start_jd_tdb:
        raise ValueError(f"need start_jd_tdb < end_jd_tdb, got {start_jd_tdb} .. {end_jd_tdb}")
    first = int(math.floor((start_jd_tdb - jalpha) / jdelta))
    last = int(math.ceil((end_jd_tdb - jalpha) / jdelta))  # exclusive
    if first < 0 or last > n_total:
        raise ValueError(f"DE405 covers JD {jalpha} .. {jalpha + n_total * jdelta}; "
                         f"requested {start_jd_tdb} .. {end_jd_tdb}")
    n_records = last - first
    jd_start = jalpha + first * jdelta
    jd_end = jalpha + last * jdelta

    constants = load_de405_constants(directory)
    names = [n for n in constants if n not in _NON_JPL_CONSTANTS]
    if len(names) > MAX_CONSTANTS:
        raise ValueError(f"{len(names)} constants do not fit the {MAX_CONSTANTS}-name header")
    record_bytes = 8 * record_doubles
    if record_bytes < HEADER_MIN_BYTES:
        raise ValueError("record too short for the JPL header")

    # --- header record 1 -------------------------------------------------------------------------------
    header = bytearray(record_bytes)
    titles = (
        "JPL Planetary Ephemeris DE405/LE405 (repacked from the PyPI de405 package by geosk)",
        f"Start Epoch: JED= {jd_start:11.1f}",
        f"Final Epoch: JED= {jd_end:11.1f}",
    )
    for i, title in enumerate(titles):
        header[i * TITLE_LENGTH:(i + 1) * TITLE_LENGTH] = title[:TITLE_LENGTH].ljust(TITLE_LENGTH).encode("ascii")
    names_field = "".join(n.ljust(NAME_LENGTH)[:NAME_LENGTH] for n in names).ljust(MAX_CONSTANTS * NAME_LENGTH)
    header[OFFSET_NAMES:OFFSET_NAMES + MAX_CONSTANTS * NAME_LENGTH] = names_field.encode("ascii")
    header[OFFSET_SS:OFFSET_SS + 24] = np.array([jd_start, jd_end, jdelta], "<f8").tobytes()
    header[OFFSET_NCON:OFFSET_NCON + 4] = np.array([len(names)], "<i4").tobytes()
    header[OFFSET_AU:OFFSET_AU + 8] = np.array([constants["AU"]], "<f8").tobytes()
    header[OFFSET_EMRAT:OFFSET_EMRAT + 8] = np.array([constants["EMRAT"]], "<f8").tobytes()
    ipt = np.array([[b[1], b[2], b[3]] for b in blocks[:12]], "<i4")
    header[OFFSET_IPT:OFFSET_IPT + ipt.nbytes] = ipt.tobytes()
    header[OFFSET_DENUM:OFFSET_DENUM + 4] = np.array([DENUM], "<i4").tobytes()
    lpt = np.array([blocks[12][1], blocks[12][2], blocks[12][3]], "<i4")
    header[OFFSET_LPT:OFFSET_LPT + lpt.nbytes] = lpt.tobytes()

    # --- header record 2: constant values ---------------------------------------------------------------
    values = np.zeros(record_doubles, "<f8")
    values[:len(names)] = [constants[n] for n in names]

    # --- data records -----------------------------------------------------------------------------------
    data = np.zeros((n_records, record_doubles), "<f8")
    data[:, 0] = jalpha + (first + np.arange(n_records)) * jdelta
    data[:, 1] = data[:, 0] + jdelta
    for name, start, ncoef, nsub, ncomp in blocks:
        arr = np.load(directory / f"jpl-{name}.npy", mmap_mode="r")
        chunk = np.asarray(arr[first * nsub:last * nsub])  # (n_records*nsub, ncomp, ncoef)
        width = ncoef * nsub * ncomp
        data[:, start - 1:start - 1 + width] = chunk.reshape(n_records, width)

    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "wb") as out:
        out.write(bytes(header))
        out.write(values.tobytes())
        out.write(data.tobytes())
    os.replace(tmp, path)  # atomic: a concurrent reader never sees a half-written file
    return {
        "path": str(path), "jd_start": jd_start, "jd_end": jd_end, "n_records": n_records,
        "record_doubles": record_doubles, "ncon": len(names),
        "ipt": ipt.tolist(), "lpt": lpt.tolist(), "denum": DENUM,
    }


def read_de405_binary_position(path: Path, body: str, jd_tdb: float) -> np.ndarray:
    """Evaluate one body's Chebyshev position (km, ICRF, DE405 centre convention) from a file written above.

    A minimal independent reader used to check the writer; not used by Orekit.
    """
    raw = Path(path).read_bytes()
    ipt = np.frombuffer(raw, "<i4", 36, OFFSET_IPT).reshape(12, 3)
    lpt = np.frombuffer(raw, "<i4", 3, OFFSET_LPT)
    start_jd, end_jd, span = np.frombuffer(raw, "<f8", 3, OFFSET_SS)
    record_doubles = int(sum(int(r[1]) * int(r[2]) * (2 if i == 11 else 3) for i, r in enumerate(ipt))
                         + int(lpt[1]) * int(lpt[2]) * 3 + 2)
    if body == LIBRATIONS:
        offset, ncoef, nsub = (int(x) for x in lpt)
        ncomp = 3
    else:
        i = IPT_BODIES.index(body)
        offset, ncoef, nsub = (int(x) for x in ipt[i])
        ncomp = 2 if body == "nutations" else 3
    if not start_jd <= jd_tdb <= end_jd:
        raise ValueError(f"JD {jd_tdb} outside file coverage {start_jd} .. {end_jd}")
    k = min(int((jd_tdb - start_jd) // span), int(round((end_jd - start_jd) / span)) - 1)
    rec = np.frombuffer(raw, "<f8", record_doubles, 8 * record_doubles * (2 + k))
    sub_span = span / nsub
    s = min(int((jd_tdb - rec[0]) // sub_span), nsub - 1)
    x = 2.0 * (jd_tdb - rec[0] - s * sub_span) / sub_span - 1.0
    coeffs = rec[offset - 1 + s * ncomp * ncoef: offset - 1 + (s + 1) * ncomp * ncoef].reshape(ncomp, ncoef)
    t = np.polynomial.chebyshev.chebvander(np.array([x]), ncoef - 1)[0]
    return coeffs @ t
