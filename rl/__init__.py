"""The learned planner: a Gymnasium environment of the cell and HM-DDPG with its baselines."""
