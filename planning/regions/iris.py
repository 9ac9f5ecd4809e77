"""Collision-free convex regions of the cell's configuration space, for the ``gcs`` planner.

Each segment has its own set (``models/regions/segment_N.yaml``, Drake's IRIS-regions YAML),
grown with Drake's ``IrisZo`` around seed configurations: the segment's taught route (start,
IK of the teach points, goal) of a few tasks drawn from a fixed seed, sampled every
:data:`ROUTE_SEED_STEP` rad, so that neighbouring regions overlap along the route. A seed that
an earlier region already contains is skipped.

The bobbin state a region must be free in: segment 2 holds the bobbin; on segments 1 and 3 it
stands somewhere in Region 1 or 2, so the regions are grown, and checked, with a box that
encloses every placement there (:func:`region_query`): they hold for any task of the segment.

``cell-regions --segment N`` computes and writes them (minutes a region here, most of it certification) and prints
their coverage: the fraction of the frozen test set's starts and goals inside their union.
``plan-compare`` only reads them.
"""

from __future__ import annotations

import enum
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from pydrake.common import RandomGenerator
from pydrake.geometry.optimization import HPolyhedron, Hyperellipsoid, LoadIrisRegionsYamlFile, SaveIrisRegionsYamlFile, VPolytope
from pydrake.planning import IrisZo, IrisZoOptions

from planning.cell.fingerprint import FINGERPRINT_KEY, cell_fingerprint, check_artifact, fingerprint_of, regions_meta_path
from planning.cell.model import Cell
from planning.cell.query import CellQuery, FixedObject, ObjectPose, Shape
from planning.route import taught_route
from planning.tasks import Task, TaskSampler, load_test_set, move_number

#: Joint-space distance (rad) between seeds along a taught route.
ROUTE_SEED_STEP = 0.35
#: Tasks whose routes seed the regions, and tasks whose starts and goals do too (the segment's
#: varying ends: B above a bobbin in Region 1, C above a spot in Region 2), drawn from this seed.
SEED_TASKS, END_SEED_TASKS, SEED = 12, 250, 20261214
#: The second stage of a certification round (:func:`certify_region`): points sampled in
#: :data:`CERTIFY_CHAINS` hit-and-run chains from the region's centre, and straight edges between
#: random pairs of them (at the cell's edge step), that must all keep :data:`CERTIFY_MARGIN`; at
#: most :data:`MAX_CUTS` rounds. Why these numbers: docs/decisions/region-certification.md.
CERTIFY_SAMPLES, CERTIFY_CHAINS, CERTIFY_EDGES, MAX_CUTS = 50_000, 50, 1500, 40
#: A cut lies this far (rad) inside the colliding configuration it removes.
CUT_BACKOFF = 0.02
#: Certification counts a sample (or an edge) closer than this to the environment (m) as
#: colliding, so the cuts take the band around a thin colliding corner with it.
CERTIFY_MARGIN = 0.005
#: A grown region is scaled by this factor about its Chebyshev centre before it is certified
#: (:func:`scaled_about_centre`): the colliding corners left after certification lay in the
#: outer shell of their regions.
CERTIFY_SHRINK = 0.98
#: Points of the third stage of a certification round, checked without a margin, in chains of
#: :data:`AUDIT_CHAIN_POINTS`.
CERTIFY_DENSE_SAMPLES = 200_000
#: The corner stage, the first of a certification round: every vertex v of the region (at most
#: :data:`CORNER_MAX_VERTICES`, a seeded subset beyond) is checked along the ray from the centre
#: c at ``c + t (v - c)`` for each t of :data:`CORNER_RAY_FRACTIONS`, and
#: :data:`CORNER_CHAIN_POINTS` hit-and-run points (one mixing step each) started at t = 0.98
#: explore the corner around it.
CORNER_RAY_FRACTIONS = (0.8, 0.9, 0.95, 0.98, 0.99, 0.995, 0.999)
CORNER_CHAIN_POINTS, CORNER_MAX_VERTICES = 8, 20_000
#: Certification's sample seeds start here (``RandomGenerator`` takes 32-bit seeds): audits and
#: tests that use smaller seeds never repeat its points.
CERTIFY_SEED_BASE = 1_000_000_000


def regions_path(segment: int, model_dir: Path) -> Path:
    """Where segment ``segment``'s regions live: ``<model_dir>/regions/segment_N.yaml``."""
    return Path(model_dir) / "regions" / f"segment_{move_number(segment)}.yaml"


def region_query(cell: Cell, segment: int) -> CellQuery:
    """The query a move's regions are grown and certified in, so that they hold for any task of
    the move: the object it carries held, and each object standing on a spot as a box (a fixed
    object named ``"<object> envelope"``) around every placement in the spot's box, its full
    height included (the textile cell: the bobbin held in segment 2; a box over Region 1 or 2 in
    segments 1 and 3). No margin."""
    move = cell.config.move(int(segment))
    objects, fixed = cell.config.objects, []
    for name, spot in move.standing:
        lo_off, hi_off = objects[name].footprint()
        box = cell.config.spots[spot]
        low = np.asarray(box.low, dtype=float) + lo_off
        high = np.asarray(box.high, dtype=float) + hi_off
        fixed.append(
            FixedObject(f"{name} envelope", Shape("box", tuple((high - low).tolist())), ObjectPose(tuple(((low + high) / 2).tolist())))
        )
    attached = objects[move.carried].held() if move.carried is not None else None
    return CellQuery(attached=attached, fixed=tuple(fixed))


def seed_configurations(cell: Cell, segment: int) -> list[np.ndarray]:
    """Seeds (rad) along the taught routes of :data:`SEED_TASKS` tasks of the segment, then the
    starts and goals of :data:`END_SEED_TASKS` more."""
    seg = cell.config.move(int(segment)).number
    sampler = TaskSampler(cell, SEED, id_prefix="regions")
    seeds: list[np.ndarray] = []
    for k in range(SEED_TASKS):
        task = sampler.sample(seg)
        route = taught_route(cell, task, seed=k)
        knots = route.knots if route.knots is not None else np.array([task.start_q, task.goal_q])
        for a, b in zip(knots[:-1], knots[1:]):
            n = max(1, int(np.ceil(np.linalg.norm(b - a) / ROUTE_SEED_STEP)))
            seeds.extend(a + (b - a) * (i / n) for i in range(n))
        seeds.append(knots[-1])
    for _ in range(END_SEED_TASKS):
        task = sampler.sample(seg)
        seeds.extend([task.goal_q, task.start_q])
    return seeds


@dataclass
class PartialRegion:
    """A seed's region whose certification stopped at its deadline: the polytope ``A q <= b``
    (rad) as its cuts left it, and the round to go on with. Every round draws its samples from
    (seed, round) alone, so going on from here gives the region an uninterrupted one gives."""

    seed: int
    A: np.ndarray
    b: np.ndarray
    round: int
    #: The Chebyshev centre of the region before its cuts (rad): every cut faces away from it.
    centre: np.ndarray

    def as_dict(self) -> dict:
        return {"seed": self.seed, "round": self.round, "A": self.A.tolist(), "b": self.b.tolist(), "centre": self.centre.tolist()}

    @classmethod
    def from_dict(cls, d: dict) -> PartialRegion:
        return cls(
            int(d["seed"]),
            np.array(d["A"], dtype=float),
            np.array(d["b"], dtype=float),
            int(d["round"]),
            np.array(d["centre"], dtype=float),
        )


@dataclass
class RegionSet:
    """A segment's regions and where their growth stands.

    Attributes:
        segment: the segment.
        regions: the certified regions by name.
        seconds: the growth's time, over every session of it (s).
        skipped_seeds: seeds already inside a region, in collision, or whose region could not be certified.
        next_seed: the first seed not yet tried; the growth is complete when it is ``seeds``.
        seeds: how many seeds the growth tries (:func:`seed_configurations`).
        domain_radius: the half-width (rad) of the box about each seed that bounds its region
            (:func:`growth_domain`); None: the joint limits alone.
        partial: the region of seed ``next_seed`` whose certification the time budget stopped,
            to go on with when the growth resumes (None: none).
    """

    segment: int
    regions: dict[str, HPolyhedron]
    seconds: float
    skipped_seeds: int
    next_seed: int = 0
    seeds: int = 0
    domain_radius: float | None = None
    partial: PartialRegion | None = None

    @property
    def complete(self) -> bool:
        """Every seed was tried."""
        return self.next_seed >= self.seeds


def growth_domain(cell: Cell, seed: np.ndarray, radius: float | None) -> HPolyhedron:
    """The set a seed's region may grow in (rad): the joint limits, intersected with the box
    ``seed +- radius`` on every joint when ``radius`` is given.

    Why bound it: on the 7-joint machine-tending arm a region grown within the whole joint range
    had about 200 faces and 20,000 vertices, and its certification cut it for 40 rounds (30
    minutes) without a free round; bounded to +-0.5 rad, IrisZo took 1 s and the certification
    under a minute (2026-12-16). Smaller regions need more of them to cover a move."""
    lo, hi = cell.lower_limits, cell.upper_limits
    if radius is not None:
        if not (np.isfinite(radius) and radius > 0):
            raise ValueError(f"the domain radius must be a positive angle in rad, got {radius!r}.")
        lo, hi = np.maximum(lo, seed - radius), np.minimum(hi, seed + radius)
    return HPolyhedron.MakeBox(lo, hi)


class SeedGrowth:
    """One seed's region: grown with ``IrisZo`` from the seed, scaled by
    :data:`CERTIFY_SHRINK` about its centre and certified (:func:`certify_region`, its sample
    seeds drawn from the seed's index, so that a region does not depend on the regions before
    it). A worker process holds one between seeds.

    Args:
        cell: the cell.
        segment: the move whose regions grow (:func:`region_query` is their state).
        domain_radius: bounds each region to the box of +- this (rad) about its seed
            (:func:`growth_domain`); None: the joint limits.
        certify: :func:`certify_region`'s sample counts, overridden.
        threads: threads of IrisZo and of the certification's batch checks (None: Drake's
            default, every core; 1: this thread alone, for a worker beside others).
        on_round: called with (seed index, round) as each certification round starts.
    """

    def __init__(
        self,
        cell: Cell,
        segment: int,
        *,
        domain_radius: float | None = None,
        certify: dict | None = None,
        threads: int | None = None,
        on_round: Callable[[int, int], None] | None = None,
    ) -> None:
        from pydrake.common import Parallelism

        self.on_round = on_round
        self.cell, self.segment, self.domain_radius, self.certify = cell, int(segment), domain_radius, dict(certify or {})
        self.query = region_query(cell, segment)
        self.options = IrisZoOptions()
        self.options.sampled_iris_options.random_seed = SEED
        if threads is not None:
            self.options.sampled_iris_options.parallelism = Parallelism(int(threads))
        self.parallelize = threads is None or threads > 1

    def grow(
        self,
        index: int,
        q: np.ndarray,
        seconds_left: float | None = None,
        cancelled: Callable[[], bool] | None = None,
        partial: PartialRegion | None = None,
    ) -> tuple[np.ndarray, np.ndarray] | None:
        """The certified region of seed ``index`` at ``q`` (rad) as ``(A, b)`` of ``A q <= b``, or
        None when it could not be certified; with ``partial`` (of this seed), its certification
        goes on where a deadline stopped it (no IrisZo growth).

        Raises:
            OutOfTime: ``seconds_left`` (from this call) ran out before a certification round
                (the first round of a call always runs; an IrisZo growth is not cut short:
                Drake's IrisZo takes no stop condition).
            GrowthCancelled: ``cancelled`` said True between certification stages.
        """
        if partial is not None and partial.seed == int(index):
            region, start, centre = HPolyhedron(partial.A, partial.b), partial.round, partial.centre
        else:
            with self.cell.checker_for(self.query) as checker:
                grown = IrisZo(
                    checker, Hyperellipsoid.MakeHypersphere(0.01, q), growth_domain(self.cell, q, self.domain_radius), self.options
                )
            region, start, centre = scaled_about_centre(grown, CERTIFY_SHRINK), 0, None
        deadline = None if seconds_left is None else time.perf_counter() + seconds_left
        on_round = self.on_round
        certified = certify_region(
            self.cell,
            region,
            self.query,
            seed=int(index),
            deadline=deadline,
            parallelize=self.parallelize,
            cancelled=cancelled,
            start_round=start,
            centre=centre,
            on_round=None if on_round is None else (lambda r: on_round(int(index), r)),
            **self.certify,
        )
        return None if certified is None else (certified.A(), certified.b())

    def outcome(
        self,
        index: int,
        q: np.ndarray,
        seconds_left: float | None = None,
        cancelled: Callable[[], bool] | None = None,
        partial: PartialRegion | None = None,
    ) -> Any:
        """:meth:`grow`'s result as a worker reports it (:data:`SeedOutcome`)."""
        try:
            grown = self.grow(index, q, seconds_left, cancelled, partial)
        except OutOfTime as stopped:
            return PartialRegion(int(index), stopped.region.A(), stopped.region.b(), stopped.round, stopped.centre)
        except GrowthCancelled:
            return GrowthEnd.CANCELLED
        return GrowthEnd.NOT_CERTIFIED if grown is None else GrownRegion(*grown)


@dataclass(frozen=True)
class GrownRegion:
    """A seed's certified region, ``{q : A q <= b}`` (rad), as plain arrays a worker can send."""

    A: np.ndarray
    b: np.ndarray

    def polyhedron(self) -> HPolyhedron:
        """The region as Drake's ``HPolyhedron``."""
        return HPolyhedron(self.A, self.b)


class GrowthEnd(enum.Enum):
    """How a seed's growth ended without a region."""

    NOT_CERTIFIED = "not certified"  # certification cut it below the size kept, or it held no seed
    CANCELLED = "cancelled"  # stopped between certification stages: another seed's region covers it


#: What a seed's growth came to, as :class:`SeedGrowth` workers report it: a certified region,
#: a :class:`PartialRegion` (its deadline stopped its certification: it goes on when the
#: growth resumes) or how it ended without one.
SeedOutcome = GrownRegion | PartialRegion | GrowthEnd


def domain_words(radius: float | None) -> str:
    """How a growth with ``domain_radius`` bounds its regions, in words (for messages)."""
    return "the joint limits" if radius is None else f"+-{radius:g} rad about each seed"


def scaled_about_centre(region: HPolyhedron, factor: float) -> HPolyhedron:
    """``region`` scaled by ``factor`` (0 < factor <= 1) about its Chebyshev centre c: the set
    {c + factor * (q - c) : q in region}, so every face moves towards c by (1 - factor) times its
    distance from c (rad)."""
    if not 0.0 < factor <= 1.0:
        raise ValueError(f"factor must be in (0, 1], got {factor!r}.")
    c = region.ChebyshevCenter()
    A, b = region.A(), region.b()
    return HPolyhedron(A, A @ c + factor * (b - A @ c))


def sample_region(region: HPolyhedron, n: int, seed: int) -> np.ndarray:
    """``n`` points (rad) from ``region`` by hit-and-run from its Chebyshev centre (seeded)."""
    generator = RandomGenerator(int(seed))
    q = region.ChebyshevCenter()
    points = np.empty((n, region.ambient_dimension()))
    for i in range(n):
        q = region.UniformSample(generator, q, 10)
        points[i] = q
    return points


def sample_chains(region: HPolyhedron, chains: int, first_seed: int, points: int) -> np.ndarray:
    """``chains`` :func:`sample_region` chains of ``points`` points each (rad), chain c seeded
    ``first_seed + c``, stacked."""
    return np.vstack([sample_region(region, points, first_seed + c) for c in range(chains)])


#: Points in one chain of :func:`audit_regions`, the length of the shipped-region test's chain.
AUDIT_CHAIN_POINTS = 1000


def audit_regions(cell: Cell, segment: int, regions: dict[str, HPolyhedron], *, chains: int, seed: int) -> dict[str, int]:
    """Colliding points (no margin) per region of ``segment``, in its bobbin envelope, among
    ``chains`` hit-and-run chains of :data:`AUDIT_CHAIN_POINTS` points from each region's centre
    (chain c of the k-th region seeded ``seed + chains * k + c``); regions with none are left
    out, so ``{}`` means every sampled point was free."""
    if chains < 1:
        raise ValueError(f"chains must be a positive count, got {chains!r}.")
    colliding = {}
    query = region_query(cell, segment)
    for k, (name, region) in enumerate(regions.items()):
        points = sample_chains(region, chains, seed + chains * k, AUDIT_CHAIN_POINTS)
        hits = int(cell.in_collision_batch(points, query).sum())
        if hits:
            colliding[name] = hits
    return colliding


def certify_regions(cell: Cell, segment: int, regions: dict[str, HPolyhedron], *, seed: int = 0, progress=None) -> dict[str, HPolyhedron]:
    """:func:`certify_region` every region of ``segment`` again (in its bobbin envelope) with
    sample seeds offset by ``seed``; the regions that could not be certified are left out.
    ``progress`` is called with (done, regions) after each region."""
    out = {}
    query = region_query(cell, segment)
    for k, (name, region) in enumerate(regions.items()):
        certified = certify_region(cell, region, query, seed=seed + k)
        if certified is not None:
            out[name] = certified
        if progress is not None:
            progress(k + 1, len(regions))
    return out


class OutOfTime(Exception):
    """:func:`certify_region` reached its deadline before a round passed: ``region`` (the
    polytope as the cuts left it) and ``round`` (the next round), to go on with."""

    def __init__(self, message: str, region: HPolyhedron, round_: int, centre: np.ndarray) -> None:
        super().__init__(message)
        self.region, self.round, self.centre = region, round_, centre


class GrowthCancelled(Exception):
    """:func:`certify_region` was told to stop (its ``cancelled`` said so)."""


def certify_region(
    cell: Cell,
    region: HPolyhedron,
    query: CellQuery,
    *,
    seed: int,
    samples: int = CERTIFY_SAMPLES,
    chains: int = CERTIFY_CHAINS,
    edges: int = CERTIFY_EDGES,
    dense_samples: int = CERTIFY_DENSE_SAMPLES,
    deadline: float | None = None,
    parallelize: bool = True,
    cancelled: Callable[[], bool] | None = None,
    start_round: int = 0,
    centre: np.ndarray | None = None,
    on_round: Callable[[int], None] | None = None,
) -> HPolyhedron | None:
    """``region`` with its colliding parts cut off. A round samples it in three stages, each with
    fresh seeds (no round repeats an earlier one's points), the next only if the last found no
    collision:

    1. its corners (:func:`corner_samples`), checked without a margin;
    2. ``samples`` points (``chains`` hit-and-run chains) and ``edges`` straight edges between
       them, counted as colliding when they collide in ``query`` (its objects: e.g.
       :func:`region_query`) or come closer than :data:`CERTIFY_MARGIN` (m) to the environment;
    3. ``dense_samples`` more points (chains of :data:`AUDIT_CHAIN_POINTS`) checked for
       collision without the margin.

    Each colliding configuration x, nearest the Chebyshev centre c first, is cut off by the plane
    through it facing away from c, ``(x - c) . q <= (x - c) . x`` less :data:`CUT_BACKOFF`
    (one that an earlier cut of the round removed already adds none), and a new round starts,
    at most :data:`MAX_CUTS` of them; None if the region is still not free or its centre
    collides. The region returned passed a whole round, all three stages, with no point or edge
    colliding. With a ``deadline`` (``time.perf_counter()`` seconds) a round that would start
    after it raises :class:`OutOfTime` instead (the first round of a call always runs), which
    holds the region, the round and the centre to go on with: ``start_round`` and ``centre`` go
    on with such a region (``region`` then is the one it holds), giving what an uninterrupted
    call gives. ``on_round``
    is called with each round's number as it starts. ``parallelize``: the batch checks use every
    core (False: this thread only, for a worker beside others); it changes no outcome.
    ``cancelled`` is asked before each stage; when it says True, :class:`GrowthCancelled` is
    raised (a growth that is no longer needed)."""
    plain, with_margin = query.with_margin(0.0), query.with_margin(CERTIFY_MARGIN)
    if centre is None:
        centre = region.ChebyshevCenter()
        if cell.in_collision(centre, with_margin):
            return None
    pairs = np.random.default_rng(seed).permutation(samples)[: 2 * edges].reshape(-1, 2)
    dense_chains = max(1, dense_samples // AUDIT_CHAIN_POINTS) if dense_samples > 0 else 0
    per_round = 1 + chains + dense_chains  # seeds a round uses
    for round_ in range(int(start_round), MAX_CUTS + 1):
        if deadline is not None and round_ > start_round and time.perf_counter() >= deadline:
            raise OutOfTime(f"certification stopped at its deadline before round {round_}", region, round_, centre)
        if on_round is not None:
            on_round(round_)
        first = CERTIFY_SEED_BASE + (MAX_CUTS + 1) * per_round * seed + per_round * round_
        _stop_if_cancelled(cancelled, round_)
        points = corner_samples(region, seed=first)
        bad = list(points[cell.in_collision_batch(points, plain, parallelize=parallelize)])
        if not bad:
            _stop_if_cancelled(cancelled, round_)
            bad = _colliding_samples(cell, region, with_margin, first + 1, samples, chains, pairs, parallelize)
        if not bad and dense_chains:
            _stop_if_cancelled(cancelled, round_)
            points = sample_chains(region, dense_chains, first + 1 + chains, AUDIT_CHAIN_POINTS)
            bad = list(points[cell.in_collision_batch(points, plain, parallelize=parallelize)])
        if not bad:
            return region
        cut = _cut_off(region, bad, centre)
        if cut is None:
            return None
        region = cut
    return None


def _cut_off(region: HPolyhedron, bad: list[np.ndarray], centre: np.ndarray) -> HPolyhedron | None:
    """``region`` with each colliding configuration of ``bad`` cut off by the plane through it
    facing away from ``centre`` (nearest first; one an earlier cut removed adds none), less
    :data:`CUT_BACKOFF`; None when a point is the centre, or the cut region is empty or loses
    the centre."""
    rows: list[np.ndarray] = []
    rhs: list[float] = []
    for x in sorted(bad, key=lambda x: float(np.linalg.norm(x - centre))):
        if any(row @ x > limit for row, limit in zip(rows, rhs)):
            continue  # an earlier cut of this round (nearer the centre) removed it already
        a = x - centre
        n = float(np.linalg.norm(a))
        if n < 1e-9:
            return None
        rows.append(a / n)
        rhs.append(float(a @ x) / n - CUT_BACKOFF)
    cut = HPolyhedron(np.vstack([region.A(), rows]), np.concatenate([region.b(), rhs]))
    return None if cut.IsEmpty() or not cut.PointInSet(centre) else cut


def _stop_if_cancelled(cancelled: Callable[[], bool] | None, round_: int) -> None:
    if cancelled is not None and cancelled():
        raise GrowthCancelled(f"certification cancelled in round {round_}")


def corner_samples(region: HPolyhedron, *, seed: int) -> np.ndarray:
    """Configurations (rad) in the corners of ``region``: for every vertex v (at most
    :data:`CORNER_MAX_VERTICES`, a subset drawn with ``seed`` beyond), the points
    ``c + t (v - c)`` for t in :data:`CORNER_RAY_FRACTIONS` (c its Chebyshev centre) and
    :data:`CORNER_CHAIN_POINTS` hit-and-run points, one mixing step each, from t = 0.98."""
    centre = region.ChebyshevCenter()
    vertices = VPolytope(region).vertices().T
    rng = np.random.default_rng(seed)
    if len(vertices) > CORNER_MAX_VERTICES:
        vertices = vertices[rng.choice(len(vertices), CORNER_MAX_VERTICES, replace=False)]
    fractions = np.asarray(CORNER_RAY_FRACTIONS)
    rays = centre + fractions[None, :, None] * (vertices - centre)[:, None, :]
    generator = RandomGenerator(int(seed))
    chains = np.empty((len(vertices), CORNER_CHAIN_POINTS, len(centre)))
    for i, v in enumerate(vertices):
        q = centre + 0.98 * (v - centre)
        for j in range(CORNER_CHAIN_POINTS):
            q = region.UniformSample(generator, q, 1)
            chains[i, j] = q
    return np.vstack([rays.reshape(-1, len(centre)), chains.reshape(-1, len(centre))])


def _colliding_samples(
    cell: Cell,
    region: HPolyhedron,
    query: CellQuery,
    first_seed: int,
    samples: int,
    chains: int,
    pairs: np.ndarray,
    parallelize: bool = True,
) -> list[np.ndarray]:
    """Configurations (rad) that collide in ``query`` among ``samples`` points of ``region``
    (``chains`` chains seeded from ``first_seed``) and, for each colliding edge of ``pairs``
    (index pairs into the points), its first colliding configuration at the cell's edge step."""
    points = sample_chains(region, chains, first_seed, samples // chains)
    bad = list(points[cell.in_collision_batch(points, query, parallelize=parallelize)])
    edges = [(points[i], points[j]) for i, j in pairs]
    for i, j in pairs[~cell.edges_collision_free(edges, query, parallelize=parallelize)]:
        qs = np.linspace(points[i], points[j], max(2, int(np.ceil(np.linalg.norm(points[j] - points[i]) / cell.edge_step)) + 1))
        hits = np.flatnonzero(cell.in_collision_batch(qs, query))
        if hits.size:
            bad.append(qs[hits[0]])
    return bad


def save_regions(regions: dict[str, HPolyhedron], path: Path, *, fingerprint: str, growth: RegionSet | None = None) -> None:
    """Write ``regions`` as Drake's IRIS-regions YAML and, beside it, the fingerprint of the
    cell they were made for (:func:`regions_meta_path`) and, for a growth, where it stands (so
    an interrupted or budgeted growth resumes: :func:`load_growth`), both atomically."""
    from planning.files import atomic_path, write_json_atomic

    with atomic_path(path) as tmp:
        SaveIrisRegionsYamlFile(tmp, regions)
    meta: dict = {FINGERPRINT_KEY: fingerprint, "regions": len(regions)}
    if growth is not None:
        meta["growth"] = {
            "next_seed": growth.next_seed,
            "seeds": growth.seeds,
            "skipped_seeds": growth.skipped_seeds,
            "seconds": round(growth.seconds, 3),
            "complete": growth.complete,
            "domain_radius": growth.domain_radius,
            "partial": None if growth.partial is None else growth.partial.as_dict(),
        }
    write_json_atomic(regions_meta_path(path), meta)


def load_growth(segment: int, model_dir: Path, *, fingerprint: str) -> RegionSet | None:
    """The growth saved in ``model_dir`` for ``segment`` if it was made for this cell and left
    incomplete (budget, Ctrl-C), to resume; None otherwise."""
    import json

    path = regions_path(segment, model_dir)
    meta_path = regions_meta_path(path)
    if not (path.is_file() and meta_path.is_file()):
        return None

    meta = json.loads(meta_path.read_text())
    growth = meta.get("growth")
    if meta.get(FINGERPRINT_KEY) != fingerprint or not growth or growth.get("complete"):
        return None
    regions = load_regions(segment, model_dir, fingerprint=fingerprint) if meta.get("regions") else {}
    return RegionSet(
        move_number(segment),
        regions,
        float(growth["seconds"]),
        int(growth["skipped_seeds"]),
        int(growth["next_seed"]),
        int(growth["seeds"]),
        None if growth.get("domain_radius") is None else float(growth["domain_radius"]),
        PartialRegion.from_dict(growth["partial"]) if growth.get("partial") else None,
    )


class RegionFileError(ValueError):
    """A region file cannot be used; the message names it and says how to remake it."""


def load_regions(segment: int, model_dir: Path, *, fingerprint: str | None = None) -> dict[str, HPolyhedron]:
    """The regions of ``segment`` in the cell folder ``model_dir``, which must have been made for
    the cell whose fingerprint is ``fingerprint`` (:attr:`Cell.fingerprint`), by default
    the fingerprint of the cell in ``model_dir`` as it is now.

    Raises:
        FileNotFoundError: there are none; the message says how to make them.
        planning.cell.fingerprint.StaleArtifactError: made for another cell.
        RegionFileError: the file is damaged or holds no region.
    """
    path = regions_path(segment, model_dir)
    seg = move_number(segment)
    command = f"cell-regions --models {model_dir} --segment {seg}"
    if not path.is_file():
        raise FileNotFoundError(f"no regions at {path}; compute them with `{command}`.")
    import json

    from planning.cell.config import load_cell_config

    if fingerprint is None:
        fingerprint = cell_fingerprint(load_cell_config(model_dir))
    meta = regions_meta_path(path)
    try:
        found = fingerprint_of(json.loads(meta.read_text())) if meta.is_file() else None
    except (OSError, ValueError, AttributeError):
        found = None
    check_artifact(path, found, fingerprint, command, "region file")
    remake = f"restore the file, or grow the regions again with `{command}`"
    try:
        regions = dict(LoadIrisRegionsYamlFile(path))
    except Exception as exc:  # Drake's YAML reader raises RuntimeError or its own types
        raise RegionFileError(
            f"{path} cannot be read as IRIS regions ({type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''}); {remake}."
        ) from None
    if not regions:
        raise RegionFileError(f"{path} holds no regions; {remake}.")
    return regions


def coverage(regions: dict[str, HPolyhedron], tasks: list[Task]) -> tuple[float, float]:
    """Fractions of the tasks' starts and of their goals inside the union of ``regions``."""

    def inside(q: np.ndarray) -> bool:
        return any(r.PointInSet(q) for r in regions.values())

    if not tasks:
        return float("nan"), float("nan")
    return (float(np.mean([inside(t.start_q) for t in tasks])), float(np.mean([inside(t.goal_q) for t in tasks])))


def frozen_set_coverage(cell: Cell, segment: int, regions: dict[str, HPolyhedron]) -> tuple[float, float]:
    """:func:`coverage` over the segment's frozen test set."""
    return coverage(regions, load_test_set(segment, cell=cell))
