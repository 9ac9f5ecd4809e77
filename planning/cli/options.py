"""Command-line options that several of the planning commands share, defined once."""

from __future__ import annotations

import argparse
from pathlib import Path

from planning.cell_config import SHIPPED_CELLS


def add_model_dir_option(
    p: argparse.ArgumentParser, what: str = "the cell folder (cell.yaml and its models)", default: str = "the shipped textile cell"
) -> None:
    """``--models DIR|NAME``: the folder with ``cell.yaml`` and the model files it names, or a
    shipped cell's name (:func:`cell_folder_arg`). ``what`` and ``default`` word its help."""
    names = ", ".join(SHIPPED_CELLS)
    p.add_argument("--models", type=cell_folder_arg, default=None, help=f"{what}, or a shipped cell's name ({names}); default {default}")


def cell_folder_arg(text: str) -> Path:
    """An argparse ``type`` for a cell: a folder that exists, else a shipped cell's name
    (:data:`planning.cell_config.SHIPPED_CELLS`). Anything else is refused here, naming both."""
    path = path_arg(text)
    if path.is_dir():
        return path
    if text in SHIPPED_CELLS:
        return SHIPPED_CELLS[text]
    raise argparse.ArgumentTypeError(
        f"{text!r} is neither a folder nor a shipped cell; give the folder that holds cell.yaml, or one of {', '.join(SHIPPED_CELLS)}"
    )


def add_meshcat_options(p: argparse.ArgumentParser) -> None:
    """``--host`` and ``--port`` of the Meshcat server (loopback unless asked otherwise)."""
    p.add_argument(
        "--host",
        type=host_arg,
        default="127.0.0.1",
        help="address Meshcat listens on (default 127.0.0.1, this machine only; '*' or 0.0.0.0 exposes it, unauthenticated)",
    )
    p.add_argument(
        "--port", type=port_arg, default=None, help="Meshcat port, 1024-65535, or 0 for any free one (default 7000 or the next free one)"
    )


def port_arg(text: str) -> int:
    """An argparse ``type`` for Meshcat's TCP port: a whole number from 1024 to 65535 (Drake's
    Meshcat refuses the privileged ports below, by ending the process), or 0 (any free port,
    chosen when the server starts)."""
    try:
        port = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a port number (1024-65535, or 0)") from None
    if not (port == 0 or 1024 <= port <= 65535):
        raise argparse.ArgumentTypeError(
            f"{port}: give a port from 1024 to 65535 (Meshcat takes no privileged port), or 0 for any free one"
        )
    return port


def host_arg(text: str) -> str:
    """An argparse ``type`` for an address to listen on: ``*``, or a name or IP address this
    machine resolves at once (checked here, so a bad one fails before the server starts)."""
    import ipaddress
    import socket

    text = text.strip()
    if text in ("*", ""):
        if not text:
            raise argparse.ArgumentTypeError("an empty host; give an address such as 127.0.0.1")
        return text
    try:
        ipaddress.ip_address(text)
        return text
    except ValueError:
        pass
    if any(c.isdigit() for c in text.split(".")[-1]) and all(part.isdigit() for part in text.split(".")):
        raise argparse.ArgumentTypeError(f"{text!r} is not a valid IP address")
    try:
        socket.getaddrinfo(text, None)
    except (socket.gaierror, UnicodeError) as exc:
        raise argparse.ArgumentTypeError(f"cannot resolve host {text!r} ({exc}); give an address such as 127.0.0.1") from None
    return text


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


def ray_address_arg(text: str) -> str:
    """An argparse ``type`` for a Ray cluster's address: ``auto``, ``host:port`` or
    ``ray://host:port`` (port 1-65535, a host that resolves), checked here so that a malformed one
    fails before Ray is started; so is an address where nothing accepts a connection, or where the
    listener does not answer within :data:`ADDRESS_PROBE_TIMEOUT` s as a Ray head's gRPC servers
    do (Ray would wait for minutes): :func:`_answers_grpc`."""
    text = text.strip()
    if text == "auto":
        return text
    bare = text.removeprefix("ray://")
    host, sep, port_text = bare.rpartition(":")
    host = host.strip("[]")
    if not sep or not host or not port_text.isdigit() or not 1 <= int(port_text) <= 65535:
        raise argparse.ArgumentTypeError(f"{text!r} is not a Ray address: give host:port (port 1-65535), ray://host:port, or auto")
    try:
        answer = _answers_grpc(host, int(port_text))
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


#: The HTTP/2 connection preface and an empty SETTINGS frame: what a gRPC client sends first.
_HTTP2_PREFACE = b"PRI * HTTP/2.0\r\n\r\nSM\r\n\r\n" + bytes([0, 0, 0, 4, 0, 0, 0, 0, 0])


def _answers_grpc(host: str, port: int) -> str:
    """Whether the listener at ``host:port`` speaks HTTP/2 as Ray's GCS and Ray Client servers
    (gRPC) do: sent the connection preface, such a server answers with a SETTINGS frame (type 4)
    at once. Returns "" when it does, else what it did instead.

    Raises:
        OSError: nothing accepts a connection there within :data:`ADDRESS_PROBE_TIMEOUT` s.
    """
    import socket

    with socket.create_connection((host, port), timeout=ADDRESS_PROBE_TIMEOUT) as conn:
        try:
            conn.sendall(_HTTP2_PREFACE)
            head = b""
            while len(head) < 9:
                chunk = conn.recv(9 - len(head))
                if not chunk:
                    break
                head += chunk
        except TimeoutError:
            return f"no answer to a gRPC client's greeting within {ADDRESS_PROBE_TIMEOUT:g} s"
        except OSError as exc:
            return f"it dropped a gRPC client's greeting: {exc}"
    if len(head) == 9 and head[3] == 4:
        return ""
    return f"it answered a gRPC client's greeting with {head[:24]!r}" if head else "it closed the connection on a gRPC client's greeting"
