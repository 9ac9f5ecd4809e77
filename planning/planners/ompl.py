"""OMPL planners (RRT, RRT-Connect, RRT*, PRM, AORRTC) over the cell's Drake collision model.

The state space is the arm's joint positions within the model's limits. A state is valid as
:class:`planning.planners.validity.EndRelaxedValidity` says: free in the task's query (its
carried, standing and own objects) with the cell's planning margin kept from the environment
(``planning_margin`` in ``cell.yaml``, 10 mm shipped; option ``margin``), relaxed near an end
that is itself inside the margin. Motions are checked by OMPL's discrete motion validator at
that rule's step (rad, L2 over the joints; OMPL takes it as a fraction of the space's extent):
without the margin, a path that is free at every sample can still graze an obstacle between
two of them, which the harness's dense re-check of the timed trajectory then finds (AORRTC's
shortest paths around the beam did, on a third of segment 1's tasks). Each plan reseeds OMPL's
generator before any of its samplers are made, so a seed fixes the plan.

Every planner stops after ``max_checks`` collision checks (the registry sets a budget for
each), or at the time limit, a safety net: stopped by the clock a result would depend on the
machine's speed, so the clock is given at least :data:`SECONDS_PER_CHECK` a check of the budget
(the larger of that and the time limit), the budgets bind well before it and a seed fixes the
plan; the result says which ended the search (``stopped_by``). Anytime planners (RRT*,
AORRTC) use their whole budget, or with ``refine_checks`` stop that many checks after their
first solution. Paths are returned raw: the harness shortcuts every planner's path the same
way (:mod:`planning.pipeline.shortcut`).

PRM is the exception to seed-determinism: OMPL's PRM grows its roadmap in one thread while
another looks for a solution, so the roadmap it stops with depends on thread timing. Its budget
binds all the same: a Python stop condition asked from PRM's second thread deadlocks on the
interpreter lock, so PRM's condition is OMPL's own clock, and the validity checker itself ends the
search (``PlannerTerminationCondition.terminate``) at the budget, calling every later state
invalid without a check: no milestone or edge is added past the budget.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from ompl import base as ob
from ompl import geometric as og
from ompl import util as ou

from planning.cell.ik import solve_ik
from planning.cell.query import CellQuery
from planning.planners.base import MAX_TIME_LIMIT, Planner, PlannerOptions, PlanResult, count, distance, step
from planning.planners.validity import EndRelaxedValidity
from planning.spheres.model import SphereModel, SphereModelError, sphere_model
from planning.tasks import Task

ou.setLogLevel(ou.LOG_NONE)

#: A planner with a check budget gets at least this many seconds a check of it on the clock
#: (the time limit is raised to it): a check and the planner's work around it take 25-50 us on
#: this 2-core machine quiet, so the budget ends a search before the clock even ten times slower.
SECONDS_PER_CHECK = 1e-3
#: Seconds between two samples of an anytime planner's best cost (the benchmark's progress).
PROGRESS_INTERVAL = 0.02

#: Registry name -> OMPL planner class.
ALGORITHMS = {
    "rrt": og.RRT,
    "rrtconnect": og.RRTConnect,
    "rrtstar": og.RRTstar,
    "prm": og.PRM,
    "aorrtc": og.AORRTC,
}
#: The anytime planners: they improve a solution until their budget ends.
ANYTIME = frozenset({"rrtstar", "aorrtc"})


@dataclass(frozen=True)
class OmplOptions(PlannerOptions):
    """Options of :class:`OmplPlanner`.

    Attributes:
        algorithm: OMPL planner, a key of :data:`ALGORITHMS`.
        extend_range: the tree planners' extension range (rad); OMPL's default when None.
        resolution: motion-check step (rad); when None the cell's edge step, or where an end is
            inside the margin (its neighbourhood planned closer than the margin) the raw-path
            check's finer step (:data:`planning.pipeline.metrics.RAW_CHECK_FACTOR` x the edge
            step).
        max_checks: stop after this many collision checks (or the time limit, whichever
            comes first); None for no such budget.
        refine_checks: anytime planners (RRT*, AORRTC) only: once a first solution is found,
            refine it for this many more checks, then stop (never past ``max_checks``); None to
            refine until ``max_checks``. A hard problem gets the whole budget to find a path,
            an easy one stops soon after.
        margin: clearance (m) kept from the environment while planning; the cell's
            ``planning_margin`` when None.
        goal_branches: plan to every collision-free IK solution of the goal pose (all of the
            UR5's closed-form branches that keep the margin, the task's goal configuration among
            them) instead of the task's one goal configuration: a goal of several states, the
            nearest to the start (joint space) first, which RRT-Connect's goal tree grows from
            first. The IK is part of the planning time.
        sphere_filter: ask the cell's sphere model (:mod:`planning.spheres`) first: a state its
            conservative spheres call free is valid without Drake's check, every other state is
            Drake's to judge. The verdicts, so the paths, are those of Drake alone (tested); a
            sphere check costs a few microseconds, Drake's 40-200. The model is built (and
            cached in the cell folder) when the planner is made; a robot it cannot represent
            (a joint or shape it names) plans with Drake alone, and every result's notes say why.
    """

    algorithm: str = "rrtconnect"
    extend_range: float | None = step()
    resolution: float | None = step()
    max_checks: int | None = count(None, least=1, optional=True)
    refine_checks: int | None = count(None, least=1, optional=True)
    margin: float | None = distance()
    goal_branches: bool = False
    sphere_filter: bool = True

    def __post_init__(self) -> None:
        if self.algorithm not in ALGORITHMS:
            raise ValueError(f"unknown OMPL algorithm {self.algorithm!r}; known: {', '.join(sorted(ALGORITHMS))}.")
        if self.refine_checks is not None and self.algorithm not in ANYTIME:
            raise ValueError(
                f"refine_checks is for the anytime planners ({', '.join(sorted(ANYTIME))}); {self.algorithm} stops at its first solution."
            )
        super().__post_init__()


class OmplPlanner(Planner):
    """One OMPL geometric planner: ``OmplPlanner(cell, algorithm="rrtconnect", max_checks=20000)``
    (options: :class:`OmplOptions`; the margin resolved to the cell's when not given)."""

    options_class = OmplOptions
    options: OmplOptions

    def __init__(self, cell, **options) -> None:
        super().__init__(cell, **options)
        #: Clearance (m) kept from the environment: the option, or the cell's planning margin.
        self.margin = self._resolve_margin()
        #: The cell's sphere model, with ``sphere_filter`` (built, or read from the cell folder's cache).
        self.spheres: SphereModel | None = None
        #: Why the sphere filter is off though asked for (a robot the model cannot represent).
        self.no_spheres = ""
        if self.options.sphere_filter:
            try:
                self.spheres = sphere_model(cell)
            except SphereModelError as err:
                self.no_spheres = str(err)

    def _make(self, si):
        planner = ALGORITHMS[self.options.algorithm](si)
        if self.options.extend_range is not None and hasattr(planner, "setRange"):
            planner.setRange(float(self.options.extend_range))
        return planner

    def plan(self, task: Task, *, seed: int, time_limit: float, simplify: bool) -> PlanResult:
        return self._plan(task, self.planning_query(task, self.margin), seed, time_limit)

    def _goal_configurations(self, task: Task, query: CellQuery) -> tuple[list[np.ndarray], int]:
        """The goal configurations to plan to (rad): the task's, and with ``goal_branches`` every
        other IK solution of its goal pose that keeps the margin, nearest to the start first;
        and the IK calls that took."""
        if not self.options.goal_branches or task.goal_ik_calls <= 0:
            return [task.goal_q], task.goal_ik_calls
        ik = solve_ik(self.cell, task.goal_pose, query, rng=0)
        others = [q for q in ik.solutions if np.linalg.norm(q - task.goal_q) > 1e-6]
        goals = sorted([task.goal_q, *others], key=lambda q: float(np.linalg.norm(q - task.start_q)))
        return goals, task.goal_ik_calls + ik.solver_calls

    def _setup(self, task: Task, query: CellQuery, checks: list[int], halt: list | None = None):
        """OMPL's problem: the joint-limit box, the validity checker (counting into ``checks``) at
        the edge resolution, the start, the goal configurations (IK; their count and time), and
        the planner. With ``halt``, the checker ends the search at the budget itself: once
        ``max_checks`` are made it calls ``terminate()`` on the condition ``halt`` holds by then
        and every later state invalid, uncounted (PRM's budget: see the module's note). Returns
        ``(setup, planner, goals, ik_calls, ik_time, validity, step)``: the validity rule and
        the edge-check step (rad) give the result's notes once the search is done."""
        cell, n = self.cell, self.cell.num_joints
        space = ob.RealVectorStateSpace(n)
        bounds = ob.RealVectorBounds(n)
        for i in range(n):
            bounds.setLow(i, float(cell.lower_limits[i]))
            bounds.setHigh(i, float(cell.upper_limits[i]))
        space.setBounds(bounds)
        setup = og.SimpleSetup(space)

        t_ik = time.perf_counter()
        goals, ik_calls = self._goal_configurations(task, query)
        ik_time = time.perf_counter() - t_ik
        validity = EndRelaxedValidity(cell, query, [task.start_q, *goals], self.spheres.scene(query) if self.spheres else None)

        budget = self.options.max_checks

        def is_valid(state) -> bool:
            if halt is not None and budget is not None and checks[0] >= budget:
                halt[0].terminate()
                return False
            checks[0] += 1
            return validity(np.array(state[0:n]))

        setup.setStateValidityChecker(is_valid)
        si = setup.getSpaceInformation()
        step = validity.step(self.options.resolution)
        si.setStateValidityCheckingResolution(step / si.getMaximumExtent())
        start = space.allocState()
        start[0:n] = task.start_q.tolist()
        setup.setStartState(start)
        goal_states = ob.GoalStates(si)
        for q in goals:
            state = space.allocState()
            state[0:n] = q.tolist()
            goal_states.addState(state)
        setup.setGoal(goal_states)
        planner = self._make(si)
        setup.setPlanner(planner)
        return setup, planner, goals, ik_calls, ik_time, validity, step

    def _plan(self, task: Task, query: CellQuery, seed: int, time_limit: float) -> PlanResult:
        """Plan ``task`` with every state checked in ``query`` (the task's, with the margin)."""
        cell, n = self.cell, self.cell.num_joints
        # Reseed OMPL's seed generator: every sampler and planner made after this is seeded from it.
        ou.RNG.setSeed(int(seed) % (2**31 - 1) + 1)
        checks = [0]
        # PRM's condition is OMPL's clock alone, ended at the budget by the checker (module note).
        halt: list | None = [] if self.options.algorithm == "prm" else None
        setup, planner, goals, ik_calls, ik_time, validity, check_step = self._setup(task, query, checks, halt)

        budget = self.options.max_checks
        progress: list[tuple[float, float]] = []
        sample_cost = hasattr(planner, "bestCost")
        next_sample = [0.0]
        # The condition reaches the planner through this list, emptied after the solve: a
        # planner that keeps a copy of its condition (AORRTC) would otherwise hold itself alive
        # through C++, where Python's collector cannot see the cycle (nanobind's "leaked" report).
        sampled = [planner]

        refine = self.options.refine_checks
        # The checks made when the first solution was known (the refinement's start).
        first_solution: list[int] = []

        def refined() -> bool:
            return refine is not None and bool(first_solution) and checks[0] >= first_solution[0] + refine

        def out_of_budget() -> bool:
            # OMPL asks this once per iteration: sample the anytime planners' best cost here,
            # which changes nothing the planner does.
            if sample_cost:
                now = time.perf_counter() - t0
                if now >= next_sample[0] and sampled:
                    cost = float(sampled[0].bestCost().value())
                    progress.append((now, cost if np.isfinite(cost) else float("nan")))
                    next_sample[0] = now + PROGRESS_INTERVAL
            if refine is not None and sampled:
                if not first_solution and np.isfinite(float(sampled[0].bestCost().value())):
                    first_solution.append(checks[0])
            return refined() or (budget is not None and checks[0] >= budget)

        # The clock is a safety net the budget reaches first: at least SECONDS_PER_CHECK a check.
        time_limit = max(float(time_limit), budget * SECONDS_PER_CHECK) if budget is not None else float(time_limit)
        stop = ob.timedPlannerTerminationCondition(min(time_limit, MAX_TIME_LIMIT))  # no overflow
        if halt is not None:
            halt.append(stop)
        elif budget is not None or sample_cost:
            stop = ob.plannerOrTerminationCondition(stop, ob.PlannerTerminationCondition(out_of_budget))
        t0 = time.perf_counter()
        try:
            status = setup.solve(stop)
        finally:
            sampled.clear()
        planning_time = time.perf_counter() - t0 + ik_time
        if sample_cost:
            cost = float(planner.bestCost().value())
            progress.append((planning_time, cost if np.isfinite(cost) else float("nan")))
        exact = bool(status) and setup.haveExactSolutionPath()
        notes = validity.notes(check_step)
        if self.no_spheres:
            notes["sphere_filter_off"] = self.no_spheres
        by_budget = refined() or (budget is not None and checks[0] >= budget)
        stopped_by = "budget" if by_budget else ("time" if planning_time >= float(time_limit) else "solution")
        result = PlanResult(
            path=None,
            planning_time=planning_time,
            collision_checks=checks[0],
            ik_calls=ik_calls,
            stopped_by=stopped_by,
            progress=progress,
            extra={**notes, "goal_states": len(goals)} if self.options.goal_branches else notes,
        )
        path = _states(setup.getSolutionPath(), n) if exact else None
        if path is not None and len(path) < 2:
            path = None  # OMPL 2.0.1's AORRTC: "Zero-length path found" (see _direct_path)
        if path is None and stopped_by == "solution":
            # The planner ended by itself without a path: AORRTC's zero-length case. A planner
            # stopped by its clock or budget keeps its failure: a row holds what the planner found.
            path = _direct_path(cell, task, query)
            if path is not None:
                result.message = "the straight start-goal edge is free: OMPL reported no path for it"
                result.extra["straight_edge"] = True
                # AORRTC's best cost of the zero-length path reads 0: the path taken is the edge.
                result.progress = [(t, c) for t, c in progress if not c == 0.0]
                result.progress.append((planning_time, float(np.linalg.norm(task.goal_q - task.start_q))))
        if path is None:
            within = f" or {budget} checks" if budget is not None else ""
            result.message = f"OMPL {self.options.algorithm}: no exact solution in {time_limit:g} s{within} (OMPL status: {status})"
            result.failure_kind = {"budget": "budget_exhausted", "time": "time_limit"}.get(stopped_by, "no_path")
            return result
        result.path = path
        return result


def _direct_path(cell, task: Task, query: CellQuery) -> np.ndarray | None:
    """[start, goal] if the straight edge between them is collision-free in ``query``, else None.

    OMPL 2.0.1's AORRTC returns no solution when the straight start-goal edge is free: its
    bidirectional trees meet at once, it logs "Zero-length path found" and ``solve`` reports
    no exact solution. Reproducer (segment 3, whose straight move C -> A is free)::

        p = OmplPlanner(Cell(), algorithm="aorrtc", max_checks=10000)
        t = load_test_set(3)[0]
        ... p.plan(t, seed=0, time_limit=1, simplify=False) without this fallback: no path

    The straight edge is then the shortest path there is (what an optimising planner should
    return), so an OMPL planner that ends by itself (neither its clock nor its check budget
    stopped it) without a path takes the edge when it is free; the record's message says so and
    its ``extra`` holds ``straight_edge: true``. A planner stopped by its clock or its budget
    never gets the edge: its failure is its own.
    """
    if cell.edge_collision_free(task.start_q, task.goal_q, query):
        return np.array([task.start_q, task.goal_q])
    return None


def _states(path, n: int) -> np.ndarray:
    return np.array([path.getState(i)[0:n] for i in range(path.getStateCount())])
