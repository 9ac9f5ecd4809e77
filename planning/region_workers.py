"""Region growths on Ray: :func:`planning.regions.grow_regions` with several workers.

Each worker is a Ray actor that holds its own cell (built from the cell folder, which must be
the same on every node of a cluster) and a :class:`planning.regions.SeedGrowth` on one thread,
and grows one seed's region at a time; the driver decides which seeds grow and takes their
outcomes in the seeds' order, so the regions are those of a serial growth.
"""

from __future__ import annotations

import sys
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np


class RegionActor:
    """A Ray actor that grows and certifies seeds' regions (:class:`planning.regions.SeedGrowth`, one thread)."""

    def __init__(self, model_dir: str, segment: int, domain_radius: float | None, certify: dict | None, sys_path: list[str]) -> None:
        # Where the driver imports from, as a spawned process would (paths this node lacks are skipped by Python's import).
        sys.path[:0] = [p for p in sys_path if p not in sys.path]
        from planning.cell import TextileCell
        from planning.regions import SeedGrowth

        self.growth = SeedGrowth(TextileCell(model_dir), segment, domain_radius=domain_radius, certify=certify, threads=1)

    def grow(self, index: int, q: np.ndarray, seconds_left: float | None, partial: Any = None) -> Any:
        """Seed ``index``'s outcome: ``(A, b)``, None (not certified), a ``PartialRegion`` (out of
        time), or ``CANCELLED`` when ``ray.cancel`` stopped it between certification stages;
        ``partial`` goes on with a certification a deadline stopped."""
        import ray

        return self.growth.outcome(index, q, seconds_left, cancelled=ray.get_runtime_context().is_canceled, partial=partial)


class RayGrowthWorkers:
    """The actors of :func:`ray_growth_workers`: ``slots`` growths at once, ``submit`` one,
    ``next`` waits for whichever finishes first."""

    def __init__(self, ray: Any, actors: list[Any]) -> None:
        self.ray, self.idle, self.slots = ray, list(actors), len(actors)
        self.pending: dict[Any, tuple[Any, int]] = {}

    def submit(self, index: int, q: np.ndarray, seconds_left: float | None, partial: Any = None) -> None:
        """Start seed ``index`` (at ``q``, rad) on an idle actor (going on with ``partial``)."""
        actor = self.idle.pop()
        self.pending[actor.grow.remote(int(index), np.asarray(q, dtype=float), seconds_left, partial)] = (actor, int(index))

    def cancel(self, index: int) -> None:
        """Ask seed ``index``'s growth to stop at its next certification stage."""
        for ref, (_, k) in self.pending.items():
            if k == index:
                self.ray.cancel(ref)

    def next(self) -> tuple[int, Any]:
        """``(index, outcome)`` of the first growth to finish (``CANCELLED`` for a cancelled one)."""
        from ray.exceptions import TaskCancelledError

        from planning.regions import CANCELLED

        ready, _ = self.ray.wait(list(self.pending), num_returns=1)
        actor, index = self.pending.pop(ready[0])
        self.idle.append(actor)
        try:
            return index, self.ray.get(ready[0])
        except TaskCancelledError:
            return index, CANCELLED


@contextmanager
def ray_growth_workers(
    model_dir: str | Path,
    segment: int,
    *,
    workers: int,
    address: str | None = None,
    domain_radius: float | None = None,
    certify: dict | None = None,
) -> Iterator[RayGrowthWorkers]:
    """``workers`` region actors on a local Ray (loopback only, :func:`planning.local_ray.ray_session`),
    or one per CPU of the cluster at ``address``; they are stopped when the block ends (Ctrl-C included).

    Raises:
        ImportError: Ray is not installed (``pip install '.[cluster]'``).
    """
    from planning.local_ray import ray_session

    with ray_session(address=address, num_cpus=int(workers), notice=lambda m: print(m, file=sys.stderr)) as ray:
        count = max(1, int(ray.cluster_resources().get("CPU", 1))) if address else int(workers)
        actor_class = ray.remote(num_cpus=1)(RegionActor)
        actors = [actor_class.remote(str(model_dir), int(segment), domain_radius, certify, list(sys.path)) for _ in range(count)]
        try:
            yield RayGrowthWorkers(ray, actors)
        finally:
            for actor in actors:
                ray.kill(actor)
