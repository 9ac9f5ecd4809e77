"""Planners defined for the tests (registered by import string, as a user's would be)."""

import abc

import numpy as np

from planning.planners.base import Planner, PlanResult


class FlakyPlanner(Planner):
    """Raises on the task whose start joint 1 is largest among three calls; a straight line otherwise."""

    calls = 0

    def plan(self, task, *, seed, time_limit, simplify):
        FlakyPlanner.calls += 1
        if FlakyPlanner.calls == 2:
            raise RuntimeError("deliberate failure on the second trial")
        return PlanResult(path=np.array([task.start_q, task.goal_q]), planning_time=1e-4)


class _Answer(Planner):
    """Returns whatever :meth:`answer` builds for the task, as a plug-in with a bug would."""

    @abc.abstractmethod
    def answer(self, task):
        """The planner's (faulty) answer for ``task``."""

    def plan(self, task, *, seed, time_limit, simplify):
        return self.answer(task)


class NanKnotPlanner(_Answer):
    """A densified straight line with one NaN knot, declared as spline knots."""

    def answer(self, task):
        path = np.linspace(task.start_q, task.goal_q, 12)
        path[5, 2] = np.nan
        return PlanResult(path=path, planning_time=1e-4, path_kind="spline")


class HugeJumpPlanner(_Answer):
    """A path with a 1e6 rad jump in one joint."""

    def answer(self, task):
        mid = task.start_q.copy()
        mid[0] += 1e6
        return PlanResult(path=np.array([task.start_q, mid, task.goal_q]), planning_time=1e-4)


class WrongShapePlanner(_Answer):
    def answer(self, task):
        return PlanResult(path=np.zeros((4, 5)), planning_time=1e-4)


class EmptyPathPlanner(_Answer):
    def answer(self, task):
        return PlanResult(path=np.zeros((0, 6)), planning_time=1e-4)


class NonePlanner(_Answer):
    def answer(self, task):
        return None


class NegativeTimePlanner(_Answer):
    def answer(self, task):
        return PlanResult(path=np.array([task.start_q, task.goal_q]), planning_time=-0.5)


class BrokenInitPlanner(Planner):
    def __init__(self, cell, **options):
        raise RuntimeError("deliberate failure in __init__")

    def plan(self, task, *, seed, time_limit, simplify):  # never reached
        raise AssertionError


class BrokenPreparePlanner(Planner):
    def prepare(self, segment):
        raise KeyError("deliberate failure in prepare")

    def plan(self, task, *, seed, time_limit, simplify):  # never reached
        raise AssertionError


class ExitingPlanner(_Answer):
    """Calls sys.exit, as a plug-in (or a Drake assertion) might."""

    def answer(self, task):
        raise SystemExit(3)


class StraightPlanner(_Answer):
    """The straight joint move start -> goal, whatever is in the way."""

    def answer(self, task):
        return PlanResult(path=np.array([task.start_q, task.goal_q]), planning_time=1e-4)


class StandStillPlanner(_Answer):
    """A 'path' that never moves: nothing to time."""

    def answer(self, task):
        return PlanResult(path=np.array([task.start_q, task.start_q]), planning_time=1e-4)


class ShortMovePlanner(_Answer):
    """A free, tiny move that ends far from the goal."""

    def answer(self, task):
        return PlanResult(path=np.array([task.start_q, task.start_q + 0.01]), planning_time=1e-4)


class CornerAtLimitPlanner(Planner):
    """Turns the wrist (joint 6) up to its upper position limit, then moves joint 5 with it held
    there: a valid path with a right-angled corner on the limit, which the cubic spline that
    timing fits through it overshoots, at every refinement."""

    def plan(self, task, *, seed, time_limit, simplify):
        at_limit = task.start_q.copy()
        at_limit[5] = self.cell.upper_limits[5]
        turned = at_limit.copy()
        turned[4] += 0.3
        return PlanResult(path=np.array([task.start_q, at_limit, turned]), planning_time=1e-4)


class UnknownKindPlanner(_Answer):
    """Reports no path with a failure kind the toolkit does not know (set after construction)."""

    def answer(self, task):
        res = PlanResult(path=None, planning_time=1e-4)
        res.failure_kind = "gave_up_early"
        return res


class GrazingPlanner(_Answer):
    """Along the straight joint move start -> goal (which hits the beam on segment 1), goes to
    where the arm is 5-40 um from its first contact and back halfway: a free path that every
    sample passes and that comes closer than the certificate's floor (0.1 mm) between two ends
    that keep more (an end that close would lower the floor: ``end_floor``)."""

    def answer(self, task):
        q, _ = configuration_at_clearance(self.cell, task.start_q, task.goal_q, task.query(self.cell), 5e-6, 4e-5)
        back = 0.5 * (task.start_q + q)
        return PlanResult(path=np.array([task.start_q, q, back]), planning_time=1e-4)


class GoalAliasingPlanner(Planner):
    """An ordinary aliasing bug: it nudges the goal it was handed in place, then plans to it."""

    def plan(self, task, *, seed, time_limit, simplify):
        goal = task.goal_q
        goal[5] += 0.3
        return PlanResult(path=np.array([task.start_q, goal]), planning_time=1e-4)


class GoalRewritingPlanner(Planner):
    """Moves the goal of the task it was handed to a free configuration just beside its start
    (configuration and pose), then plans there: with the harness's own task, a wrong motion."""

    def plan(self, task, *, seed, time_limit, simplify):
        goal = task.start_q + 0.03
        object.__setattr__(task, "goal_q", goal)
        task.goal_pose.set_translation(self.cell.tcp_pose(goal).translation())
        task.goal_pose.set_rotation(self.cell.tcp_pose(goal).rotation())
        return PlanResult(path=np.array([task.start_q, goal]), planning_time=1e-4)


class WorkerKillingPlanner(Planner):
    """Kills the process it runs in on trials whose task id is listed in the folder named by
    ``KILL_MARKERS`` (a file ``<task_id>.kill``): once when the file says ``once`` (the file is
    then removed), every time when it says ``always``; a straight line otherwise."""

    def plan(self, task, *, seed, time_limit, simplify):
        import os
        import signal
        from pathlib import Path

        marker = Path(os.environ["KILL_MARKERS"]) / f"{task.task_id}.kill"
        if marker.is_file():
            if marker.read_text().strip() == "once":
                marker.unlink()
            os.kill(os.getpid(), signal.SIGKILL)
        return PlanResult(path=np.array([task.start_q, task.goal_q]), planning_time=1e-4)


class HugeCountPlanner(Planner):
    """Reports more collision checks than SQLite's INTEGER holds."""

    def plan(self, task, *, seed, time_limit, simplify):
        return PlanResult(path=np.array([task.start_q, task.goal_q]), planning_time=1e-4, collision_checks=2**70)


def configuration_at_clearance(cell, a, b, query, low: float, high: float) -> tuple[np.ndarray, float]:
    """The first configuration on the straight joint-space move ``a -> b`` (rad) whose clearance
    in ``query`` lies in ``[low, high]`` (m), by a grid and bisection, and that clearance: an end
    as close to an obstacle as a benchmark's grasp. ``a`` keeps more than ``high``."""

    def clearance(s: float) -> float:
        return cell.clearance(a + s * (b - a), query).distance

    grid = np.linspace(0.0, 1.0, 201)
    first = next(i for i, s in enumerate(grid) if clearance(s) < high)
    lo, hi = grid[first - 1], grid[first]
    for _ in range(60):
        s = 0.5 * (lo + hi)
        d = clearance(s)
        if low <= d <= high:
            return a + s * (b - a), d
        lo, hi = (s, hi) if d > high else (lo, s)
    raise AssertionError(f"no configuration at {low}-{high} m on the move")
