"""The cell: its data files read and checked (``schema``, ``config``, ``moves``, ``textile``),
its fingerprint, and the one Drake model every other part asks (``model``: forward kinematics,
collision and clearance queries), with inverse kinematics and drawing on top of it.

Nothing here knows about tasks, planners or comparisons.
"""
