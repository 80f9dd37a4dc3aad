"""``sporadic sweep society --backend ray``: one society per Ray task, equal to the local backend.

The ``--address`` path runs against a two-node Ray cluster started in the test
(``ray.cluster_utils.Cluster``: a head and a second node, one CPU each), so the trials really
go to tasks on separate raylets. Slow (Ray's start-up): ``make test-slow``.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from sporadic.experiments.sweep import load_records

# never beside the other Ray tests (one local Ray per machine): the same xdist group
pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("ray")]

TINY = {"n_robots": 3, "n_balls": 2, "approach_ball_traces": 100, "life_seconds": 60.0,
        "own_time": 30.0, "horizon": 30.0, "test_every": 30.0, "checkpoint_every": 30.0}
VARYING = {"wall_s"}  # CPU and wall clock, not the society


def _sweep(out, cache, *extra):
    sets = [a for k, v in {**TINY, "cache_dir": str(cache)}.items() for a in ("--set", f"{k}={v}")]
    cmd = [str(Path(sys.executable).with_name("sporadic")), "sweep", "society", "--seeds", "0-1",
           "--conditions", "society", "--out", str(out), "--no-progress", "--no-report",
           *sets, *extra]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=1200)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return {tid: {k: v for k, v in m.items() if k not in VARYING}
            for tid, m in load_records(out).metrics().items()}


def test_society_sweep_on_a_two_node_ray_cluster_equals_the_local_backend(tmp_path):
    from ray.cluster_utils import Cluster

    cache = tmp_path / "imitators"
    local = _sweep(tmp_path / "local", cache, "--backend", "local", "--workers", "2")
    assert len(local) == 2
    cluster = Cluster(initialize_head=True, head_node_args={"num_cpus": 1})
    try:
        cluster.add_node(num_cpus=1)
        cluster.wait_for_nodes()
        on_ray = _sweep(tmp_path / "ray", cache, "--backend", "ray",
                        "--address", cluster.address)
    finally:
        cluster.shutdown()
    assert on_ray == local
    records = load_records(tmp_path / "ray").records
    assert {r["backend"] for r in records} == {"ray"}
    # the two seeds are two different societies, each of three robots that lived 30 s
    a, b = (local[k] for k in sorted(local))
    assert a["sim_seconds"] == b["sim_seconds"] == pytest.approx(30.0)
    assert a != b
