"""Collision-free convex regions of a cell's configuration space for the ``gcs`` planner:
grown by IRIS and certified (``iris``), seed after seed in this process or on Ray workers
(``growth``), and what ``cell-regions`` does for one move (``jobs``)."""
