"""Ray for the toolkit's commands: a local Ray that nobody else can reach, or a cluster's own.

Ray 2.60 binds every one of its servers (the GCS, the raylet, the object manager, the agents and
each worker's gRPC server) to the wildcard address ``*`` / ``::`` whenever the node's IP address
is an external one, and it replaces a ``127.0.0.1`` node address given to ``ray.init`` by the
machine's external address unless ``RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER=0`` says that this Ray will
not form a cluster. Measured here: with that variable and ``_node_ip_address="127.0.0.1"`` every
process of a local Ray listens on ``127.0.0.1`` (the v6 sockets on ``::ffff:127.0.0.1``, the same
loopback address in its IPv4-mapped form), and nothing on another interface.

:func:`ray_session` therefore starts a local Ray

- on loopback only (the two settings above), with no dashboard;
- with Ray's token authentication on: a fresh random token for this session in
  ``RAY_AUTH_TOKEN`` (``RAY_AUTH_MODE=token``), which the Ray processes inherit; a process
  without it is refused even on loopback. Nothing is written to ``~/.ray``;
- in a private temporary folder (short: Ray's socket paths must stay under ~100 characters),
  removed when the session ends,
- with its workers at the command's own priority (Ray's default niceness 15 starves them
  beside any other busy process),

and restores the environment it changed when it ends. With ``address`` it joins an existing
cluster instead, whose own network and authentication settings apply (:data:`CLUSTER_NOTICE`).
"""

from __future__ import annotations

import logging
import os
import secrets
import shutil
import tempfile
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any

from planning.files import pid_alive

#: Loopback addresses a local Ray may listen on (the IPv4-mapped form is what a dual-stack v6
#: socket bound to 127.0.0.1 shows in /proc/net/tcp6).
LOOPBACK_ADDRESSES = ("127.0.0.1", "::1", "::ffff:127.0.0.1")

#: What a command prints when it joins a cluster rather than starting its own Ray.
CLUSTER_NOTICE = (
    "joining the Ray cluster at {address}: its own network binding and authentication apply "
    "(this toolkit secures only the local Ray it starts itself; see Ray's security docs)"
)

#: Ray's own log lines stay out of the command's output (warnings still reach the root logger):
#: with Ray's handlers configured, a driver that inits Ray twice writes through the first
#: handler's stream, which may be closed by then.
_QUIET = {"configure_logging": False, "logging_level": logging.WARNING}

#: Environment a local Ray is started with (the token is added per session). Ray starts its
#: workers at niceness 15 by default: beside any other busy process on the machine they then
#: starve (measured here: an actor's imports 44 s instead of 3 s, its collision checks 3x
#: slower, while a comparison ran on both cores); a local Ray's workers are the command's own.
_LOCAL_ENV = {"RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER": "0", "RAY_AUTH_MODE": "token", "RAY_worker_niceness": "0"}


@contextmanager
def _environment(values: dict[str, str]) -> Iterator[None]:
    saved = {k: os.environ.get(k) for k in values}
    os.environ.update(values)
    try:
        yield
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def _refresh_ray_settings() -> None:
    """Make an already imported Ray see the environment of :data:`_LOCAL_ENV`: it reads the
    cluster switch at import (``ray_constants.ENABLE_RAY_CLUSTER``) and caches its C++ config
    (the authentication mode) and the token."""
    from ray._private import ray_constants

    ray_constants.ENABLE_RAY_CLUSTER = False
    _reload_ray_config()


def _reload_ray_config() -> None:
    from ray._raylet import AuthenticationTokenLoader, Config  # type: ignore[attr-defined]  # compiled, not in its stubs

    Config.initialize("")
    AuthenticationTokenLoader.instance().reset_cache()


def exposed_listeners(pid: int | None = None) -> list[tuple[str, int, str]]:
    """``(address, port, process name)`` of every TCP socket that the process ``pid`` (default:
    this one) or a descendant of it listens on at an address other than loopback. Linux only
    (read from ``/proc``); elsewhere an empty list."""
    from planning.sockets import listening_sockets, process_tree

    if not os.path.isdir("/proc/net"):
        return []
    tree = process_tree(os.getpid() if pid is None else pid)
    return [(a, port, name) for a, port, _, name in listening_sockets(tree) if a not in LOOPBACK_ADDRESSES]


class ExposedRayError(RuntimeError):
    """A local Ray listened beyond loopback (a Ray version that ignores the settings above); it
    was shut down before any task ran."""


@contextmanager
def ray_session(*, address: str | None = None, num_cpus: int | None = None, notice: Callable[[str], None] = print) -> Iterator[Any]:
    """The ``ray`` module, initialised for the duration of the ``with`` block.

    Args:
        address: a running cluster to join (``host:port``, ``ray://...`` or ``auto``); its
            security settings apply and ``notice`` says so. ``None``: start a local Ray on
            loopback only, with token authentication, whatever ``RAY_ADDRESS`` says (the
            command-line tools read that variable as their ``--address``; the library reads none).
        num_cpus: CPUs of a local Ray (default: this machine's cores). Ignored with ``address``.
        notice: where the cluster notice goes.

    Raises:
        ImportError: Ray is not installed (``pip install .[cluster]``).
        RuntimeError: Ray is already initialised in this process by someone else: its settings
            are not this function's to vouch for.
        ExposedRayError: the local Ray listened on an address other than loopback once started
            (checked on Linux); it is shut down first.
    """
    if address:
        import ray

        if ray.is_initialized():
            raise RuntimeError(_ALREADY)
        notice(CLUSTER_NOTICE.format(address=address))
        # A cluster on this machine's loopback is joined over loopback: without this, Ray's driver
        # takes the machine's external address as its own and connects through it.
        local = {"_node_ip_address": "127.0.0.1"} if _is_loopback_address(address) else {}
        ray.init(address=address, include_dashboard=False, log_to_driver=False, **_QUIET, **local)
        try:
            yield ray
        finally:
            ray.shutdown()
        return
    env = dict(_LOCAL_ENV, RAY_AUTH_TOKEN=secrets.token_hex(32))
    with _environment(env):
        import ray
        from ray._private import ray_constants

        if ray.is_initialized():
            raise RuntimeError(_ALREADY)
        cluster_switch = ray_constants.ENABLE_RAY_CLUSTER
        remove_stale_temp_dirs()
        temp_dir = tempfile.mkdtemp(prefix=TEMP_PREFIX)
        with open(os.path.join(temp_dir, DRIVER_FILE), "w") as fh:
            fh.write(str(os.getpid()))
        try:
            _refresh_ray_settings()
            ray.init(
                address="local",  # a new local Ray, not the cluster an exported RAY_ADDRESS names
                num_cpus=num_cpus or os.cpu_count(),
                include_dashboard=False,
                log_to_driver=False,
                _node_ip_address="127.0.0.1",
                **_QUIET,
                _temp_dir=temp_dir,
            )
            os.chmod(temp_dir, 0o700)  # Ray opens it to everyone (0777): only this user may enter it
            exposed = exposed_listeners()
            if exposed:
                raise ExposedRayError(
                    f"the local Ray listens beyond loopback ({exposed}); it was shut down. This Ray "
                    f"version ignores the loopback settings: install the one in constraints.txt."
                )
            yield ray
        finally:
            ray.shutdown()  # a local Ray we started is not left running
            ray_constants.ENABLE_RAY_CLUSTER = cluster_switch
            shutil.rmtree(temp_dir, ignore_errors=True)
    _reload_ray_config()  # Ray's cached config follows the restored environment again


#: A local Ray's private temp folder: ``<system temp>/tcray-<random>``, holding the driver's pid.
TEMP_PREFIX, DRIVER_FILE = "tcray-", "driver.pid"


def _is_loopback_address(address: str) -> bool:
    """Whether a Ray address (``host:port``, ``ray://host:port``) names a loopback host."""
    from planning.sockets import is_loopback

    return is_loopback(address.removeprefix("ray://").rpartition(":")[0].strip("[]"))


def remove_stale_temp_dirs() -> list[str]:
    """Remove the private temp folders of local Rays whose driver is gone (killed with SIGKILL,
    so it could not remove its own); the folders removed. A folder without a driver file, or
    whose driver runs, is kept."""
    removed = []
    for folder in sorted(os.listdir(tempfile.gettempdir())):
        path = os.path.join(tempfile.gettempdir(), folder)
        if not folder.startswith(TEMP_PREFIX) or not os.path.isdir(path):
            continue
        try:
            with open(os.path.join(path, DRIVER_FILE)) as fh:
                pid = int(fh.read().strip())
        except (OSError, ValueError):
            continue
        if pid_alive(pid):
            continue  # its driver runs (or another user's process has that pid)
        shutil.rmtree(path, ignore_errors=True)
        removed.append(path)
    return removed


_ALREADY = (
    "Ray is already initialised in this process; call ray.shutdown() first, so that this command starts "
    "(or joins) a Ray whose network settings it knows."
)
