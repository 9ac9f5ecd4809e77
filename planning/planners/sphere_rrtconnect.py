"""RRT-Connect searched over the cell's sphere model, compiled: ``rrtconnect-fast``.

The search loop (sampling, nearest neighbours by a linear scan, extension and greedy connection,
as OMPL's RRTConnect does) and its edge checks run compiled with numba over a
:class:`planning.spheres.model.SphereScene`: the robot as conservative spheres, the scene and the
task's objects as primitives, the planning margin kept from the environment. A state the
spheres call free is free for Drake, so the search never needs the Python callback per state
that OMPL's bindings cost (:mod:`planning.spheres`).

An end the spheres cannot call free (their covering sticks out past a link that clears an
obstacle, or the end is a benchmark's grasp inside the margin) is left first: along the TCP's
straight moves (backing out of a grasp) to the farthest state the spheres call free, else along
random directions, else by a small tree grown with Drake's verdicts. Every state of those edges
that the spheres do not call free is judged by the rule every OMPL planner's states are
(:class:`planning.planners.validity.EndRelaxedValidity`); the search joins the escapes' ends.
The path is returned raw, and the harness shortcuts, times and certifies it with the Drake
geometry like every other planner's: the spheres only guide.

Deterministic for a seed (numba's own generator, seeded in the compiled loop); stopped by its
check budget (sphere states and Drake states together), never by the clock.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from planning.cell.query import EMPTY_QUERY, CellQuery
from planning.planners.base import Planner, PlannerOptions, PlannerUnavailable, PlanResult, count, distance, step
from planning.planners.validity import END_RELAX_RADIUS, EndRelaxedValidity
from planning.spheres.kernels import edge_states_free, rrt_connect, state_free, workspace
from planning.spheres.model import DEFAULT_MAX_SPHERES, DEFAULT_TOLERANCE, sphere_model
from planning.tasks import Task

#: How many random directions an end is left along (after the TCP's straight moves) before its
#: escape fails.
ESCAPE_DIRECTIONS = 32
#: Distances (fractions of twice END_RELAX_RADIUS) tried along each random direction, nearest first
#: (the farthest of a free run is taken).
ESCAPE_FRACTIONS = (0.1, 0.2, 0.4, 0.6, 0.8, 1.0)
#: How far the TCP moves (m) along each of its straight escape moves, nearest first (the farthest
#: of a free run is taken).
ESCAPE_TRAVEL = (0.01, 0.02, 0.04, 0.06, 0.08, 0.12)
#: How far (rad) inside the joint limits an escape's or a retreat's end stays: a waypoint on a
#: limit, with the path turning away from it, makes the timed cubic fit overshoot the limit
#: (MotionBenchMaker's UR5 problems start and end within 3 mrad of +-pi).
LIMIT_ROOM = 0.01
#: Checks the plain search gets before it starts again from trees seeded with each end's retreat
#: moves (an end the spheres call free can sit in a pocket the trees cannot grow out of: a grasp
#: between the objects it reaches for).
FIRST_TRY_CHECKS = 20_000
#: The escape tree's Drake checks at most, its reach around the end (rad, per joint) and step (rad).
ESCAPE_CHECKS = 4000
ESCAPE_REACH = 1.0
ESCAPE_STEP = 0.1


@dataclass(frozen=True)
class SphereRrtConnectOptions(PlannerOptions):
    """Options of :class:`SphereRrtConnect`.

    Attributes:
        max_checks: stop after this many state checks (spheres and Drake together).
        extend_range: the extension range (rad); OMPL's default (0.2 x the joint box's
            diagonal) when None.
        resolution: edge-check step (rad); the cell's edge step (or the raw-check step near an
            end inside the margin, for the Drake-checked escapes) when None.
        margin: clearance (m) kept from the environment; the cell's ``planning_margin`` when None.
        tolerance: how far a sphere may stick out past its link's collision shape (m), where
            ``max_spheres`` allow.
        max_spheres: the most spheres one collision shape gets.
    """

    max_checks: int = count(1000000, least=1)
    extend_range: float | None = step()
    resolution: float | None = step()
    margin: float | None = distance()
    tolerance: float = DEFAULT_TOLERANCE
    max_spheres: int = count(DEFAULT_MAX_SPHERES, least=1)

    def __post_init__(self) -> None:
        if not (isinstance(self.tolerance, (int, float)) and 0.0 < float(self.tolerance) < 1.0):
            raise ValueError(f"tolerance must be a distance in m in (0, 1), got {self.tolerance!r}.")
        super().__post_init__()


class SphereRrtConnect(Planner):
    """RRT-Connect over the sphere model, compiled (options: :class:`SphereRrtConnectOptions`)."""

    options_class = SphereRrtConnectOptions
    options: SphereRrtConnectOptions

    def __init__(self, cell, **options) -> None:
        super().__init__(cell, **options)
        self.margin = self._resolve_margin()
        #: The cell's sphere model (built, or read from the cell folder's cache, on first use).
        self.model = sphere_model(cell, tolerance=float(self.options.tolerance), max_spheres=self.options.max_spheres)

    def prepare(self, segment: int) -> None:
        """Load the compiled kernels, and refuse a robot the sphere model cannot search: one whose spheres make two of its own
        links touch at the home configuration, where Drake's geometry keeps them apart (links
        that sit closer together than the covering sticks out, as the MotionBenchMaker UR5's
        forearm and wrist do; every state near such a pose would be blocked)."""
        cell = self.cell
        scene = self.model.scene(EMPTY_QUERY)
        S, work = scene.arrays, workspace(scene.arrays)
        # Load the compiled kernels now (numba reads its cache on a function's first call, which
        # would otherwise be timed as the first trial's planning).
        lower, upper = cell.lower_limits.astype(float), cell.upper_limits.astype(float)
        rrt_connect(cell.home[None], cell.home[None], lower, upper, 0.1, cell.edge_step, 1, 0, S, *work)
        edge_states_free(cell.home, cell.home, cell.edge_step, S, *work)
        move = cell.config.move(segment)
        if move.carried is not None:  # and cover the carried object (remembered for every task)
            self.model.scene(CellQuery(attached=cell.config.objects[move.carried].held()))
        if cell.in_collision(cell.home, EMPTY_QUERY) or state_free(cell.home, S, *work):
            return
        pairs = scene.touching_pairs(cell.home)
        named = ", ".join(f"{a} with {b}" for a, b in pairs[:3]) or "its shapes and the scene"
        raise PlannerUnavailable(
            f"the sphere model of this robot (covering tolerance {self.options.tolerance * 1e3:g} mm, at most "
            f"{self.options.max_spheres} spheres a shape) makes {named} touch at the home configuration, where "
            "Drake's geometry keeps them apart: these links sit closer together than the spheres stick out, so "
            "the search would be blocked near every pose; plan this cell with rrtconnect (Drake's exact geometry)."
        )

    def _tcp_directions(self, end: np.ndarray) -> list[np.ndarray]:
        """Joint-space directions that move the TCP straight along the world's and its own axes
        from ``end``, each scaled to move it 1 m a unit (J+ e): a grasp is left by backing out.
        A joint within 2 :data:`LIMIT_ROOM` of a limit is turned inward in the null space of
        the TCP's translation (the TCP still moves straight), by 2 :data:`LIMIT_ROOM` over the
        first of :data:`ESCAPE_TRAVEL`: a retreat that kept it on the limit would end there."""
        cell = self.cell
        J = cell.tcp_jacobian(end)
        R = cell.tcp_pose(end).rotation().matrix()
        pinv = np.linalg.pinv(J)
        null = np.eye(cell.num_joints) - pinv @ J
        turn = np.zeros(cell.num_joints)
        rate = 2 * LIMIT_ROOM / ESCAPE_TRAVEL[0]  # rad of the joint per m of the TCP
        for j in range(cell.num_joints):
            inward = (
                1.0 if end[j] < cell.lower_limits[j] + 2 * LIMIT_ROOM else -1.0 if end[j] > cell.upper_limits[j] - 2 * LIMIT_ROOM else 0.0
            )
            if inward and null[j, j] > 0.1:
                turn += inward * rate * null[:, j] / null[j, j]
        out = []
        for axis in (*np.eye(3), *R.T):
            for sign in (1.0, -1.0):
                u = pinv @ (sign * axis)
                moved = float(np.linalg.norm(J @ u))
                if moved > 1e-9:
                    out.append(u / moved + turn)
        return out

    def _escape_directions(self, end: np.ndarray, rng: np.random.Generator) -> list[tuple[np.ndarray, tuple[float, ...]]]:
        """Joint-space directions to leave ``end`` along, each with its distances (rad): first
        the TCP's straight moves (:meth:`_tcp_directions`, by :data:`ESCAPE_TRAVEL` m), then
        random ones (up to twice :data:`END_RELAX_RADIUS`)."""
        out: list[tuple[np.ndarray, tuple[float, ...]]] = [(u, ESCAPE_TRAVEL) for u in self._tcp_directions(end)]
        n = self.cell.num_joints
        for _ in range(ESCAPE_DIRECTIONS):
            u = rng.normal(size=n)
            out.append((u / np.linalg.norm(u), tuple(2 * END_RELAX_RADIUS * f for f in ESCAPE_FRACTIONS)))
        return out

    @staticmethod
    def _edge_valid(q1: np.ndarray, q2: np.ndarray, step: float, S, work, validity: EndRelaxedValidity) -> bool:
        """Whether every state of the edge ``q1`` -> ``q2`` (``q1`` excluded) at ``step`` (rad)
        apart is valid: free for the spheres (so for Drake, margin kept), or else valid for
        Drake's rule (:class:`EndRelaxedValidity`), asked for the states the spheres do not
        call free only (the one nearest ``q2`` first)."""
        qs, free = edge_states_free(q1, q2, step, S, *work)
        order = np.flatnonzero(~free)
        return all(validity(qs[i]) for i in (*order[-1:], *order[:-1]))

    def _has_room(self, q: np.ndarray) -> bool:
        """Whether ``q`` (rad) lies :data:`LIMIT_ROOM` inside every joint's limits."""
        room = np.minimum(LIMIT_ROOM, 0.25 * (self.cell.upper_limits - self.cell.lower_limits))
        return bool(np.all(q >= self.cell.lower_limits + room) and np.all(q <= self.cell.upper_limits - room))

    def _farther(
        self, q: np.ndarray, end: np.ndarray, u: np.ndarray, distances: tuple[float, ...], S, work
    ) -> tuple[np.ndarray | None, int]:
        """The farthest state ``end + s u`` of ``distances`` (or ``q`` itself) reached from ``q``
        along states the spheres call free that keeps :data:`LIMIT_ROOM` from the joint limits
        (None if none does), and the states checked: an escape leaves room for the search (a
        grasp's first free state can sit in a pocket the trees cannot grow out of)."""
        step = float(self.options.resolution or self.cell.edge_step)
        best = q if self._has_room(q) else None
        checks = 0
        for s in distances:
            nxt = end + s * u
            if not self.cell.within_limits(nxt):
                break
            free = edge_states_free(q, nxt, step, S, *work)[1]
            checks += len(free)
            if not free.all():
                break
            q = nxt
            if self._has_room(q):
                best = q
        return best, checks

    def _retreats(self, root: np.ndarray, S, work) -> tuple[np.ndarray, int]:
        """Seeds for a tree rooted at ``root`` (free for the spheres): the farthest state the
        spheres call free along each of the TCP's straight moves (by :data:`ESCAPE_TRAVEL` m),
        those that moved, (k, n); and the states checked."""
        seeds, checks = [], 0
        for u in self._tcp_directions(root):
            q, c = self._farther(root, root, u, ESCAPE_TRAVEL, S, work)
            checks += c
            if q is not None and not np.array_equal(q, root):
                seeds.append(q)
        return np.array(seeds).reshape(-1, self.cell.num_joints), checks

    def _escape(
        self, end: np.ndarray, S, work, validity: EndRelaxedValidity, rng: np.random.Generator, *, boxed: bool = False
    ) -> np.ndarray | None:
        """States from ``end`` to one the spheres call free, every edge between them valid for
        Drake (``end`` alone if the spheres call it free, unless ``boxed``: free, but with no
        free retreat); None if none is found within :data:`ESCAPE_CHECKS` of Drake's checks.
        First the straight moves of :meth:`_escape_directions`; then a tree grown from ``end``
        with Drake's verdicts."""
        if not boxed and state_free(end, S, *work):
            return end[None]
        cell = self.cell
        step = validity.step(self.options.resolution)
        for u, distances in self._escape_directions(end, rng):
            for k, s in enumerate(distances):
                q = end + s * u
                if not cell.within_limits(q):
                    break  # no clipping: a state on a limit leaves no room for the timed fit
                if not any(self._has_room(end + r * u) for r in distances[k:]):
                    break  # this direction ends on a limit: the next direction
                if state_free(q, S, *work):
                    if self._edge_valid(end, q, step, S, work, validity):
                        farther = self._farther(q, end, u, distances[k + 1 :], S, work)[0]
                        if farther is not None:
                            return np.array([end, farther])
                    break  # this direction's edge collides, or ends on a limit: the next direction
        nodes, parents = [end], [-1]
        stop = validity.checks + ESCAPE_CHECKS
        room = np.minimum(LIMIT_ROOM, 0.25 * (cell.upper_limits - cell.lower_limits))
        for _ in range(10 * ESCAPE_CHECKS):  # each round asks Drake at least once, or returns
            if validity.checks >= stop:
                break
            target = rng.uniform(
                np.maximum(end - ESCAPE_REACH, cell.lower_limits + room), np.minimum(end + ESCAPE_REACH, cell.upper_limits - room)
            )
            near = int(np.argmin(np.linalg.norm(np.array(nodes) - target, axis=1)))
            d = target - nodes[near]
            length = float(np.linalg.norm(d))
            if length < 1e-9:
                continue
            q = nodes[near] + d * min(1.0, ESCAPE_STEP / length)
            if not self._edge_valid(nodes[near], q, step, S, work, validity):
                continue
            nodes.append(q)
            parents.append(near)
            if state_free(q, S, *work):
                chain = [len(nodes) - 1]
                while parents[chain[-1]] >= 0:
                    chain.append(parents[chain[-1]])
                return np.array([nodes[i] for i in reversed(chain)])
        return None

    def plan(self, task: Task, *, seed: int, time_limit: float, simplify: bool) -> PlanResult:
        t0 = time.perf_counter()
        cell, opts = self.cell, self.options
        query = self.planning_query(task, self.margin)
        scene = self.model.scene(query)
        S = scene.arrays
        work = workspace(S)
        rng = np.random.default_rng(seed)
        validity = None
        start: np.ndarray | None
        goal: np.ndarray | None
        # Writable copies: a task's arrays are read-only, which numba compiles (and loads) apart.
        start_q, goal_q = np.array(task.start_q, dtype=float), np.array(task.goal_q, dtype=float)
        if state_free(start_q, S, *work) and state_free(goal_q, S, *work):
            start, goal = start_q[None], goal_q[None]  # free for the spheres, so for Drake
        else:
            # Drake's verdicts (the ends inside the margin among them) only when an end needs them.
            validity = EndRelaxedValidity(cell, query, [start_q, goal_q])
            start = self._escape(start_q, S, work, validity, rng)
            goal = self._escape(goal_q, S, work, validity, rng) if start is not None else None
        drake_checks = validity.checks if validity is not None else 0
        notes = {**(validity.notes(validity.step(opts.resolution)) if validity is not None else {}), "spheres": int(scene.radii.size)}
        if start is None or goal is None:
            which = "start" if start is None else "goal"
            return PlanResult(
                path=None,
                planning_time=time.perf_counter() - t0,
                collision_checks=drake_checks,
                ik_calls=task.goal_ik_calls,
                stopped_by="solution",
                message=f"rrtconnect-fast: no state the spheres call free near the {which} along an edge Drake validates",
                failure_kind="no_path",
                extra=notes,
            )
        span = cell.upper_limits - cell.lower_limits
        lower, upper = cell.lower_limits.astype(float), cell.upper_limits.astype(float)
        extend = float(opts.extend_range or 0.2 * np.linalg.norm(span))
        sphere_step = float(opts.resolution or cell.edge_step)
        search_seed = int(seed) % (2**31 - 1)
        budget = max(1, opts.max_checks - drake_checks)
        path, checks = rrt_connect(
            start[-1:], goal[-1:], lower, upper, extend, sphere_step, min(budget, FIRST_TRY_CHECKS), search_seed, S, *work
        )
        if not len(path) and checks < budget:
            # Start again with each tree seeded by its root's retreat moves; a root the spheres
            # call free with no free retreat (boxed in by its fat spheres) is left by Drake's verdicts.
            roots = []
            for which, chain in (("start", start), ("goal", goal)):
                seeds, c = self._retreats(chain[-1], S, work)
                checks += c
                if not len(seeds) and len(chain) == 1:
                    validity = validity or EndRelaxedValidity(cell, query, [start_q, goal_q])
                    before = validity.checks
                    left = self._escape(chain[0], S, work, validity, rng, boxed=True)
                    drake_checks += validity.checks - before
                    if left is not None:
                        chain = left
                        start, goal = (left, goal) if which == "start" else (start, left)
                roots.append(np.vstack([chain[-1:], seeds]))
            notes["retreat_seeds"] = len(roots[0]) + len(roots[1]) - 2
            if validity is not None:
                notes.update(validity.notes(validity.step(opts.resolution)))
            rest = max(1, opts.max_checks - drake_checks - checks)
            path, more = rrt_connect(roots[0], roots[1], lower, upper, extend, sphere_step, rest, search_seed, S, *work)
            checks += more
        total = int(checks) + drake_checks
        result = PlanResult(
            path=None,
            planning_time=time.perf_counter() - t0,
            collision_checks=total,
            ik_calls=task.goal_ik_calls,
            stopped_by="solution" if len(path) else "budget",
            extra=notes,
        )
        if not len(path):
            result.message = f"rrtconnect-fast: no path in {opts.max_checks} checks"
            result.failure_kind = "budget_exhausted"
            return result
        # The start's escape, the search (from its end to the goal's escape's end), the goal's back.
        result.path = np.vstack([start[:-1], path, goal[::-1][1:]])
        if len(start) > 1 or len(goal) > 1:
            result.extra["escape_states"] = len(start) + len(goal) - 2
        return result


def compile_kernels() -> float:
    """Compile the sphere kernels now (numba writes them to its cache, beside
    :mod:`planning.spheres.kernels`, so later processes start at once): plans one task of the
    shipped cell's segment 2. ``make`` calls this after installing. Returns the seconds it took."""
    from planning.cell.model import Cell
    from planning.tasks import load_test_set

    t0 = time.perf_counter()
    cell = Cell()
    SphereRrtConnect(cell).plan(load_test_set(2, cell=cell)[0], seed=0, time_limit=5.0, simplify=False)
    return time.perf_counter() - t0
