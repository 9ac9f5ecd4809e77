"""The shipped cells' model folders, installed with the toolkit as package data.

This folder is the textile cell's (``cell.yaml``, the arm URDF, the scene SDF, its test sets,
regions and policies); ``machine_tending/`` is the second shipped cell's, laid out the same way.
``planning.cell.config.DEFAULT_MODEL_DIR`` points here and ``SHIPPED_CELLS`` names both, in an
editable checkout and in an installed package alike.
"""
