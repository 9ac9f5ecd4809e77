"""plan-compare on Ray: a two-node cluster on this machine (ray.cluster_utils.Cluster) gives the
records of a serial run, and so does the local Ray of --workers 2."""

import sys
from pathlib import Path

import pytest

from planning.cli.compare import main

pytest.importorskip("ray")
pytestmark = pytest.mark.ray  # starts Ray clusters

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "experiments"))
from same_records import differences  # noqa: E402

ARGS = ["--segment", "1", "--planners", "rrtconnect,spline,hm-ddpg", "--trials", "4", "--seed", "9", "--no-progress"]


@pytest.fixture(scope="module")
def serial(tmp_path_factory):
    out = tmp_path_factory.mktemp("serial") / "run"
    assert main([*ARGS, "--workers", "1", "--out", str(out)]) == 0
    return out


def test_a_two_node_cluster_gives_the_records_of_a_serial_run(tmp_path, serial, capsys):
    from ray.cluster_utils import Cluster

    cluster = Cluster(initialize_head=True, head_node_args={"num_cpus": 1})
    try:
        cluster.add_node(num_cpus=1)
        cluster.wait_for_nodes()
        out = tmp_path / "run"
        assert main([*ARGS, "--address", cluster.address, "--out", str(out)]) == 0
        assert "joining the Ray cluster at" in capsys.readouterr().err
        assert differences(serial, out) == []
    finally:
        cluster.shutdown()


def test_a_local_ray_gives_the_records_of_a_serial_run(tmp_path, serial):
    out = tmp_path / "run"
    assert main([*ARGS, "--workers", "2", "--out", str(out)]) == 0
    assert differences(serial, out) == []
