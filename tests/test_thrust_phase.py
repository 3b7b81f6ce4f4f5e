"""scripts/analysis/thrust_phase.py: the N–S efficiency η against closed forms, and one short episode through the CLI."""
from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[1]
_spec = importlib.util.spec_from_file_location("thrust_phase", REPO / "scripts" / "analysis" / "thrust_phase.py")
tp = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(tp)


def test_efficiency_closed_forms():
    l = np.linspace(0.0, 2 * np.pi, 48, endpoint=False)  # one orbit of 30-min steps
    # a throttle ∝ cos(l - l*) (a linear feedback on the inclination vector): η = π/4 over the orbit
    # (∫cos² / ∫|cos| = π / 4; the 48-point sum of |cos| differs from its integral by 3e-4 relative)
    assert tp.efficiency(np.cos(l - 0.3), l, 48) == pytest.approx(np.pi / 4, rel=1e-3)
    # the same ΔV as impulses at one phase (+W at l*, −W half an orbit later): η = 1
    w = np.zeros(48)
    w[5], w[29] = 0.2, -0.2
    assert tp.efficiency(w, l, 48) == pytest.approx(1.0, rel=1e-12)
    # +W at the same phase two days running, then −W: the day windows see 1, the two-day window 0
    l2, w2 = np.r_[l, l], np.r_[w.clip(0), -w.clip(0)]
    assert tp.efficiency(w2, l2, 48) == pytest.approx(1.0) and tp.efficiency(w2, l2, 96) == pytest.approx(0.0)
    assert np.isnan(tp.efficiency(np.zeros(48), l, 48))  # no N–S thrust: undefined, not 0


def test_one_day_of_a_baseline_and_bad_input(tmp_path: Path, capsys):
    out = tmp_path / "phase.md"
    assert tp.main(["--policy", "lqr-raw", "--days", "1", "--out", str(out)]) == 0
    row = [ln for ln in out.read_text().splitlines() if ln.startswith("| lqr-raw |")]
    assert len(row) == 1
    cells = [c.strip() for c in row[0].strip("|").split("|")]
    dv, eta_day = float(cells[1]), float(cells[3])
    assert dv > 0 and 0.0 <= eta_day <= 1.0 + 1e-12
    for args, msg in ((["--policy", "nope", "--days", "1"], "unknown policy 'nope'"),
                      (["--policy", "lqr", "--days", "-2"], "--days must be a positive number, got -2.0"),
                      (["--policy", "lqr", "--scenario", "nowhere"], "unknown scenario 'nowhere'")):
        with pytest.raises(SystemExit) as e:
            tp.main(args)
        assert e.value.code == 2
        assert msg in capsys.readouterr().err
