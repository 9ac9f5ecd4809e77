"""The shipped cells' model folders, installed with the toolkit as package data.

This folder is the textile cell's (``cell.yaml``, the arm URDF, the scene SDF, its test sets,
regions and policies); ``planning.cell_config.DEFAULT_MODEL_DIR`` points here in an editable
checkout and in an installed package alike.
"""
