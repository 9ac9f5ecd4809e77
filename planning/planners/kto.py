"""``kto``: Drake's ``KinematicTrajectoryOptimization`` between the task's start and goal.

The trajectory is a B-spline in joint space (order 4, ``control_points`` control points) over
a free duration. Constraints: start and goal configurations, at rest at both ends, joint
position, velocity and acceleration limits of the cell, and a minimum distance of the cell's
planning margin (``planning_margin``, 10 mm) between the arm (and a held bobbin) and
everything else at ``collision_samples`` evenly spaced path parameters, through the cell's own
collision checker (``MinimumDistanceLowerBoundConstraint`` on it, so the same geometry,
filters and bobbin state as every other query). Cost: duration plus joint path length.
Initial guess: the segment's taught route (start, IK of the teach points, goal: what the
spline baseline follows), the straight joint path where the route has no IK, or a path handed
in (:meth:`KtoPlanner.initial_path`, e.g. a policy rollout: ``kto@hm-ddpg``). Solved with
SNOPT, again with more control points where that fails, then from the straight joint path,
then with IPOPT. A solver that stops short of proving optimality at a point that satisfies
every constraint (SNOPT's "current point cannot be improved", which the non-smooth distance
constraint provokes on about one segment-2 task in five) has found a feasible trajectory: it
is taken, with ``extra["optimal"]`` False. The distance constraint holds at its samples only: where the
solution's path, checked at the cell's edge step with the margin, comes closer between them,
samples are added there and the problem solved again from that solution, up to
``refinements`` times; a path that still does not keep the margin is reported as no path.

The B-spline is returned sampled every ``PATH_STEP`` rad of joint-space arc length as a linear
path, so it enters the harness like every other planner's (raw check at the edge step,
shortcut, TOPP-RA, dense re-check); the optimiser's own duration is kept in
``extra["kto_duration"]`` to compare with TOPP-RA's. Deterministic: no random choice.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from pydrake.multibody.inverse_kinematics import MinimumDistanceLowerBoundConstraint
from pydrake.planning import KinematicTrajectoryOptimization
from pydrake.solvers import IpoptSolver, SnoptSolver, SolverOptions
from pydrake.trajectories import BsplineTrajectory

from planning.cell.model import Cell
from planning.planners.base import Planner, PlannerOptions, PlanResult, count, distance, seconds
from planning.route import taught_route
from planning.tasks import Task

#: Joint-space arc length (rad) between the samples of the optimised B-spline handed on.
PATH_STEP = 0.02
#: The distance constraint asks for this much more than the margin the path is checked with:
#: between two samples, where the optimiser has put the clearance exactly on its bound, the
#: path dips a little.
CONSTRAINT_MARGIN_FACTOR = 1.5
#: Pairs closer than the margin plus this (m) enter the distance constraint: few pairs keep it
#: smooth (with 0.05 m, SNOPT failed on most segment-2 tasks from a feasible guess).
INFLUENCE_OFFSET = 0.01
#: Where the optimisation fails with ``control_points``, it is tried again with this many more.
EXTRA_CONTROL_POINTS = 8
#: Constraint tolerance of a solver's end point that counts as feasible when it reports no success.
FEASIBILITY_TOLERANCE = 1e-6
#: Duration bounds (s) of the optimised trajectory.
DURATION_BOUNDS = (0.2, 20.0)


def resample(path: np.ndarray, n: int) -> np.ndarray:
    """``n`` configurations evenly spaced by joint-space arc length along a polyline (rad)."""
    path = np.asarray(path, dtype=float)
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(path, axis=0), axis=1))])
    if s[-1] <= 0:
        return np.repeat(path[:1], n, axis=0)
    u = np.linspace(0.0, s[-1], n)
    return np.column_stack([np.interp(u, s, path[:, j]) for j in range(path.shape[1])])


#: IPOPT's iterations are cheaper than SNOPT's major iterations: its limit per solve is this
#: multiple of :attr:`KtoOptions.max_iterations`.
IPOPT_ITERATIONS_PER_MAJOR = 5


@dataclass(frozen=True)
class KtoOptions(PlannerOptions):
    """Options of :class:`KtoPlanner`.

    Attributes:
        control_points: B-spline control points (where that fails, 8 more).
        collision_samples: path parameters with the minimum-distance constraint at first.
        margin: that minimum distance (m); the cell's ``planning_margin`` when None.
        max_iterations: SNOPT major iterations (IPOPT: iterations) per solve.
        refinements: re-solves with twice the collision samples where the path still
            collides between them.
        safety_net: the wall clock (s) after which a plan is abandoned, whatever the
            harness's time limit: the iterations and the cascade of attempts decide the
            outcome, so that it is the same on a slow or busy machine; this only stops a solver
            that hangs. The longest plan measured here took about 10 s.
    """

    control_points: int = count(12, least=4)
    collision_samples: int = count(40, least=2)
    margin: float | None = distance()
    max_iterations: int = count(200, least=1)
    refinements: int = count(3, least=0)
    safety_net: float = seconds(120.0)


class KtoPlanner(Planner):
    """Kinematic trajectory optimisation (see the module docstring; options :class:`KtoOptions`)."""

    options_class = KtoOptions
    options: KtoOptions

    def __init__(self, cell: Cell, **options) -> None:
        super().__init__(cell, **options)
        #: Clearance (m) kept from the environment: the option, or the cell's planning margin.
        self.margin = self._resolve_margin()
        self._checker_context = None  # the distance constraint's checker context, made on first use

    def initial_path(self, task: Task, seed: int) -> tuple[np.ndarray, dict]:
        """The path (rad) the optimisation starts from, and notes for the record: the taught
        route, or the straight joint path where a teach point has no IK; subclasses hand in
        others."""
        route = taught_route(self.cell, task, seed=seed)
        if route.knots is not None:
            return route.knots, {"initial_guess": "taught route"}
        return np.array([task.start_q, task.goal_q]), {"initial_guess": "straight"}

    def plan(self, task: Task, *, seed: int, time_limit: float, simplify: bool) -> PlanResult:
        """Plan ``task``. ``time_limit`` does not decide the outcome: the iteration budget and
        the cascade do, and the wall clock only stops a plan after the larger of ``time_limit``
        and :attr:`KtoOptions.safety_net` (recorded as ``stopped_by="time"``)."""
        t0 = time.perf_counter()
        guess, notes = self.initial_path(task, seed)
        return self._plan(task, guess, notes, t0, max(float(time_limit), float(self.options.safety_net)))

    def _plan(self, task: Task, guess: np.ndarray, notes: dict, t0: float, time_limit: float) -> PlanResult:
        path, kto_duration, why = None, float("nan"), ""
        straight = np.array([task.start_q, task.goal_q])
        attempts = [
            (guess, self.options.control_points, SnoptSolver),
            (guess, self.options.control_points + EXTRA_CONTROL_POINTS, SnoptSolver),
            (straight, self.options.control_points, SnoptSolver),
            (guess, self.options.control_points, IpoptSolver),
        ]
        for start_path, control_points, solver in attempts:
            if not (solver().available() and solver().enabled()):
                continue
            path, kto_duration, why = self._optimise(task, start_path, control_points, solver, t0 + time_limit, notes)
            if path is not None:
                if start_path is straight:
                    notes["initial_guess"] = "straight"
                break
            if time.perf_counter() - t0 >= time_limit:
                break
        planning_time = time.perf_counter() - t0
        stopped_by = "time" if planning_time >= time_limit else ("solution" if path is not None else "budget")
        if path is None:
            return PlanResult(
                path=None,
                planning_time=planning_time,
                ik_calls=task.goal_ik_calls,
                stopped_by=stopped_by,
                message=f"kto: {why or 'out of time'}",
                failure_kind="time_limit" if stopped_by == "time" else "no_path",
                extra=notes,
            )
        notes["kto_duration"] = kto_duration
        return PlanResult(path=path, planning_time=planning_time, ik_calls=task.goal_ik_calls, stopped_by=stopped_by, extra=notes)

    def _optimise(
        self, task: Task, guess: np.ndarray, control_points: int, solver_class, deadline: float, notes: dict
    ) -> tuple[np.ndarray | None, float, str]:
        """Solve, then add distance samples where the path comes too close and solve again:
        (path or None, the optimiser's duration in s, why it failed)."""
        cell = self.cell
        control = resample(guess, control_points)
        length = float(np.sum(np.linalg.norm(np.diff(guess, axis=0), axis=1)))
        duration = max(DURATION_BOUNDS[0], 2.0 * length / float(np.min(cell.velocity_limits)))
        samples = list(np.linspace(0.0, 1.0, self.options.collision_samples)[1:-1])
        why = "out of time"
        for _ in range(self.options.refinements + 1):
            left = deadline - time.perf_counter()
            if left <= 0:
                return None, float("nan"), "out of time"
            result, solver_name, traj = self._solve(task, control, duration, samples, solver_class(), left)
            notes.update(
                solver=solver_name,
                control_points=control_points,
                collision_samples=len(samples) + 2,
                optimal=bool(result is not None and result.is_success()),
            )
            if traj is None:
                status = result.get_solution_result().name if result is not None else "no solver available"
                return None, float("nan"), f"{solver_name or 'no solver'} found no feasible trajectory ({status})"
            path, s_of = _sampled(traj, task)
            margin_query = self.planning_query(task, self.margin)
            bad = np.flatnonzero(~cell.edges_collision_free(list(zip(path[:-1], path[1:])), margin_query))
            if bad.size == 0:
                return path, float(traj.end_time() - traj.start_time()), ""
            why = f"its path comes closer than {1e3 * self.margin:.0f} mm between the constraint's samples"
            # warm start from this solution, with samples where it came too close
            control = np.array([np.asarray(c).ravel() for c in traj.control_points()])
            duration = float(traj.end_time() - traj.start_time())
            samples = sorted(
                set(samples) | {float(x) for i in bad for x in (s_of[i], 0.5 * (s_of[i] + s_of[i + 1]), s_of[i + 1]) if 0.0 < x < 1.0}
            )
        return None, float("nan"), why

    def _solve(self, task: Task, control: np.ndarray, duration: float, samples: list[float], solver, time_left: float):
        """One solve with ``solver`` from control points ``control`` (rad) and ``duration`` (s),
        with the distance constraint at the normalised path parameters ``samples``: (result,
        solver name, trajectory or None)."""
        cell = self.cell
        n = cell.num_joints
        kto = KinematicTrajectoryOptimization(n, len(control), 4, 1.0)
        prog = kto.get_mutable_prog()
        kto.AddDurationCost(1.0)
        kto.AddPathLengthCost(1.0)
        kto.AddPositionBounds(cell.lower_limits, cell.upper_limits)
        kto.AddVelocityBounds(-cell.velocity_limits, cell.velocity_limits)
        kto.AddAccelerationBounds(-cell.acceleration_limits, cell.acceleration_limits)
        kto.AddDurationConstraint(*DURATION_BOUNDS)
        kto.AddPathPositionConstraint(task.start_q, task.start_q, 0.0)
        kto.AddPathPositionConstraint(task.goal_q, task.goal_q, 1.0)
        zero = np.zeros(n)
        kto.AddPathVelocityConstraint(zero, zero, 0.0)
        kto.AddPathVelocityConstraint(zero, zero, 1.0)
        kto.SetInitialGuess(BsplineTrajectory(kto.basis(), [c.reshape(-1, 1) for c in control]))
        prog.SetInitialGuess(kto.duration(), duration)
        options = SolverOptions()
        if isinstance(solver, SnoptSolver):
            options.SetOption(solver.solver_id(), "Major iterations limit", self.options.max_iterations)
            options.SetOption(solver.solver_id(), "Time limit", float(time_left))
        else:
            options.SetOption(solver.solver_id(), "max_iter", int(IPOPT_ITERATIONS_PER_MAJOR * self.options.max_iterations))
            options.SetOption(solver.solver_id(), "max_cpu_time", float(time_left))
        # The distance constraint asks the checker during the solve: both inside checker_for,
        # which holds the task's objects (no padding: the constraint's bound is the margin).
        with cell.checker_for(task.query(cell)) as checker:
            if self._checker_context is None:
                self._checker_context = checker.MakeStandaloneModelContext()
            distance = MinimumDistanceLowerBoundConstraint(
                checker, self.margin * CONSTRAINT_MARGIN_FACTOR, self._checker_context, None, INFLUENCE_OFFSET
            )
            for s in samples:
                kto.AddPathPositionConstraint(distance, float(s))
            result = solver.Solve(prog, None, options)
            # SNOPT often ends with "current point cannot be improved" (info 41) at a point that
            # satisfies every constraint (the distance constraint is not smooth where pairs enter
            # it): a feasible trajectory, not proven optimal. It is taken, and the record says so.
            feasible = result.is_success() or prog.CheckSatisfied(prog.GetAllConstraints(), result.GetSolution(), FEASIBILITY_TOLERANCE)
        name = solver.solver_id().name()
        return result, name, (kto.ReconstructTrajectory(result) if feasible else None)


def _sampled(traj, task: Task) -> tuple[np.ndarray, np.ndarray]:
    """The B-spline ``traj`` as a linear path with points :data:`PATH_STEP` rad apart, exactly
    from the task's start to its goal, and each point's normalised path parameter (0 to 1)."""
    u = np.linspace(0.0, 1.0, 800)
    t0, t1 = traj.start_time(), traj.end_time()
    dense = np.array([traj.value(t0 + x * (t1 - t0)).ravel() for x in u])
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(dense, axis=0), axis=1))])
    n = max(2, int(np.ceil(arc[-1] / PATH_STEP)) + 1)
    at = np.linspace(0.0, arc[-1], n)
    path = np.column_stack([np.interp(at, arc, dense[:, j]) for j in range(dense.shape[1])])
    path[0], path[-1] = task.start_q, task.goal_q
    return path, np.interp(at, arc, u)
