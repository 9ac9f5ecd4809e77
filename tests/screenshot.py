"""Render an HTML page (e.g. a Meshcat replay) to PNG with Debian's headless Chromium.

Test tooling (not part of the library), also used to make the README's pictures from the project's own output. The page
is opened from a file with the network switched off; the console log is returned so callers
can check for failed requests and errors.
"""

from __future__ import annotations

import shutil
import subprocess
import tempfile
from dataclasses import dataclass
from pathlib import Path

#: Console lines that Chromium's software WebGL prints on every page; not errors of the page.
BENIGN_CONSOLE = ("GL Driver Message", "GPU stall due to ReadPixels")
#: Substrings of console lines that mean the page failed somewhere.
ERROR_MARKERS = ("Uncaught", "Error", "Failed to load resource", "net::ERR_", "is not defined", "Cannot read")


@dataclass
class Screenshot:
    png: Path
    console: list[str]  # the page's console messages

    @property
    def console_errors(self) -> list[str]:
        return [c for c in self.console if not any(b in c for b in BENIGN_CONSOLE) and any(m in c for m in ERROR_MARKERS)]


def find_chromium() -> str | None:
    """Path of a Chromium binary, or None."""
    for name in ("chromium", "chromium-browser", "google-chrome"):
        path = shutil.which(name)
        if path:
            return path
    return None


def screenshot(html: Path, png: Path, *, size: tuple[int, int] = (900, 600), budget_ms: int = 4000) -> Screenshot:
    """Load ``html`` headless (software WebGL) and save a screenshot to ``png``.

    Raises:
        FileNotFoundError: no Chromium is installed (``apt-get install chromium``).
        RuntimeError: Chromium failed or wrote no image.
    """
    binary = find_chromium()
    if binary is None:
        raise FileNotFoundError("headless Chromium not found: install Debian's `chromium` package (make test does).")
    png = Path(png).resolve()
    png.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as profile:
        cmd = [
            binary,
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-quic",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            f"--user-data-dir={profile}",
            "--enable-unsafe-swiftshader",
            "--use-angle=swiftshader",
            f"--window-size={size[0]},{size[1]}",
            f"--virtual-time-budget={budget_ms}",
            "--enable-logging=stderr",
            "--v=0",
            f"--screenshot={png}",
            Path(html).resolve().as_uri(),
        ]
        res = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    if not png.is_file():
        raise RuntimeError(f"Chromium wrote no screenshot (exit {res.returncode}): {res.stderr[-1500:]}")
    console = [line for line in res.stderr.splitlines() if ":CONSOLE" in line]
    return Screenshot(png, console)
