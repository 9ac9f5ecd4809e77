"""Registers the learned planners with ``planning``'s planner registry.

Called through the ``planning.planners`` entry point (``pyproject.toml``) the first time the
registry is read, so ``planning`` never names ``rl``. Only import strings are registered: torch
is imported when one of these planners is loaded, not when the registry is listed.
"""

from __future__ import annotations

from planning.planners.registry import register_planner


def register() -> None:
    """Add ``hm-ddpg``, ``ddpg``, ``sac`` (policy rollouts) and the two hybrids to the registry."""
    register_planner("hm-ddpg", "rl.planner:PolicyPlanner", policy="hm-ddpg", description="HM-DDPG policy rollout")
    register_planner("ddpg", "rl.planner:PolicyPlanner", policy="ddpg", description="plain DDPG policy rollout")
    register_planner("sac", "rl.planner:PolicyPlanner", policy="sac", description="SAC policy rollout (its deterministic mean action)")
    register_planner(
        "hm-ddpg+rrtconnect",
        "rl.hybrid:PolicyThenPlanner",
        policy="hm-ddpg",
        fallback="rrtconnect",
        description="HM-DDPG rollout; RRT-Connect from its last safe configuration where it fails",
    )
    register_planner(
        "kto@hm-ddpg",
        "rl.hybrid:KtoFromPolicy",
        policy="hm-ddpg",
        description="Drake KinematicTrajectoryOptimization from the HM-DDPG rollout (SNOPT)",
    )
