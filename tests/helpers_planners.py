"""Planners defined for the tests (registered by import string, as a user's would be)."""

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
