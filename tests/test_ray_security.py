"""Nobody in through Ray: a local Ray that a command starts listens on loopback only and
refuses a client without its session's token (fault round 2, item 1)."""

import os
import signal
import subprocess
import sys
import time

import pytest
import yaml

from planning.local_ray import LOOPBACK_ADDRESSES
from planning.sockets import listening_sockets, process_tree

pytestmark = [pytest.mark.ray, pytest.mark.training]  # runs Ray and trains

SPEC = {
    "algos": ["ddpg"],
    "segments": [3],
    "seeds": [0, 1],
    "episodes": 2000,
    "max_steps": 40,
    "checkpoint_every": 2,
    "eval_episodes": 1,
    "noise_episodes": 0,
    "learning_starts": 30,
}


def test_a_sweeps_local_ray_listens_on_loopback_only_and_needs_its_token(tmp_path):
    """While the sweep trains: every listener of its process tree on loopback, a client without
    the token refused; then Ctrl-C stops the sweep (exit 130) with checkpoints to resume from."""
    spec = tmp_path / "spec.yaml"
    spec.write_text(yaml.safe_dump(SPEC))
    proc = subprocess.Popen(
        [sys.executable, "-m", "rl.cli.sweep", "--spec", str(spec), "--out", str(tmp_path / "sweep"), "--num-cpus", "2"],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    seen: dict[tuple[str, int], str] = {}
    workers_seen = False
    try:
        deadline = time.time() + 240
        while proc.poll() is None and time.time() < deadline:
            for addr, port, _, name in listening_sockets(process_tree(proc.pid)):
                seen[(addr, port)] = name
            workers_seen = workers_seen or any("ray::" in n or n.startswith("ray::") for n in seen.values())
            if workers_seen and any(n == "gcs_server" for n in seen.values()) and len(seen) >= 5:
                break
            time.sleep(0.3)
        assert seen, "the sweep's Ray never listened on anything: the probe saw no Ray"
        exposed = {k: v for k, v in seen.items() if k[0] not in LOOPBACK_ADDRESSES}
        assert not exposed, f"Ray processes listen beyond loopback: {exposed}"
        gcs_ports = [port for (addr, port), name in seen.items() if name == "gcs_server"]
        assert gcs_ports, f"no GCS among the listeners: {seen}"
        # A client without the session's token is refused, even on loopback.
        # (Ray would rewrite 127.0.0.1 to the external address, where nothing listens; the
        # switch makes the intruder knock on loopback itself.)
        env = {**{k: v for k, v in os.environ.items() if not k.startswith("RAY_")}, "RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER": "0"}
        code = f"import ray, sys\nray.init(address='127.0.0.1:{gcs_ports[0]}', log_to_driver=False)\nprint('CONNECTED'); sys.exit(0)\n"
        try:  # Ray's client retries a refused connection for minutes; 40 s of refusals is enough
            intruder = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=40)
            said, refused = intruder.stdout + intruder.stderr, intruder.returncode != 0
        except subprocess.TimeoutExpired as exc:
            said, refused = _text(exc.stdout) + _text(exc.stderr), True
        assert refused and "CONNECTED" not in said, said[-2000:]
        assert "Authentication token is missing or incorrect" in said, said[-2000:]
        assert proc.poll() is None, "the sweep ended before the checks were done: give it more episodes"
    finally:
        proc.send_signal(signal.SIGINT)
        out, _ = proc.communicate(timeout=300)
    assert proc.returncode == 130, out[-3000:]
    assert "interrupted" in out and "run the same command again to resume" in out
    assert "Traceback" not in out, out[-3000:]
    for seed in (0, 1):
        latest = tmp_path / "sweep" / f"ddpg-segment3-seed{seed}-ou" / "checkpoints" / "latest.json"
        assert latest.is_file(), f"seed {seed} left no checkpoint to resume from"
        assert not (latest.parent.parent / "error.json").exists()  # an interruption is not a failure


def _text(b) -> str:
    return b.decode(errors="replace") if isinstance(b, bytes) else (b or "")


def test_plan_compares_local_ray_listens_on_loopback_only(tmp_path):
    """The local Ray of plan-compare --workers 2: while its actors run trials, every listener of
    the command's process tree is on loopback; Ctrl-C stops it with the finished trials kept."""
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "planning.cli.compare",
            "--planners",
            "rrtconnect,spline",
            "--trials",
            "300",
            "--workers",
            "2",
            "--no-progress",
            "--out",
            str(tmp_path / "run"),
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    seen: dict[tuple[str, int], str] = {}
    try:
        deadline = time.time() + 240
        partial = tmp_path / "run" / "trials.partial.jsonl"
        while proc.poll() is None and time.time() < deadline:
            for addr, port, _, name in listening_sockets(process_tree(proc.pid)):
                seen[(addr, port)] = name
            if partial.is_file() and len(partial.read_text().splitlines()) >= 20 and any(n == "gcs_server" for n in seen.values()):
                break
            time.sleep(0.3)
        assert any(n == "gcs_server" for n in seen.values()), f"no Ray seen: {seen}"
        exposed = {k: v for k, v in seen.items() if k[0] not in LOOPBACK_ADDRESSES}
        assert not exposed, f"Ray processes listen beyond loopback: {exposed}"
        assert proc.poll() is None, "the run ended before the checks were done: give it more trials"
    finally:
        proc.send_signal(signal.SIGINT)
        out, _ = proc.communicate(timeout=300)
    assert proc.returncode == 130, out[-3000:]
    assert "Traceback" not in out, out[-3000:]


@pytest.mark.ray  # a local Ray
def test_a_local_rays_temp_folder_is_private_and_a_killed_ones_is_removed(tmp_path):
    import tempfile

    from planning.local_ray import DRIVER_FILE, TEMP_PREFIX, ray_session, remove_stale_temp_dirs

    dead = tempfile.mkdtemp(prefix=TEMP_PREFIX)  # as a SIGKILLed driver leaves it
    child = subprocess.Popen([sys.executable, "-c", "pass"])
    child.wait()
    with open(os.path.join(dead, DRIVER_FILE), "w") as fh:
        fh.write(str(child.pid))
    alive = tempfile.mkdtemp(prefix=TEMP_PREFIX)
    with open(os.path.join(alive, DRIVER_FILE), "w") as fh:
        fh.write(str(os.getpid()))
    # Another live Ray's folder (another test run's, say) is no concern of this session's.
    others = {p for p in os.listdir(tempfile.gettempdir()) if p.startswith(TEMP_PREFIX)} - {os.path.basename(dead)}
    try:
        with ray_session(num_cpus=1):
            assert not os.path.exists(dead) and os.path.isdir(alive)
            mine = [p for p in os.listdir(tempfile.gettempdir()) if p.startswith(TEMP_PREFIX) and p not in others]
            assert len(mine) == 1
            path = os.path.join(tempfile.gettempdir(), mine[0])
            assert os.stat(path).st_mode & 0o777 == 0o700  # Ray opened it to everyone; only this user enters it
        assert not os.path.exists(path)
    finally:
        import shutil

        shutil.rmtree(alive, ignore_errors=True)
    assert remove_stale_temp_dirs() == []


def test_a_cluster_on_loopback_is_joined_over_loopback():
    from planning.local_ray import _is_loopback_address

    assert _is_loopback_address("127.0.0.1:6379") and _is_loopback_address("ray://localhost:10001") and _is_loopback_address("[::1]:6379")
    assert not _is_loopback_address("10.1.2.3:6379") and not _is_loopback_address("auto")
