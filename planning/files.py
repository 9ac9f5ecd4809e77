"""Files that are never half-written and folders that one run owns.

- :func:`atomic_path`: the one way files and folders are replaced: made at a temporary path
  beside the target, then renamed into place, so a reader (or a crash) sees the old one or the
  new one, never a mix; :func:`write_atomic` / :func:`write_json_atomic` write text that way.
- :func:`to_strict_json`: JSON that every strict reader accepts: NaN and infinities are
  written as ``null`` (Python's ``json`` would write the non-standard tokens ``NaN`` and
  ``Infinity``).
- :class:`RunFolder`: a lock file that makes one process the owner of an output folder while
  it works in it; a second process is refused with the owner's pid. A lock left by a process
  that no longer runs is taken over.
- :func:`check_writable_dir` / :func:`check_writable_file`: find an output that cannot be
  written before the work starts, not after it.
"""

from __future__ import annotations

import json
import math
import os
import shutil
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

#: Name of the lock file inside an owned folder.
LOCK_NAME = ".lock"


class OutputError(RuntimeError):
    """An output folder or file cannot be used; the message says which and what to do."""


def _remove(path: Path) -> None:
    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path)
    else:
        path.unlink(missing_ok=True)


@contextmanager
def atomic_path(path: Path, *, directory: bool = False) -> Iterator[Path]:
    """A temporary path beside ``path`` to write a file at (or, with ``directory``, to make and
    fill a folder at); on a normal exit it is renamed to ``path``, on an exception removed, and
    ``path`` keeps what it held. The parent folder is created.

    A file is replaced in one rename. A folder cannot be renamed over a non-empty one, so the
    old folder is first moved aside to ``.<name>.old`` and removed after the new one is in
    place; a crash between the two renames leaves ``.<name>.old``, which the next call puts back
    before it starts, so the folder is never lost.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    if directory:
        tmp, old = path.with_name(f".{path.name}.tmp"), path.with_name(f".{path.name}.old")
        if old.exists():
            if path.exists():
                _remove(old)
            else:
                os.replace(old, path)  # an earlier swap was cut between its renames
    else:
        tmp, old = path.with_name(f".{path.name}.{os.getpid()}.tmp"), None
    if tmp.exists():
        _remove(tmp)
    try:
        yield tmp
        if old is not None and path.exists():
            os.replace(path, old)
            os.replace(tmp, path)
            _remove(old)
        else:
            os.replace(tmp, path)
    except BaseException:
        if tmp.exists():
            _remove(tmp)
        raise


def write_atomic(path: Path, text: str | bytes) -> None:
    """Write ``text`` (or bytes) to ``path`` through :func:`atomic_path`, synced to disk first."""
    with atomic_path(path) as tmp:
        with open(tmp, "wb" if isinstance(text, bytes) else "w") as fh:
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())


def _finite_or_none(obj: Any) -> Any:
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: _finite_or_none(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_finite_or_none(v) for v in obj]
    return obj


def to_strict_json(obj: Any, **kwargs) -> str:
    """``json.dumps`` with non-finite floats written as ``null`` (strict JSON, RFC 8259)."""
    return json.dumps(_finite_or_none(obj), allow_nan=False, **kwargs)


def write_json_atomic(path: Path, obj: Any, *, indent: int | None = 1) -> None:
    """Write ``obj`` as strict JSON (see :func:`to_strict_json`), atomically."""
    write_atomic(path, to_strict_json(obj, indent=indent))


def check_writable_dir(path: Path, *, what: str = "output folder") -> Path:
    """Create ``path`` if needed and prove a file can be written in it.

    Raises:
        OutputError: ``path`` is a file, or the folder cannot be created or written.
    """
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise OutputError(f"{what} {path} is a file, not a folder: give a folder path.")
    try:
        path.mkdir(parents=True, exist_ok=True)
        fd, probe = tempfile.mkstemp(dir=path, prefix=".write-probe-")
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise OutputError(f"{what} {path} cannot be written ({exc.strerror or exc}): choose another folder.") from exc
    return path


def check_writable_file(path: Path, *, what: str = "output file") -> Path:
    """Prove ``path`` can be written (its folder is created), without leaving a file behind.

    Raises:
        OutputError: ``path`` is a folder, or its folder cannot be created or written.
    """
    path = Path(path)
    if path.is_dir():
        raise OutputError(f"{what} {path} is a folder: give a file path.")
    check_writable_dir(path.parent, what=f"folder of the {what}")
    if path.exists() and not os.access(path, os.W_OK):
        raise OutputError(f"{what} {path} exists and is read-only: choose another file.")
    return path


def pid_alive(pid: int) -> bool:
    """Whether a process with id ``pid`` runs on this machine (one of another user counts)."""
    if pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


class RunFolder:
    """Ownership of an output folder while a process works in it: ``with RunFolder(p): ...``.

    Entering creates ``p/.lock`` exclusively, holding this process's pid; leaving removes it.
    If the lock exists and its pid runs, :class:`OutputError` names the owner; a lock whose
    process is gone (killed) is taken over.
    """

    def __init__(self, path: Path) -> None:
        self.path = Path(path)
        self.lock = self.path / LOCK_NAME
        self._held = False

    def acquire(self) -> RunFolder:
        check_writable_dir(self.path)
        for _ in range(2):
            try:
                fd = os.open(self.lock, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
            except FileExistsError:
                try:
                    owner = int(self.lock.read_text().strip() or "0")
                except (OSError, ValueError):
                    owner = 0
                if owner != os.getpid() and pid_alive(owner):
                    raise OutputError(
                        f"{self.path} is in use by another process (pid {owner}, see {self.lock}): "
                        f"wait for it to finish or choose another folder."
                    ) from None
                self.lock.unlink(missing_ok=True)  # a stale lock of a process that is gone
                continue
            try:
                with os.fdopen(fd, "w") as fh:
                    fh.write(str(os.getpid()))
            except OSError as exc:  # a full disk
                self.lock.unlink(missing_ok=True)
                raise OutputError(
                    f"cannot write the lock {self.lock} ({exc.strerror or exc}): free space in {self.path} or choose another folder."
                ) from None
            self._held = True
            return self
        raise OutputError(f"could not take the lock {self.lock}: remove it if no process uses {self.path}.")

    def release(self) -> None:
        if self._held:
            self.lock.unlink(missing_ok=True)
            self._held = False

    def __enter__(self) -> RunFolder:
        return self.acquire()

    def __exit__(self, *exc) -> None:
        self.release()
