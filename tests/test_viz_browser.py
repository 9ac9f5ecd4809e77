"""The exported Meshcat pages render in headless Chromium: no errors, and the scene is drawn."""

import os
from pathlib import Path

import numpy as np
import pytest
from PIL import Image
from screenshot import find_chromium, screenshot

from planning.cli.compare import main as plan_compare

pytestmark = pytest.mark.browser  # drives headless Chromium

#: Screenshots go to $TEST_ARTIFACTS when set (to look at them), else to a temporary folder.
ARTIFACTS_ENV = "TEST_ARTIFACTS"


@pytest.fixture(scope="module")
def artifacts(tmp_path_factory) -> Path:
    where = os.environ.get(ARTIFACTS_ENV)
    return Path(where) if where else tmp_path_factory.mktemp("screenshots")


@pytest.fixture(scope="module", params=["textile", "machine-tending"])
def replay_html(request, tmp_path_factory):
    """A replay of segment 2 (rrtconnect and spline) on each shipped cell."""
    d = tmp_path_factory.mktemp("replay")
    html = d / f"replay-{request.param}.html"
    assert (
        plan_compare(
            [
                "--models",
                request.param,
                "--segment",
                "2",
                "--planners",
                "rrtconnect,spline",
                "--trials",
                "2",
                "--no-progress",
                "--out",
                str(d / "run"),
                "--html",
                str(html),
            ]
        )
        == 0
    )
    return html


def test_chromium_is_installed():
    assert find_chromium(), "install Debian's chromium package (make test installs it when run as root)"


def test_replay_renders_without_errors(replay_html, artifacts):
    shot = screenshot(replay_html, artifacts / replay_html.with_suffix(".png").name)
    assert shot.console_errors == [], shot.console_errors
    img = np.asarray(Image.open(shot.png).convert("RGB"))
    colours = len(np.unique(img.reshape(-1, 3), axis=0))
    assert colours > 1000, f"only {colours} distinct colours: the canvas looks blank"
    # Not just the grey background: some strongly coloured pixels (the arm, the traces; a blank
    # canvas has none). Measured 2026-12-16: 13 % on the textile cell, 1.2 % on the machine-
    # tending cell, whose grey machine and light fence fill much of the view.
    saturation = img.max(axis=2).astype(int) - img.min(axis=2).astype(int)
    assert (saturation > 60).mean() > 0.008


def test_cell_view_page_renders(tmp_path, artifacts):
    from planning.cli.cell_view import main as cell_view

    html = tmp_path / "cell.html"
    assert cell_view(["--html", str(html), "--segment", "1"]) == 0
    shot = screenshot(html, artifacts / "cell.png")
    assert shot.console_errors == []
    img = np.asarray(Image.open(shot.png).convert("RGB"))
    assert len(np.unique(img.reshape(-1, 3), axis=0)) > 1000
