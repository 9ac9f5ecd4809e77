"""Matplotlib figures of comparison results (PNG files; inline in notebooks).

Every function takes plain records (as written by ``plan-compare``) and a path, draws with the
non-interactive Agg backend and returns the path written.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from planning.compare import TrialRecord  # noqa: E402


def save_figure(fig, path: Path, title: str = "") -> Path:
    """Title, lay out, write the PNG (folders created) and free the figure."""
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_comparison(records: list[TrialRecord], path: Path, *, title: str = "") -> Path:
    """Five panels per planner: success rate, planning time (log ms), trajectory duration (s),
    minimum clearance (mm) and joint-space path length (rad).

    Planning time covers all trials; the others the successful ones.
    """
    names = list(dict.fromkeys(r.planner for r in records))
    by = {n: [r for r in records if r.planner == n] for n in names}
    fig, axes = plt.subplots(1, 5, figsize=(max(18, 1.7 * len(names)), 4.6))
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


def _windows(values: np.ndarray, window: int) -> tuple[np.ndarray, np.ndarray]:
    """Episode index at each window's end and the window means."""
    n = len(values) // window
    if n == 0:
        return np.array([len(values)]), np.array([values.mean()]) if len(values) else np.array([np.nan])
    v = values[: n * window].reshape(n, window).mean(axis=1)
    return (np.arange(1, n + 1) * window), v


def plot_learning_curves(runs: dict[str, Path], path: Path, *, window: int = 25, smooth: int | None = None, title: str = "") -> Path:
    """Learning curves like the paper's Fig. 6 and 7 for training CSVs (``episodes.csv``).

    Panels: episode reward and episode steps (moving average over ``smooth`` episodes, default
    ``window``) and the success rate per window of ``window`` episodes (the paper's Table 4
    uses 250). ``runs`` maps a label to a CSV path.
    """
    import csv

    fig, axes = plt.subplots(1, 3, figsize=(15, 3.8))
    for label, csv_path in runs.items():
        with Path(csv_path).open() as fh:
            rows = list(csv.DictReader(fh))
        if not rows:
            continue
        ep = np.array([float(r["episode"]) for r in rows])
        ret = np.array([float(r["return"]) for r in rows])
        steps = np.array([float(r["steps"]) for r in rows])
        succ = np.array([float(r["success"]) for r in rows])
        k = max(1, min(smooth or window, len(rows)))
        kernel = np.ones(k) / k
        axes[0].plot(ep[k - 1:], np.convolve(ret, kernel, mode="valid"), label=label)
        axes[1].plot(ep[k - 1:], np.convolve(steps, kernel, mode="valid"), label=label)
        x, y = _windows(succ, window)
        axes[2].plot(x, 100 * y, marker="o", label=label)
    axes[0].set_ylabel(f"episode reward (mean of {smooth or window})")
    axes[1].set_ylabel(f"episode steps (mean of {smooth or window})")
    axes[2].set_ylabel(f"success per {window}-episode window (%)")
    axes[2].set_ylim(-2, 102)
    for ax in axes:
        ax.set_xlabel("episode")
        ax.grid(alpha=0.3)
    axes[0].legend()
    return save_figure(fig, path, title)


def plot_tcp_paths(cell, paths: dict[str, np.ndarray], path: Path, *, goal=None, title: str = "") -> Path:
    """The TCP's path in W (m) for each labelled joint path (n, 6), in one 3-D axes.

    ``goal`` (a RigidTransform) marks the goal position.
    """
    fig = plt.figure(figsize=(6.5, 5.5))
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
