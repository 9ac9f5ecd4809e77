"""The layers hold and are enforced: import-linter's contracts (pyproject.toml) are kept by the
tree, and break on a planted import circle or an import from a layer above (#34 item 3)."""

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
LINT = Path(sys.executable).parent / "lint-imports"


def _lint(folder: Path) -> subprocess.CompletedProcess:
    return subprocess.run(
        [str(LINT), "--config", str(folder / "pyproject.toml"), "--no-cache"],
        cwd=folder,
        env={"PATH": str(LINT.parent), "PYTHONPATH": str(folder)},
        capture_output=True,
        text=True,
        timeout=300,
    )


def _copy(into: Path) -> Path:
    into.mkdir()
    for name in ("planning", "rl"):
        shutil.copytree(ROOT / name, into / name, ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copy(ROOT / "pyproject.toml", into / "pyproject.toml")
    return into


def test_the_tree_keeps_every_contract(tmp_path):
    result = _lint(_copy(tmp_path / "tree"))
    assert result.returncode == 0 and "0 broken" in result.stdout, result.stdout + result.stderr


@pytest.mark.parametrize(
    "module, planted, broken",
    [
        ("planning/errors.py", "import planning.cell.model", "planning's layers"),  # the bottom layer importing one above
        ("planning/cell/query.py", "import planning.cell.model", "The cell's layers"),
        ("planning/compare/records.py", "import planning.compare.session", "The comparison's layers"),
        ("planning/cell/model.py", "import rl.env", "planning never imports rl"),
        ("rl/memory.py", "import rl.training", "rl's layers"),
    ],
)
def test_a_planted_import_breaks_its_contract(tmp_path, module, planted, broken):
    folder = _copy(tmp_path / "planted")
    with open(folder / module, "a") as source:
        source.write(f"\n{planted}  # planted\n")
    result = _lint(folder)
    assert result.returncode != 0, result.stdout
    lines = {line.rsplit(" ", 1)[0]: line.rsplit(" ", 1)[1] for line in result.stdout.splitlines() if line.endswith(("KEPT", "BROKEN"))}
    (status,) = [v for k, v in lines.items() if k.startswith(broken)]
    assert status == "BROKEN", result.stdout
    circle = "KEPT" if planted.startswith("import rl") and module.startswith("planning") else "BROKEN"  # rl -> planning is allowed
    assert lines["No import circles among the modules of any package"] == circle, result.stdout


def test_the_architecture_page_draws_the_contracts_layers():
    import re
    import tomllib

    contracts = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["importlinter"]["contracts"]
    page = (ROOT / "docs" / "ARCHITECTURE.md").read_text()
    drawn = dict(re.findall(r"<!-- layers: (.+?) -->\n```\n(.*?)\n```", page, re.S))
    layered = {c["name"]: c["layers"] for c in contracts if c["type"] == "layers"}
    assert drawn.keys() == layered.keys()
    for name, layers in layered.items():
        assert drawn[name].splitlines() == layers, f"docs/ARCHITECTURE.md draws {name!r} otherwise than pyproject.toml"
