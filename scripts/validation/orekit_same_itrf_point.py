"""Same ITRF point, same trajectory: the propagate CLI vs Orekit started from the same point at rest in ITRF.

    python scripts/validation/orekit_same_itrf_point.py [--epoch 2024-03-21T12:00:00Z] [--lons 143,-115] [--days 30]

For each station longitude (latitude 0, radius 42 165.75 km) and each geosk EOP mode, runs
``python -m geosk_env.propagate --target-lon LON --eop MODE`` (full Table 1 model) and Orekit 13 (IERS 2010
ITRF with simple EOP for geosk 'simple', with Orekit's full EOP -- ocean tides -- for geosk 'ocean_tides' and
'full'), Orekit started from the point's EME2000 state with either velocity:

* ``derivative``: the time derivative of Orekit's own ITRF->EME2000 transform of the point (a point that
  stays at rest in Orekit's ITRF), from ``orekit_reference.orekit_itrf_point_state``;
* ``transform``: Orekit's ``Transform.transformPVCoordinates`` (no polar-motion rate; rotation rate from the
  file's LOD column).

Prints the initial position and velocity differences and the maximum position difference over the span.
Orekit runs at a 1e-6 m tolerance with a 300 s maximum step (see docs/validation.md). Needs Java + orekit-jpype.
"""
from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))  # geosk_validation: the checkout's test oracles

from geosk_env import propagate as cli  # noqa: E402
from geosk_env.dynamics.station import StationPoint  # noqa: E402
from geosk_validation import orekit_reference as ore  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--epoch", default="2024-03-21T12:00:00Z")
    p.add_argument("--lons", default="143,-115", help="comma-separated east longitudes, deg")
    p.add_argument("--days", type=float, default=30.0)
    p.add_argument("--step", type=float, default=3600.0, help="output step, s")
    args = p.parse_args(argv)
    ok, reason = ore.orekit_available()
    if not ok:
        print(f"error: {reason}", file=sys.stderr)
        return 2
    lons = [float(x) for x in args.lons.split(",")]
    tmp = Path(tempfile.mkdtemp(prefix="geosk-same-itrf-"))
    print("lon_deg  geosk_eop    orekit_eop  start       |dr0| m   |dv0| m/s  max|dr| m")
    for lon in lons:
        ours = {}
        for mode in ("simple", "ocean_tides", "full"):
            out = tmp / f"{lon}_{mode}.csv"
            rc = cli.main(["--epoch", args.epoch, "--days", str(args.days), "--step", str(args.step),
                           "--target-lon", str(lon), "--eop", mode, "--out", str(out)])
            if rc != 0:
                return rc
            ours[mode] = np.loadtxt(out, delimiter=",", skiprows=1)
        r_itrf = StationPoint(longitude_deg=lon).r_itrf_m
        for simple in (True, False):
            for start in ("derivative", "transform"):
                r0, v0 = ore.orekit_itrf_point_state(args.epoch, r_itrf, simple, start)
                ref = ore.propagate_orekit(args.epoch, r0, v0, 4500.0, args.days * 86400.0, args.step,
                                           bodies=list(ore.BODIES), max_step_s=300.0, simple_eop=simple)
                for mode in (("simple",) if simple else ("ocean_tides", "full")):
                    o = ours[mode]
                    dr = np.linalg.norm(o[:, 1:4] - ref["r_eme2000_m"], axis=1)
                    print(f"{lon:7.1f}  {mode:11s}  {'simple' if simple else 'full':10s}  {start:10s}  "
                          f"{np.linalg.norm(o[0, 1:4] - r0):8.1e}  {np.linalg.norm(o[0, 4:7] - v0):9.2e}  "
                          f"{dr.max():9.3f}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
