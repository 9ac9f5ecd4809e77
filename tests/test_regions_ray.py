"""cell-regions on Ray: seeds grown side by side (a local Ray of two workers, and a two-node
cluster on this machine) give the regions of a serial growth, under the same names."""

import shutil

import numpy as np
import pytest

from planning.cell.config import SHIPPED_CELLS
from planning.cell.model import Cell
from planning.regions.growth import grow_regions
from planning.regions.iris import regions_path, save_regions

pytest.importorskip("ray")
pytestmark = pytest.mark.ray  # grows regions and starts Ray

#: Few certification samples and small regions (about their seeds): a second a region; the
#: textile cell's segment 3 then skips 2 of its first 7 seeds, inside earlier regions.
SMALL = dict(samples=1000, chains=2, edges=20, dense_samples=1000)
ARGS = dict(max_regions=5, certify=SMALL, domain_radius=0.3)
SEGMENT = 3


def same_growth(a, b) -> bool:
    return (
        list(a.regions) == list(b.regions)
        and all(
            np.array_equal(a.regions[n].A(), b.regions[n].A()) and np.array_equal(a.regions[n].b(), b.regions[n].b()) for n in a.regions
        )
        and (a.next_seed, a.skipped_seeds) == (b.next_seed, b.skipped_seeds)
    )


@pytest.fixture(scope="module")
def cell(tmp_path_factory):
    models = tmp_path_factory.mktemp("cell") / "textile"
    shutil.copytree(SHIPPED_CELLS["textile"], models, ignore=shutil.ignore_patterns("policies", "regions", "machine_tending"))
    return Cell(models)


@pytest.fixture(scope="module")
def serial(cell):
    found = grow_regions(cell, SEGMENT, **ARGS)
    assert len(found.regions) == 5 and found.skipped_seeds >= 1  # some seeds were inside earlier regions
    return found


def test_two_local_workers_grow_the_regions_of_a_serial_growth_and_save_each_in_order(cell, serial):
    from planning.local_ray import exposed_listeners

    saved, exposed = [], []
    path = regions_path(SEGMENT, cell.config.model_dir)

    def on_region(state):
        saved.append(list(state.regions))
        save_regions(state.regions, path, fingerprint=cell.fingerprint, growth=state)
        exposed.extend(exposed_listeners())  # while the workers run: the local Ray's processes on loopback only

    parallel = grow_regions(cell, SEGMENT, workers=2, on_region=on_region, **ARGS)
    assert same_growth(serial, parallel)
    assert saved == [list(serial.regions)[: k + 1] for k in range(5)]  # each region saved as it was taken, in order
    assert exposed == []


def test_a_growth_resumed_on_ray_gives_the_regions_of_an_uninterrupted_one(cell, serial):
    first = grow_regions(cell, SEGMENT, workers=2, **dict(ARGS, max_regions=3))
    again = grow_regions(cell, SEGMENT, workers=2, resume=first, **ARGS)
    assert same_growth(serial, again)


def test_a_two_node_cluster_grows_the_regions_of_a_serial_growth(cell, serial, capsys):
    from ray.cluster_utils import Cluster

    cluster = Cluster(initialize_head=True, head_node_args={"num_cpus": 1})
    try:
        cluster.add_node(num_cpus=1)
        cluster.wait_for_nodes()
        assert same_growth(serial, grow_regions(cell, SEGMENT, address=cluster.address, **ARGS))
        assert "joining the Ray cluster at" in capsys.readouterr().err
    finally:
        cluster.shutdown()


def test_cell_regions_refuses_a_worker_count_below_one(capsys):
    from planning.cli.regions import main

    with pytest.raises(SystemExit) as stop:
        main(["--segment", "3", "--workers", "0"])
    assert stop.value.code == 2 and "argument --workers: 0 workers: give 1 to 1024" in capsys.readouterr().err
