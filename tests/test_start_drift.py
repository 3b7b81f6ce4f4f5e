"""scripts/analysis/start_drift.py: the CW account of the start state's drift, against the propagator.

The episode starts at the station point at rest in ITRF; the station radius is not the synchronous radius, so the
state drifts (docs/rl.md). On the two-body and J2 models, where the script's modelled radial
acceleration is the whole in-plane perturbation, a 4-day coasting run must show the CW drift rate and libration.
Tolerances: 1 % on the drift and 3 % on the libration (the CW model is linear in δa/a ~ 1e-4, and the fit of a
line plus one daily harmonic to 4 days absorbs the rest).
"""
from __future__ import annotations

import importlib.util
import math
from pathlib import Path

import numpy as np
import pytest

from agents.benchmark.episodes import evaluation_config
from geosk_env.env import GeoSKEnv

REPO = Path(__file__).resolve().parents[1]
_spec = importlib.util.spec_from_file_location("start_drift", REPO / "scripts" / "analysis" / "start_drift.py")
start_drift = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(start_drift)

SIDEREAL_PER_SOLAR_DAY = 1.0027379


@pytest.mark.parametrize("force_model", ["two-body", "j2"])
def test_coasting_start_drifts_as_cw_predicts(force_model):
    cfg = evaluation_config(None, 4.1, injection="none", force_model=force_model)
    env = GeoSKEnv(cfg)
    env.reset(seed=0)
    pred = start_drift.cw_start_prediction(env.config)
    t_day, lon = [], []
    for k in range(192):
        *_, info = env.step(np.zeros(3, np.float32))
        t_day.append((k + 1) * cfg.control_interval_s / 86400.0)
        lon.append(info["lon_err_deg"])
    t, lon = np.array(t_day), np.array(lon)
    w = 2.0 * math.pi * SIDEREAL_PER_SOLAR_DAY
    coef = np.linalg.lstsq(np.stack([np.ones_like(t), t, np.cos(w * t), np.sin(w * t)], 1), lon, rcond=None)[0]
    assert pred["drift_deg_per_day"] < 0.0
    assert coef[1] == pytest.approx(pred["drift_deg_per_day"], rel=0.01)
    assert math.hypot(coef[2], coef[3]) == pytest.approx(pred["libration_deg"], rel=0.03)


def test_cli_prints_the_figures(capsys):
    assert start_drift.main(["--hours", "2", "--every", "1"]) == 0
    out = capsys.readouterr().out
    assert "x_eq = -1058" in out and "CW drift -0.054" in out
    with pytest.raises(SystemExit):
        start_drift.main(["--hours", "0"])
    with pytest.raises(SystemExit):
        start_drift.main(["--scenario", "val-143e-2052"])
    assert "unknown scenario 'val-143e-2052'" in capsys.readouterr().err
