"""The documentation gate closes: ``mkdocs build --strict`` (as ``make docs`` runs it) fails on a
planted broken link and passes on the tree (#34 item 6; with ``--quiet``, mkdocs 1.6 exits 0 on
warnings)."""

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
MKDOCS = Path(sys.executable).parent / "mkdocs"


def _docs_command() -> list[str]:
    """The Makefile's mkdocs command line (its ``docs`` target), run from the venv of the tests."""
    recipe = re.search(r"^\t(?:NO_MKDOCS_2_WARNING=1 )?\$\(BIN\)/mkdocs (build[^#\n]*)", (ROOT / "Makefile").read_text(), re.M)
    assert recipe, "the Makefile's docs target runs no mkdocs build"
    return [str(MKDOCS), *recipe.group(1).split()]


def _copy_site(into: Path) -> Path:
    into.mkdir(parents=True)
    shutil.copy(ROOT / "mkdocs.yml", into / "mkdocs.yml")
    shutil.copytree(ROOT / "docs", into / "docs")
    index = into / "docs" / "index.md"
    index.write_text((ROOT / "README.md").read_text().replace("](docs/", "]("))  # as `make docs` writes it
    return into


def _build(folder: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "NO_MKDOCS_2_WARNING": "1"}
    return subprocess.run([*_docs_command(), "-d", str(folder / "site")], cwd=folder, env=env, capture_output=True, text=True, timeout=300)


@pytest.mark.slow  # two documentation builds
def test_the_docs_build_fails_on_a_broken_link_and_passes_on_the_tree(tmp_path):
    assert "--quiet" not in _docs_command() and "--strict" in _docs_command()
    good = _build(_copy_site(tmp_path / "good"))
    assert good.returncode == 0, good.stdout + good.stderr
    bad = _copy_site(tmp_path / "bad")
    with open(bad / "docs" / "cli.md", "a") as page:
        page.write("\nSee [the missing page](no-such-page.md).\n")
    broken = _build(bad)
    assert broken.returncode != 0 and "no-such-page.md" in broken.stdout + broken.stderr
