"""Plot functions on real outputs: a short training run's CSVs and a real plan-compare run."""

import numpy as np
import pytest
from PIL import Image

from planning.compare import load_records
from planning.compare.plots import plot_comparison, plot_tcp_paths
from rl.algorithms import Hyperparameters
from rl.plots import plot_learning_curves
from rl.training import TrainConfig, train


def _is_a_real_figure(path, min_colours=50):
    img = np.asarray(Image.open(path).convert("RGB"))
    return img.shape[0] > 200 and img.shape[1] > 300 and len(np.unique(img.reshape(-1, 3), axis=0)) >= min_colours


@pytest.mark.training  # trains
def test_learning_curves_from_training_csvs(tmp_path):
    runs = {}
    for algo in ("hm-ddpg", "ddpg"):
        cfg = TrainConfig(
            segment=3,
            algo=algo,
            episodes=4,
            max_steps=30,
            seed=1,
            checkpoint_every=10,
            hp=Hyperparameters(learning_starts=40, net_arch=[32, 32], saturation_episode=3),
        )
        train(cfg, tmp_path / algo, progress=False)
        runs[algo] = tmp_path / algo / "episodes.csv"
    png = plot_learning_curves(runs, tmp_path / "curves.png", window=2)
    assert _is_a_real_figure(png)


@pytest.mark.slow  # seconds of planning
def test_comparison_and_tcp_plots_from_plan_compare(cell, tmp_path):
    from planning.cli.compare import main

    assert (
        main(["--segment", "1", "--planners", "rrtconnect,spline", "--trials", "3", "--no-progress", "--out", str(tmp_path / "run")]) == 0
    )
    meta, records = load_records(tmp_path / "run" / "trials.json")
    png = plot_comparison(records, tmp_path / "cmp.png", title="test")
    assert _is_a_real_figure(png)
    solved = {r.planner: np.array(r.path) for r in records if r.trial == 0 and r.success}
    assert solved
    png = plot_tcp_paths(cell, solved, tmp_path / "tcp.png")
    assert _is_a_real_figure(png)
