"""Propagator speed and accuracy, measured side by side in one run.

    python benchmarks/bench_propagator.py            # everything (Orekit parts need Java)
    python benchmarks/bench_propagator.py --no-orekit

Prints:
1. one simulated year, EGM96 36×36 + all bodies + SRP with conical shadow, default tolerances: wall time on
   one core (numba compiled and cached beforehand), RHS evaluations, µs per RHS call;
2. the same 30-day case in geosk and in Orekit (DP853, 1e-6 m and 1e-3 m position tolerance): wall times,
   RHS calls and the speed ratio;
3. error against the Orekit 1e-6 m reference versus our tolerance setting (the accuracy/cost trade-off).
"""
from __future__ import annotations

import argparse
import os
import time

import numpy as np

from geosk_env.dynamics.propagator import ForceModel, IntegratorSettings, Propagator, Spacecraft
from geosk_env.dynamics.station import StationPoint
from geosk_env.dynamics.timescales import Epoch

EPOCH = "2024-03-21T12:00:00Z"


def _run(days: float, integ: IntegratorSettings, step: float = 3600.0, repeat: int = 3):
    fm = ForceModel()  # full Ikenaga et al. (2017) Table 1 model
    t_out = np.arange(0.0, days * 86400.0 + 1.0, step)
    prop = Propagator(EPOCH, (0.0, days * 86400.0), fm, Spacecraft(), integ)
    r0, v0 = StationPoint().state_eme2000(prop.epoch, 0.0)
    best = np.inf
    traj = None
    for _ in range(repeat):
        t = time.perf_counter()
        traj = prop.propagate(r0, v0, 4500.0, t_out)
        best = min(best, time.perf_counter() - t)
    return traj, best, (r0, v0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--no-orekit", action="store_true")
    args = ap.parse_args()
    import numba
    numba.set_num_threads(1)
    print(f"machine: {os.cpu_count()} cores; geosk runs on one thread")
    default = IntegratorSettings()
    _run(1.0, default, repeat=1)  # compile / load the numba cache outside the timings

    traj, wall, _ = _run(365.25, default, step=86400.0)
    print("\n1. One simulated year, full Table 1 model (36x36, Sun+Moon+8 planets+Pluto, SRP+conical shadow)")
    print(f"   wall {wall:.3f} s (best of 3), {traj.rhs_calls} RHS calls, {traj.accepted_steps} steps "
          f"({traj.rejected_steps} rejected), {wall / traj.rhs_calls * 1e6:.2f} us per RHS call")

    ours30, wall30, (r0, v0) = _run(30.0, default)
    print(f"\n2. 30 days, same model: geosk {wall30:.3f} s, {ours30.rhs_calls} RHS calls")
    if args.no_orekit:
        return
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # geosk_validation: the checkout's test oracles
    from geosk_validation import orekit_reference as ore
    ok, reason = ore.orekit_available()
    if not ok:
        print(f"   Orekit unavailable: {reason}")
        return
    data = ore.default_data_dir()
    fm = ForceModel()
    refs = {}
    for tol in (1e-6, 1e-3):
        refs[tol] = ore.propagate_orekit(EPOCH, r0, v0, 4500.0, 30 * 86400.0, 3600.0, degree=36, order=36,
                                         bodies=fm.bodies, srp=True, position_tolerance_m=tol, data_dir=data)
    ref = refs[1e-6]
    for tol, res in refs.items():
        err = np.linalg.norm(res["r_eme2000_m"] - ref["r_eme2000_m"], axis=1).max()
        print(f"   Orekit tol {tol:g} m: {res['wall_s']:.3f} s, {res['rhs_calls']} RHS calls "
              f"({res['wall_s'] / res['rhs_calls'] * 1e6:.1f} us each), error vs 1e-6 reference {err:.3f} m; "
              f"geosk is {res['wall_s'] / wall30:.1f}x faster")
    err_default = np.linalg.norm(ours30.r_eme2000_m - ref["r_eme2000_m"], axis=1).max()
    print(f"   geosk default tolerances: max |dr| vs Orekit 1e-6 m reference = {err_default:.3f} m")

    print("\n3. Accuracy vs cost (30 days, max |dr| against the Orekit 1e-6 m reference)")
    print("   atol_pos [m]  atol_vel [m/s]  rtol    RHS calls  wall [s]  max|dr| [m]  x365.25/30 [s] (eclipse season: above a real year)")
    for atol_p in (1e-2, 1e-3, 1e-4, 1e-5, 1e-6):
        integ = IntegratorSettings(rtol=default.rtol, atol_position_m=atol_p, atol_velocity_mps=atol_p * 1e-4)
        tr, w, _ = _run(30.0, integ, repeat=2)
        err = np.linalg.norm(tr.r_eme2000_m - ref["r_eme2000_m"], axis=1).max()
        print(f"   {atol_p:12.0e}  {atol_p * 1e-4:14.0e}  {default.rtol:.0e}  {tr.rhs_calls:9d}  {w:8.3f}  "
              f"{err:11.3f}  {w * 365.25 / 30:8.2f}")


if __name__ == "__main__":
    main()
