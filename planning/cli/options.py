"""Command-line options that several of the planning commands share, defined once."""

from __future__ import annotations

import argparse
from pathlib import Path


def add_model_dir_option(p: argparse.ArgumentParser) -> None:
    """``--models DIR``: the folder with ``cell.yaml`` and the model files it names."""
    p.add_argument("--models", type=path_arg, default=None, help="folder with cell.yaml and the model files (default: the shipped models/)")


def add_meshcat_options(p: argparse.ArgumentParser) -> None:
    """``--host`` and ``--port`` of the Meshcat server (loopback unless asked otherwise)."""
    p.add_argument("--host", default="127.0.0.1",
                   help="address Meshcat listens on (default 127.0.0.1, this machine only; '*' or 0.0.0.0 exposes it, unauthenticated)")
    p.add_argument("--port", type=int, default=None, help="Meshcat port (default 7000 or the next free one)")


def path_arg(text: str) -> Path:
    """An argparse ``type`` for a file or folder path: refuses an empty value (``Path("")`` would
    silently be the current folder)."""
    if not text.strip():
        raise argparse.ArgumentTypeError("an empty path; give a file or folder path")
    return Path(text)
