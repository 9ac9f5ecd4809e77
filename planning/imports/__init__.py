"""Cells made from other tools' descriptions: MoveIt planning problems (``moveit``), a robot's
URDF and SRDF (``robot``), written as a cell folder (``cell_folder``); MotionBenchMaker's problem
sets (``mbm``), which ``cell-import mbm`` imports."""
