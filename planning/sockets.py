"""The TCP sockets a process tree listens on, read from /proc (Linux): what the loopback guard of
:mod:`planning.local_ray` and its tests check."""

from __future__ import annotations

import os
import re
import socket
from pathlib import Path


def process_tree(pid: int) -> list[int]:
    """``pid`` and every process descended from it."""
    children: dict[int, list[int]] = {}
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            stat = Path(f"/proc/{entry}/stat").read_text()
        except OSError:
            continue
        ppid = int(stat[stat.rfind(")") + 2 :].split()[1])
        children.setdefault(ppid, []).append(int(entry))
    out, todo = [], [pid]
    while todo:
        p = todo.pop()
        out.append(p)
        todo.extend(children.get(p, []))
    return out


def _socket_inodes(pid: int) -> set[str]:
    found: set[str] = set()
    try:
        fds = os.listdir(f"/proc/{pid}/fd")
    except OSError:
        return found
    for fd in fds:
        try:
            m = re.fullmatch(r"socket:\[(\d+)\]", os.readlink(f"/proc/{pid}/fd/{fd}"))
        except OSError:
            continue
        if m:
            found.add(m.group(1))
    return found


def _address(hex_addr: str, family: int) -> str:
    raw = bytes.fromhex(hex_addr)
    if family == socket.AF_INET:
        return socket.inet_ntop(family, raw[::-1])
    return socket.inet_ntop(family, b"".join(raw[i : i + 4][::-1] for i in range(0, 16, 4)))


def listening_sockets(pids: list[int]) -> list[tuple[str, int, int, str]]:
    """``(address, port, pid, process name)`` of every listening TCP socket (v4 and v6) that a
    process in ``pids`` holds."""
    owner = {}
    for pid in pids:
        for inode in _socket_inodes(pid):
            owner[inode] = pid
    out = []
    for family, table in ((socket.AF_INET, "/proc/net/tcp"), (socket.AF_INET6, "/proc/net/tcp6")):
        try:
            lines = Path(table).read_text().splitlines()[1:]
        except OSError:
            continue
        for line in lines:
            fields = line.split()
            if fields[3] != "0A" or fields[9] not in owner:  # 0A: LISTEN
                continue
            addr, port = fields[1].split(":")
            pid = owner[fields[9]]
            try:
                name = Path(f"/proc/{pid}/comm").read_text().strip()
            except OSError:
                name = "?"
            out.append((_address(addr, family), int(port, 16), pid, name))
    return out


def is_loopback(host: str) -> bool:
    """True if ``host`` names only this machine (127.0.0.0/8, ::1 or localhost)."""
    import ipaddress

    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


#: The HTTP/2 connection preface and an empty SETTINGS frame: what a gRPC client sends first.
_HTTP2_PREFACE = b"PRI * HTTP/2.0\r\n\r\nSM\r\n\r\n" + bytes([0, 0, 0, 4, 0, 0, 0, 0, 0])


def grpc_answer(host: str, port: int, timeout: float) -> str:
    """Whether the listener at ``host:port`` speaks HTTP/2 as Ray's GCS and Ray Client servers
    (gRPC) do: sent the connection preface, such a server answers with a SETTINGS frame (type 4)
    at once. Returns "" when it does, else what it did instead.

    Raises:
        OSError: nothing accepts a connection there within ``timeout`` s.
    """
    with socket.create_connection((host, port), timeout=timeout) as conn:
        try:
            conn.sendall(_HTTP2_PREFACE)
            head = b""
            while len(head) < 9:
                chunk = conn.recv(9 - len(head))
                if not chunk:
                    break
                head += chunk
        except TimeoutError:
            return f"no answer to a gRPC client's greeting within {timeout:g} s"
        except OSError as exc:
            return f"it dropped a gRPC client's greeting: {exc}"
    if len(head) == 9 and head[3] == 4:
        return ""
    return f"it answered a gRPC client's greeting with {head[:24]!r}" if head else "it closed the connection on a gRPC client's greeting"
