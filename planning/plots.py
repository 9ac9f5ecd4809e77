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


def plot_comparison(records: list[TrialRecord], path: Path, *, title: str = "") -> Path:
    """Four panels per planner: success rate, planning time (log ms), duration (s), clearance (mm).

    Planning time covers all trials; duration and clearance the successful ones.
    """
    names = list(dict.fromkeys(r.planner for r in records))
    by = {n: [r for r in records if r.planner == n] for n in names}
    fig, axes = plt.subplots(1, 4, figsize=(15, 3.8))
    rate = [100 * np.mean([r.success for r in by[n]]) for n in names]
    axes[0].bar(names, rate, color="tab:green")
    axes[0].set_ylabel("success (%)")
    axes[0].set_ylim(0, 105)
    panels = [
        (axes[1], [[1e3 * r.planning_time for r in by[n] if np.isfinite(r.planning_time)] for n in names], "planning time (ms)", True),
        (axes[2], [[r.duration for r in by[n] if r.success] for n in names], "trajectory duration (s)", False),
        (axes[3], [[1e3 * r.min_clearance for r in by[n] if r.success] for n in names], "minimum clearance (mm)", False),
    ]
    for ax, data, label, log in panels:
        ax.boxplot([d if d else [np.nan] for d in data], tick_labels=names)
        ax.set_ylabel(label)
        if log:
            ax.set_yscale("log")
    for ax in axes:
        ax.tick_params(axis="x", rotation=35)
        ax.grid(axis="y", alpha=0.3)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
