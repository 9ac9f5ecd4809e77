"""Command-line options that several of the planning commands share, defined once."""

from __future__ import annotations

import argparse
import math
import os
from pathlib import Path

from planning.cell.config import SHIPPED_CELLS
from planning.sockets import grpc_answer


def add_model_dir_option(
    p: argparse.ArgumentParser, what: str = "the cell folder (cell.yaml and its models)", default: str = "the shipped textile cell"
) -> None:
    """``--models DIR|NAME``: the folder with ``cell.yaml`` and the model files it names, or a
    shipped cell's name (:func:`cell_folder_arg`). ``what`` and ``default`` word its help."""
    names = ", ".join(SHIPPED_CELLS)
    p.add_argument("--models", type=cell_folder_arg, default=None, help=f"{what}, or a shipped cell's name ({names}); default {default}")


def cell_folder_arg(text: str) -> Path:
    """An argparse ``type`` for a cell: a folder that exists, else a shipped cell's name
    (:data:`planning.cell.config.SHIPPED_CELLS`). Anything else is refused here, naming both."""
    path = path_arg(text)
    if path.is_dir():
        return path
    if text in SHIPPED_CELLS:
        return SHIPPED_CELLS[text]
    raise argparse.ArgumentTypeError(
        f"{text!r} is neither a folder nor a shipped cell; give the folder that holds cell.yaml, or one of {', '.join(SHIPPED_CELLS)}"
    )


def path_arg(text: str) -> Path:
    """An argparse ``type`` for a file or folder path: refuses an empty value (``Path("")`` would
    silently be the current folder)."""
    if not text.strip():
        raise argparse.ArgumentTypeError("an empty path; give a file or folder path")
    return Path(text)


#: The most workers a command starts or asks a cluster for, and the most audit chains.
MAX_WORKERS, MAX_AUDIT_CHAINS = 1024, 1_000_000
#: Seconds a Ray address is given to accept a connection before the command refuses it.
ADDRESS_PROBE_TIMEOUT = 5.0


def positive_float_arg(what: str):
    """An argparse ``type``: a positive, finite number (``what`` words its unit in the error)."""

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not a number of {what}") from None
        if not (math.isfinite(value) and value > 0):
            raise argparse.ArgumentTypeError(f"{text} {what}: give a positive number")
        return value

    return parse


def bounded_int_arg(least: int, most: int, what: str):
    """An argparse ``type``: a whole number from ``least`` to ``most`` (``what`` words the error)."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not a whole number of {what}") from None
        if not least <= value <= most:
            raise argparse.ArgumentTypeError(f"{value} {what}: give {least} to {most}")
        return value

    return parse


def address_or_environment(given: str | None) -> str | None:
    """``--address`` as given, else the ``RAY_ADDRESS`` variable's (checked as
    :func:`ray_address_arg` checks an option), else None: the one place the commands read it.

    Raises:
        argparse.ArgumentTypeError: ``RAY_ADDRESS`` is not a reachable Ray address (the message
            begins with the variable's name).
    """
    if given is not None or not os.environ.get("RAY_ADDRESS"):
        return given
    try:
        return ray_address_arg(os.environ["RAY_ADDRESS"])
    except argparse.ArgumentTypeError as exc:
        raise argparse.ArgumentTypeError(f"RAY_ADDRESS: {exc}") from None


def ray_address_arg(text: str) -> str:
    """An argparse ``type`` for a Ray cluster's address: ``auto``, ``host:port`` or
    ``ray://host:port`` (port 1-65535, a host that resolves), checked here so that a malformed one
    fails before Ray is started; so is an address where nothing accepts a connection, or where the
    listener does not answer within :data:`ADDRESS_PROBE_TIMEOUT` s as a Ray head's gRPC servers
    do (Ray would wait for minutes): :func:`planning.sockets.grpc_answer`."""
    text = text.strip()
    if text == "auto":
        return text
    bare = text.removeprefix("ray://")
    host, sep, port_text = bare.rpartition(":")
    host = host.strip("[]")
    if not sep or not host or not port_text.isdigit() or not 1 <= int(port_text) <= 65535:
        raise argparse.ArgumentTypeError(f"{text!r} is not a Ray address: give host:port (port 1-65535), ray://host:port, or auto")
    try:
        answer = grpc_answer(host, int(port_text), ADDRESS_PROBE_TIMEOUT)
    except (OSError, UnicodeError) as exc:
        raise argparse.ArgumentTypeError(
            f"nothing accepts connections at {host}:{port_text} ({exc}); start the cluster's head there (`ray start --head`) "
            f"or give its address"
        ) from None
    if answer:
        raise argparse.ArgumentTypeError(
            f"{host}:{port_text} accepts connections but is no Ray head ({answer}); give the address `ray start --head` "
            f"printed (its GCS port, 6379 by default, or ray://host:10001 for Ray Client)"
        )
    return text
