"""scripts/analysis/arc_command.py: the within-day spread of an arc agent's command against closed forms, and the CLI."""
from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[1]
_spec = importlib.util.spec_from_file_location("arc_command", REPO / "scripts" / "analysis" / "arc_command.py")
ac = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(ac)


def test_spread_closed_forms():
    t = np.arange(48 * 3) / 48.0  # three days of 30-min steps
    # a constant command: no spread
    r = ac.spread(np.full_like(t, 0.3), np.full_like(t, 0.4), np.zeros_like(t), 48)
    assert r["days"] == 3 and r["amp_mean"] == pytest.approx(0.5)
    assert r["amp_std_day"] == pytest.approx(0.0, abs=1e-12) and r["dir_rms_day_deg"] == pytest.approx(0.0, abs=1e-9)
    # the direction turning ±20° once a day (sinusoid): rms 20/√2 within each day, the daily means all equal
    ang = np.radians(20.0) * np.sin(2 * np.pi * t) + 1.0
    r = ac.spread(0.6 * np.cos(ang), 0.6 * np.sin(ang), 0.1 * np.sin(2 * np.pi * t), 48)
    assert r["dir_rms_day_deg"] == pytest.approx(20.0 / np.sqrt(2.0), rel=1e-9)
    assert r["dir_std_days_deg"] == pytest.approx(0.0, abs=1e-9) and r["amp_rel_std_day"] == pytest.approx(0.0, abs=1e-9)
    assert r["s_mean"] == pytest.approx(0.0, abs=1e-12) and r["s_std_day"] == pytest.approx(0.1 / np.sqrt(2.0))
    # one direction per day, 10° apart: no within-day spread, a day-to-day std of 10·√(2/3)
    days = np.repeat([0.0, 10.0, 20.0], 48)
    r = ac.spread(np.cos(np.radians(days)), np.sin(np.radians(days)), np.zeros(144), 48)
    assert r["dir_rms_day_deg"] == pytest.approx(0.0, abs=1e-9)
    assert r["dir_std_days_deg"] == pytest.approx(10.0 * np.sqrt(2.0 / 3.0), rel=1e-9)
    with pytest.raises(ValueError, match=r"at least one day of steps \(48\), got 10"):
        ac.spread(np.ones(10), np.ones(10), np.ones(10), 48)


def test_released_agent_one_day_and_bad_input(capsys):
    assert ac.main(["--policy", "agents/released/ppo", "--days", "1"]) == 0
    row = [ln for ln in capsys.readouterr().out.splitlines() if ln.startswith("| agents/released/ppo |")]
    assert len(row) == 1
    amp = float(row[0].split("|")[2])
    assert 0.0 < amp <= np.sqrt(2.0)  # the network's outputs are in [-1, 1]
    for args, msg in ((["--policy", "mpc", "--days", "1"], "is not an RL agent with act.w_phase"),
                      (["--policy", "agents/released/ppo", "--days", "0.5"], "--days must be a number of days >= 1"),
                      (["--policy", "agents/released/ppo", "--days", "1", "--scenario", "nope"], "nope")):
        with pytest.raises(SystemExit):
            ac.main(args)
        assert msg in capsys.readouterr().err
