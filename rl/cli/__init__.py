"""Command-line entry points of the learned planner."""
