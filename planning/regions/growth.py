"""Growing a move's regions, seed after seed: in this process, or side by side on Ray workers.

:func:`grow_regions` takes the seeds of :func:`planning.regions.iris.seed_configurations` in order and
grows each one that no region holds (:class:`planning.regions.iris.SeedGrowth`). With several workers
each is a Ray actor (:class:`RegionActor`) that holds its own cell (built from the cell folder,
which must be the same on every node of a cluster) and grows one seed's region at a time; the
driver decides which seeds grow and takes their outcomes in the seeds' order, so the regions are
those of a serial growth.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np
from pydrake.geometry.optimization import HPolyhedron

from planning.cell.model import Cell
from planning.local_ray import ray_session
from planning.regions.iris import (
    GrownRegion,
    GrowthEnd,
    PartialRegion,
    RegionSet,
    SeedGrowth,
    SeedOutcome,
    domain_words,
    region_query,
    seed_configurations,
)

#: Seeds closer than this (rad) to a seed whose region is being grown are not grown beside it
#: while another seed is free to grow (:func:`grow_regions` with several workers): a region
#: rarely reaches this far from its seed (the shipped segment-2 regions held 38 % of the seeds
#: within 0.2 rad of theirs, 10 % at 0.2-0.4 rad and 4 % beyond, 2026-12-16).
SPECULATION_RADIUS = 0.3


class GrowthWorkers:
    """Seed growths run one at a time in this process (the serial growth). Workers of
    :func:`grow_regions` have ``slots`` (growths at once), ``submit(index, q, seconds_left, partial)``,
    ``next()`` (waits for a growth: ``(index, outcome)``) and ``cancel(index)`` (a growth under
    way that is no longer needed: its outcome comes back as ``GrowthEnd.CANCELLED`` or as it is)."""

    def __init__(self, growth: SeedGrowth) -> None:
        self.growth = growth
        self.todo: list[tuple[int, np.ndarray, float | None, PartialRegion | None]] = []
        self.slots = 1

    def cancel(self, index: int) -> None:
        """Nothing is under way between calls here."""

    def submit(self, index: int, q: np.ndarray, seconds_left: float | None, partial: PartialRegion | None = None) -> None:
        self.todo.append((index, q, seconds_left, partial))

    def next(self) -> tuple[int, SeedOutcome]:
        index, q, seconds_left, partial = self.todo.pop(0)
        return index, self.growth.outcome(index, q, seconds_left, partial=partial)


def grow_regions(
    cell: Cell,
    segment: int,
    *,
    progress=None,
    max_regions: int | None = None,
    time_budget: float | None = None,
    resume: RegionSet | None = None,
    on_region=None,
    certify: dict | None = None,
    domain_radius: float | None = None,
    workers: int = 1,
    address: str | None = None,
    on_round: Callable[[int, int], None] | None = None,
) -> RegionSet:
    """Grow the segment's regions, seed after seed (:func:`seed_configurations`): a seed in
    collision or inside an earlier seed's region is skipped, any other grows its region
    (:class:`SeedGrowth`: IrisZo, seeded, then certification), kept if it was certified.

    With ``workers`` > 1 (or a Ray cluster's ``address``) the seeds grow side by side on Ray
    (:class:`RegionActor`), each worker with its own cell: a worker takes the first seed
    that no region holds, preferring one at least :data:`SPECULATION_RADIUS` from the seeds
    being grown, and the outcomes are taken in the seeds' order, a seed that an earlier seed's
    region turns out to hold being skipped as in a serial growth. So every worker count gives
    the same regions, under the same names.

    It stops early once it holds ``max_regions`` regions (between seeds) or has run
    ``time_budget`` seconds: between seeds, or between the certification rounds of the region
    under way, which is kept (:attr:`RegionSet.partial`, saved by ``on_region``) and whose
    certification goes on from that round on resuming, to the region an uninterrupted growth
    gives. The budget is overrun by at most one ``IrisZo`` growth and one certification round:
    Drake's ``IrisZo`` takes no stop condition (tens of seconds on a 7-joint arm, minutes on a
    mesh arm), and every call runs at least one round, so that every call makes progress.
    ``on_round`` is called with (seed index, round) as each certification round starts (in this
    process; not on Ray workers). ``resume`` (an
    earlier, incomplete :class:`RegionSet` of this cell) continues at its next seed with its
    regions, and gives the regions an uninterrupted growth gives. ``progress`` is called with
    (seeds tried, seeds) after each seed, ``on_region`` with the growth so far after each new
    region (to save it as it goes). ``certify`` overrides :func:`certify_region`'s sample
    counts (``samples``, ``chains``, ``edges``, ``dense_samples``; fewer certify less
    strictly). ``domain_radius`` bounds each region to a box about its seed
    (:func:`growth_domain`); a growth resumes with its own."""
    if workers < 1:
        raise ValueError(f"workers must be at least 1, got {workers!r}.")
    seg = cell.config.move(int(segment)).number
    seeds = seed_configurations(cell, seg)
    state = _starting_state(int(seg), len(seeds), domain_radius, resume)
    stops = dict(max_regions=max_regions, time_budget=time_budget, on_region=on_region, progress=progress)
    if workers == 1 and not address:
        serial = GrowthWorkers(SeedGrowth(cell, seg, domain_radius=domain_radius, certify=certify, on_round=on_round))
        _grow_seeds(cell, seeds, state, serial, **stops)
        return state
    with ray_growth_workers(
        cell.config.model_dir, seg, workers=workers, address=address, domain_radius=domain_radius, certify=certify
    ) as pool:
        _grow_seeds(cell, seeds, state, pool, **stops)
    return state


def _starting_state(segment: int, seeds: int, domain_radius: float | None, resume: RegionSet | None) -> RegionSet:
    """A fresh growth of ``seeds`` seeds, or ``resume`` to go on with.

    Raises:
        ValueError: ``resume`` is another segment's, of another seed count, or bounds its
            regions otherwise than ``domain_radius`` (rad).
    """
    if resume is None:
        return RegionSet(segment, {}, 0.0, 0, 0, seeds, domain_radius)
    if resume.segment != segment or resume.seeds != seeds:
        raise ValueError(f"the growth to resume is of segment {resume.segment} with {resume.seeds} seeds, not this one's.")
    if resume.domain_radius != domain_radius:
        raise ValueError(
            f"the growth to resume bounds its regions to {domain_words(resume.domain_radius)}, not "
            f"{domain_words(domain_radius)}: resume it with its own, or grow afresh."
        )
    return RegionSet(
        segment, dict(resume.regions), resume.seconds, resume.skipped_seeds, resume.next_seed, seeds, domain_radius, resume.partial
    )


def _grow_seeds(cell, seeds, state: RegionSet, workers, *, max_regions, time_budget, on_region, progress) -> None:
    """:func:`grow_regions`' loop: start growths on ``workers`` (at most ``workers.slots`` at
    once) and take their outcomes in the seeds' order into ``state``."""
    _SeedSchedule(cell, seeds, state, workers, max_regions, time_budget, on_region, progress).run()


class _SeedSchedule:
    """The state of :func:`_grow_seeds`: which seeds collide, which grow, which growths are no
    longer needed, and the outcomes not yet taken (a region as an ``HPolyhedron``)."""

    def __init__(self, cell, seeds, state: RegionSet, workers, max_regions, time_budget, on_region, progress) -> None:
        self.cell, self.seeds, self.state, self.workers = cell, seeds, state, workers
        self.max_regions, self.time_budget, self.on_region, self.progress = max_regions, time_budget, on_region, progress
        self.t0, self.spent = time.perf_counter(), state.seconds
        self.query = region_query(cell, state.segment)
        self.colliding: dict[int, bool] = {}
        self.running: set[int] = set()
        self.cancelling: set[int] = set()  # running, but no longer needed
        self.finished: dict[int, HPolyhedron | PartialRegion | GrowthEnd] = {}
        self.submitted = False  # a call starts one growth whatever its budget: every call makes progress

    def covered(self, j: int) -> bool:
        """Seed ``j`` collides or a region taken holds it."""
        if j not in self.colliding:
            self.colliding[j] = bool(self.cell.in_collision(self.seeds[j], self.query))
        return self.colliding[j] or any(r.PointInSet(self.seeds[j]) for r in self.state.regions.values())

    def _held_ahead(self, j: int) -> bool:
        """A region grown ahead of seed ``j``, still to be taken, holds it."""
        return any(k < j and isinstance(r, HPolyhedron) and r.PointInSet(self.seeds[j]) for k, r in self.finished.items())

    def next_to_grow(self, first: int) -> int | None:
        """The first seed to grow from ``first`` on, preferring one away from those growing."""
        fallback = None
        for j in range(first, len(self.seeds)):
            if j in self.running or j in self.finished or self.covered(j) or self._held_ahead(j):
                continue
            near = (k for k in self.running - self.cancelling if k < j)
            if all(np.linalg.norm(self.seeds[j] - self.seeds[k]) >= SPECULATION_RADIUS for k in near):
                return j
            fallback = j if fallback is None else fallback
        return fallback

    def cancel_covered(self) -> None:
        """Cancel the growths under way whose seed a region (taken, or grown ahead of it) holds."""
        for j in self.running - self.cancelling:
            if self.covered(j) or self._held_ahead(j):
                self.workers.cancel(j)
                self.cancelling.add(j)

    def out_of_time(self) -> bool:
        return self.time_budget is not None and self.submitted and time.perf_counter() - self.t0 >= self.time_budget

    def full(self) -> bool:
        return self.max_regions is not None and len(self.state.regions) >= self.max_regions

    def take_due(self, i: int) -> int | None:
        """Take every outcome that is due from seed ``i`` on, in the seeds' order (a finished
        growth even when the time is up; the budget stops the seeds that have not grown): the
        next seed, or None when a partial region (out of time) ends the call."""
        state = self.state
        while i < len(self.seeds) and not self.full():
            if i in self.running or (i not in self.finished and self.out_of_time()):
                break
            if i not in self.finished:
                if not self.covered(i):
                    break  # it grows next
                state.skipped_seeds += 1
            else:
                outcome = self.finished.pop(i)
                if self.covered(i):
                    state.skipped_seeds += 1  # an earlier seed's region, taken after this one started, holds it
                elif isinstance(outcome, PartialRegion):
                    state.partial, state.seconds = outcome, self.spent + time.perf_counter() - self.t0
                    if self.on_region is not None:
                        self.on_region(state)  # saved: its certification goes on when the growth resumes
                    return None
                elif outcome is GrowthEnd.NOT_CERTIFIED:
                    state.skipped_seeds += 1
                else:
                    state.regions[f"segment{state.segment}_{len(state.regions):02d}"] = outcome
                    state.next_seed, state.seconds = i + 1, self.spent + time.perf_counter() - self.t0
                    if self.on_region is not None:
                        self.on_region(state)
            i = state.next_seed = i + 1
            if self.progress is not None:
                self.progress(i, len(self.seeds))
        return i

    def submit_free(self, i: int) -> None:
        """Start growths on the free workers, the seeds :meth:`next_to_grow` picks from ``i`` on."""
        state = self.state
        while len(self.running) < self.workers.slots and not self.out_of_time():
            j = self.next_to_grow(i)
            if j is None:
                break
            seconds_left = None if self.time_budget is None else max(0.0, self.time_budget - (time.perf_counter() - self.t0))
            partial = state.partial if state.partial is not None and state.partial.seed == j else None
            self.workers.submit(j, self.seeds[j], seconds_left, partial)
            self.submitted = True
            self.running.add(j)

    def run(self) -> None:
        state, i = self.state, self.state.next_seed
        while i < len(self.seeds):
            taken = self.take_due(i)
            if taken is None:
                return
            i = taken
            if i >= len(self.seeds) or self.full():
                break
            if self.out_of_time() and i not in self.running:
                break  # (a growth of seed i under way is waited for: its deadline stops it)
            self.submit_free(i)
            if not self.running:
                break  # cannot happen: seed i is due and free to grow
            j, outcome = self.workers.next()
            self.running.discard(j)
            self.cancelling.discard(j)
            if outcome is GrowthEnd.CANCELLED:
                continue  # (one that finished before it was told to stop is kept: it may still be needed)
            self.finished[j] = outcome.polyhedron() if isinstance(outcome, GrownRegion) else outcome
            if state.partial is not None and state.partial.seed == j and not isinstance(outcome, PartialRegion):
                state.partial = None  # its certification ended
            self.cancel_covered()
        state.seconds = self.spent + time.perf_counter() - self.t0


class RegionActor:
    """A Ray actor that grows and certifies seeds' regions (:class:`planning.regions.iris.SeedGrowth`, one thread)."""

    def __init__(self, model_dir: str, segment: int, domain_radius: float | None, certify: dict | None, sys_path: list[str]) -> None:
        # Where the driver imports from, as a spawned process would (paths this node lacks are skipped by Python's import).
        sys.path[:0] = [p for p in sys_path if p not in sys.path]
        self.growth = SeedGrowth(Cell(model_dir), segment, domain_radius=domain_radius, certify=certify, threads=1)

    def grow(self, index: int, q: np.ndarray, seconds_left: float | None, partial: Any = None) -> SeedOutcome:
        """Seed ``index``'s outcome (``GrowthEnd.CANCELLED`` when ``ray.cancel`` stopped it
        between certification stages); ``partial`` goes on with a certification a deadline stopped."""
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

    def next(self) -> tuple[int, SeedOutcome]:
        """``(index, outcome)`` of the first growth to finish (``GrowthEnd.CANCELLED`` for a cancelled one)."""
        from ray.exceptions import TaskCancelledError

        ready, _ = self.ray.wait(list(self.pending), num_returns=1)
        actor, index = self.pending.pop(ready[0])
        self.idle.append(actor)
        try:
            return index, self.ray.get(ready[0])
        except TaskCancelledError:
            return index, GrowthEnd.CANCELLED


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
    with ray_session(address=address, num_cpus=int(workers), notice=lambda m: print(m, file=sys.stderr)) as ray:
        count = max(1, int(ray.cluster_resources().get("CPU", 1))) if address else int(workers)
        actor_class = ray.remote(num_cpus=1)(RegionActor)
        actors = [actor_class.remote(str(model_dir), int(segment), domain_radius, certify, list(sys.path)) for _ in range(count)]
        try:
            yield RayGrowthWorkers(ray, actors)
        finally:
            for actor in actors:
                ray.kill(actor)
