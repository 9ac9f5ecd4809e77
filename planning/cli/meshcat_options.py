"""The Meshcat server's command-line options (``--host``, ``--port``), shared by the commands
that open a viewer: checked here, so that a bad one fails before the server starts."""

from __future__ import annotations

import argparse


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
