"""Helpers of the tests that run the commands and their faults: tiny training configs, strict
JSON, CSV rows, a small disk, subprocesses, the sockets a process listens on."""

import contextlib
import csv
import json
import os
import subprocess
import sys
import time
from pathlib import Path

from rl.algorithms import Hyperparameters
from rl.training import TrainConfig, train

TESTS_DIR = Path(__file__).resolve().parent


def strict_json(path: Path):
    def no_constant(token):
        raise ValueError(f"non-standard JSON token {token}")

    return json.loads(Path(path).read_text(), parse_constant=no_constant)


def tiny_config(episodes=3, **kw):
    kw.setdefault("checkpoint_every", 1)
    return TrainConfig(
        segment=2,
        algo="hm-ddpg",
        episodes=episodes,
        max_steps=20,
        seed=3,
        hp=Hyperparameters(learning_starts=30, net_arch=[16, 16], saturation_episode=2),
        **kw,
    )


def csv_rows(path):
    with open(path) as fh:
        return list(csv.DictReader(fh))


def listening_addresses(port: int, pid: int | None = None) -> set[str]:
    """Local addresses that process ``pid`` (default this one) or a child listens on at ``port``."""
    from planning.sockets import listening_sockets, process_tree

    return {addr for addr, p, _, _ in listening_sockets(process_tree(pid or os.getpid())) if p == port}


def trained_run(tmp_path, episodes=3):
    out = tmp_path / "run"
    train(tiny_config(episodes=episodes, command="first"), out, progress=False)
    return out


def edit_file(path: Path, old: str, new: str) -> None:
    text = path.read_text()
    assert old in text
    path.write_text(text.replace(old, new, 1))


def compare_cli(argv, capsys=None):
    from planning.cli.compare import main

    code = main(["--no-progress", *argv])
    return code, (capsys.readouterr() if capsys is not None else None)


@contextlib.contextmanager
def small_disk(path: Path, size: str):
    """A tmpfs of ``size`` at ``path`` (root on Linux); None where it cannot be mounted."""
    path.mkdir(parents=True, exist_ok=True)
    mounted = (
        subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(path)], capture_output=True).returncode == 0
        if os.geteuid() == 0
        else False
    )
    try:
        yield path if mounted else None
    finally:
        if mounted:
            subprocess.run(["umount", "-l", str(path)], capture_output=True)


def wait_for_rows(path: Path, rows: int, limit: float = 240.0) -> None:
    """Wait until the CSV at ``path`` has ``rows`` lines (its header counted), or ``limit`` s."""
    deadline = time.monotonic() + limit
    while time.monotonic() < deadline and not (path.is_file() and len(path.read_text().splitlines()) >= rows):
        time.sleep(0.1)


def fill_disk(folder: Path, leave: int) -> None:
    """Fill the file system of ``folder`` up to ``leave`` bytes."""
    st = os.statvfs(folder)
    free = st.f_bavail * st.f_frsize
    with open(folder / "filler", "wb") as fh:
        with contextlib.suppress(OSError):
            fh.write(b"\0" * max(0, free - leave))


def run_module(module, argv, timeout=120):
    res = subprocess.run([sys.executable, "-m", module, *argv], capture_output=True, text=True, timeout=timeout)
    return res.returncode, res.stdout + res.stderr
