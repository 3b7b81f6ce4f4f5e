"""evaluate.py --backend ray: the same metrics rows as the local process pool (bit for bit but the wall time),
and bad input (an --address without Ray, an address that does not answer) refused with exit 2."""
from __future__ import annotations

import json
import socket

import pytest

ray = pytest.importorskip("ray")

from agents.benchmark.cli import main  # noqa: E402

ARGS = ["--policy", "tpm-case2,none", "--days", "1", "--seeds", "0", "--no-traces", "--no-report", "--quiet"]


@pytest.fixture(autouse=True)
def _ray_shutdown():
    yield
    if ray.is_initialized():
        ray.shutdown()


def _runs(path):
    runs = json.loads((path / "metrics.json").read_text())["runs"]
    for r in runs:
        r.pop("wall_s")
    return runs


def test_ray_backend_gives_the_process_pool_metrics(tmp_path):
    assert main(ARGS + ["--out", str(tmp_path / "process"), "--workers", "2"]) == 0
    assert main(ARGS + ["--out", str(tmp_path / "ray"), "--workers", "2", "--backend", "ray"]) == 0
    a, b = _runs(tmp_path / "process"), _runs(tmp_path / "ray")
    assert [(r["policy"], r["seed"]) for r in a] == [("tpm-case2", 0), ("none", 0)]
    assert a == b
    assert a[0]["dv_mps"] > 0.0 and a[1]["dv_mps"] == 0.0  # the two jobs differ: the comparison is not vacuous


def test_bad_address_exits_2(tmp_path, capsys):
    with pytest.raises(SystemExit) as e:
        main(ARGS + ["--out", str(tmp_path / "x"), "--address", "auto"])  # without --backend ray
    assert e.value.code == 2
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    assert main(ARGS + ["--out", str(tmp_path / "y"), "--backend", "ray", "--address", f"127.0.0.1:{port}"]) == 2
    assert f"127.0.0.1:{port}" in capsys.readouterr().err


def test_ray_backend_runs_a_suite_with_the_process_pool_metrics(tmp_path):
    """--suite/--scenario with --backend ray: the same tasks (episodes and yardsticks) as Ray tasks, the same folders."""
    args = ["--scenario", "test-143e-2034,test-75e-2029", "--policy", "lqr,tpm-case2b", "--days", "0.25", "--seeds",
            "0", "--no-traces", "--no-report", "--quiet", "--workers", "2"]
    assert main(args + ["--out", str(tmp_path / "process")]) == 0
    assert main(args + ["--out", str(tmp_path / "ray"), "--backend", "ray"]) == 0
    for name in ("test-143e-2034", "test-75e-2029"):
        a = json.loads((tmp_path / "process" / name / "metrics.json").read_text())
        b = json.loads((tmp_path / "ray" / name / "metrics.json").read_text())
        assert a["ideal_dv"] == b["ideal_dv"]
        for r in a["runs"] + b["runs"]:
            r.pop("wall_s")
        assert a["runs"] == b["runs"] and len(a["runs"]) == 2
