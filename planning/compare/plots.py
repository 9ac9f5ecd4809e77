"""Matplotlib figures of planning results, written as PNG files.

Every function takes plain data (records as ``plan-compare`` writes them, joint paths) and a
path, and returns the path written. Figures are made with ``matplotlib.figure.Figure``, not
pyplot: no backend is chosen or changed, so importing this module leaves a notebook's inline
backend alone, and nothing is left open in pyplot's figure manager.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from planning.compare.records import TrialRecord


def save_figure(fig: Figure, path: Path, title: str = "") -> Path:
    """Title, lay out and write the PNG (folders created)."""
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    return path


def plot_comparison(records: list[TrialRecord], path: Path, *, title: str = "") -> Path:
    """Five panels per planner: success rate, planning time (log ms), trajectory duration (s),
    minimum clearance (mm) and joint-space path length (rad).

    Planning time covers all trials; the others the successful ones.
    """
    names = list(dict.fromkeys(r.planner for r in records))
    by = {n: [r for r in records if r.planner == n] for n in names}
    fig = Figure(figsize=(max(18, 1.7 * len(names)), 4.6))
    axes = fig.subplots(1, 5)
    rate = [100 * np.mean([r.success for r in by[n]]) for n in names]
    axes[0].bar(names, rate, color="tab:green")
    axes[0].set_ylabel("success (%)")
    axes[0].set_ylim(0, 105)
    panels = [
        (axes[1], [[1e3 * r.planning_time for r in by[n] if np.isfinite(r.planning_time)] for n in names], "planning time (ms)", True),
        (axes[2], [[r.duration for r in by[n] if r.success] for n in names], "trajectory duration (s)", False),
        (axes[3], [[1e3 * r.min_clearance for r in by[n] if r.success] for n in names], "minimum clearance (mm)", False),
        (axes[4], [[r.joint_path_length for r in by[n] if r.success] for n in names], "joint path length (rad)", False),
    ]
    for ax, data, label, log in panels:
        ax.boxplot([d if d else [np.nan] for d in data], tick_labels=names)
        ax.set_ylabel(label)
        if log:
            ax.set_yscale("log")
    for ax in axes:
        ax.tick_params(axis="x", labelrotation=60, labelsize=8)
        for label in ax.get_xticklabels():
            label.set_horizontalalignment("right")
            label.set_rotation_mode("anchor")
        ax.grid(axis="y", alpha=0.3)
    return save_figure(fig, path, title)


def plot_tcp_paths(cell, paths: dict[str, np.ndarray], path: Path, *, goal=None, title: str = "") -> Path:
    """The TCP's path in W (m) for each labelled joint path (n, 6), in one 3-D axes.

    ``goal`` (a RigidTransform) marks the goal position.
    """
    fig = Figure(figsize=(6.5, 5.5))
    ax = fig.add_subplot(projection="3d")
    for label, qs in paths.items():
        p = np.array([cell.tcp_position(q) for q in np.asarray(qs)])
        ax.plot(p[:, 0], p[:, 1], p[:, 2], label=label)
        ax.scatter(*p[0], marker="o", color="k", s=12)
    if goal is not None:
        g = goal.translation()
        ax.scatter(*g, marker="*", color="red", s=80, label="goal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    ax.legend(loc="upper left", fontsize="small")
    if title:
        ax.set_title(title)
    return save_figure(fig, path)
