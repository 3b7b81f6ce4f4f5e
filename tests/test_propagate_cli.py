"""``python -m geosk_env.propagate`` refuses bad input BEFORE propagating or writing: a bad output path, a too-small
``--step``, a propellant above the mass, a thrust schedule with an arc outside the span (exit 2 and a message
naming the value; no traceback)."""
from __future__ import annotations

import os
import stat

import pytest

from geosk_env import propagate as cli

QUICK = ["--days", "0.01", "--step", "300", "--degree", "0", "--order", "0", "--bodies", "none", "--no-srp"]


@pytest.fixture
def no_propagation(monkeypatch):
    """Fail the test if the CLI gets as far as building a propagator."""
    def refuse(*args, **kwargs):
        raise AssertionError("the CLI built a propagator before rejecting its arguments")
    monkeypatch.setattr(cli, "Propagator", refuse)


def _run(args, capsys):
    rc = cli.main(args)
    return rc, capsys.readouterr().err


def test_missing_output_folder(tmp_path, capsys, no_propagation):
    out = tmp_path / "no_such_dir" / "traj.csv"
    rc, err = _run(QUICK + ["--out", str(out)], capsys)
    assert rc == 2 and "does not exist" in err and str(out) in err


def test_output_is_a_folder(tmp_path, capsys, no_propagation):
    rc, err = _run(QUICK + ["--out", str(tmp_path)], capsys)
    assert rc == 2 and "is a folder" in err


@pytest.mark.skipif(os.geteuid() == 0, reason="root may write anywhere: permissions cannot be tested")
def test_unwritable_folder(tmp_path, capsys, no_propagation):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(stat.S_IRUSR | stat.S_IXUSR)
    try:
        rc, err = _run(QUICK + ["--out", str(ro / "traj.csv")], capsys)
    finally:
        ro.chmod(stat.S_IRWXU)
    assert rc == 2 and "not writable" in err


def test_unwritable_folder_check_itself(tmp_path, monkeypatch):
    """The permission check, independent of who runs the tests (root passes os.access everywhere)."""
    monkeypatch.setattr(cli.os, "access", lambda path, mode: False)
    with pytest.raises(ValueError, match="not writable"):
        cli.check_output_path(str(tmp_path / "traj.csv"))


def test_step_too_small_for_memory_is_refused(tmp_path, capsys, no_propagation):
    rc, err = _run(["--days", "30", "--step", "1e-6", "--out", str(tmp_path / "t.csv")], capsys)
    assert rc == 2 and "--step" in err and "GB" in err and "available" in err


def test_row_estimate_uses_the_available_memory(monkeypatch):
    monkeypatch.setattr(cli, "available_memory_bytes", lambda: 10 * cli.BYTES_PER_ROW * 1000)
    assert cli.check_row_count(3000.0, 1.0) == 3002  # 3 002 rows fit in half of 10 000 rows' worth
    with pytest.raises(ValueError, match="larger --step"):
        cli.check_row_count(6000.0, 1.0)


def test_good_path_still_writes(tmp_path, capsys):
    out = tmp_path / "traj.csv"
    rc, err = _run(QUICK + ["--out", str(out)], capsys)
    assert rc == 0 and "wrote" in err
    lines = out.read_text().splitlines()
    assert lines[0] == "t_s,x_m,y_m,z_m,vx_mps,vy_mps,vz_mps,mass_kg" and len(lines) == 1 + 4  # 0, 300, 600, 864 s


def test_propellant_above_the_mass_is_refused(tmp_path, capsys, no_propagation):
    rc, err = _run(QUICK + ["--mass", "300", "--out", str(tmp_path / "t.csv")], capsys)
    assert rc == 2 and "--propellant 330 kg must be below --mass 300 kg" in err


def test_schedule_beyond_the_propellant_stops_at_the_dry_mass(tmp_path, capsys):
    sched = tmp_path / "s.csv"
    sched.write_text("start_s,end_s,thrust_N,frame,d1,d2,d3\n0,800,0.075,RSW,0,1,0\n")
    out = tmp_path / "t.csv"
    rc, err = _run(QUICK + ["--propellant", "0.002", "--thrust-schedule", str(sched), "--out", str(out)], capsys)
    assert rc == 0 and "propellant ran out" in err
    mass = [float(line.split(",")[-1]) for line in out.read_text().splitlines()[1:]]
    assert mass[-1] == 4500.0 - 0.002 and min(mass) >= 4500.0 - 0.002  # 0.002 kg lasts 404 s of the 800 s arc


@pytest.mark.parametrize("rows, named", [
    ("-7200,-3600,0.075,RSW,0,1,0\n", "[-7200, -3600] s lies outside the propagation span [0, 864] s"),
    ("0,300,0.075,RSW,0,1,0\n900,1000,0.075,RSW,0,1,0\n", "[900, 1000] s lies outside"),  # after the 0.01-day end
])
def test_a_thrust_arc_that_can_never_fire_is_refused(tmp_path, capsys, rows, named):
    """Arcs with times from another origin (before the start) or past the end were dropped without a word."""
    sched = tmp_path / "s.csv"
    sched.write_text("start_s,end_s,thrust_N,frame,d1,d2,d3\n" + rows)
    out = tmp_path / "t.csv"
    rc, err = _run(QUICK + ["--thrust-schedule", str(sched), "--out", str(out)], capsys)
    assert rc == 2 and named in err and not out.exists()


def test_an_arc_overlapping_the_start_fires_inside_the_span_only():
    """[-300, 300] s from a start at 0 fires 300 s: the mass drops by F·300/(Isp·g0)."""
    import numpy as np

    from geosk_env.dynamics.constants import G0_STANDARD
    from geosk_env.dynamics.propagator import ForceModel, Propagator, Spacecraft, ThrustArc

    sc = Spacecraft(mass_kg=1000.0, area_m2=1.0, cr=1.0, thrust_n=0.1, isp_s=1500.0, propellant_kg=100.0)
    prop = Propagator("2024-03-21T12:00:00Z", (0.0, 600.0), ForceModel(degree=0, order=0, bodies=(), srp=False), sc)
    traj = prop.propagate(np.array([42164e3, 0.0, 0.0]), np.array([0.0, 3074.7, 0.0]), 1000.0, np.array([0.0, 600.0]),
                          [ThrustArc(-300.0, 300.0, 0.1, "RSW", (0.0, 1.0, 0.0))])
    assert traj.mass_kg[-1] == pytest.approx(1000.0 - 0.1 * 300.0 / (1500.0 * G0_STANDARD), rel=1e-9)
