"""Ctrl-C and SIGTERM as one interruption, for every long command.

A shell starts background jobs with SIGINT ignored, and Python then never raises
KeyboardInterrupt; a batch system stops a job with SIGTERM. :func:`interruptible` makes both
raise :class:`KeyboardInterrupt` in the main thread while its block runs, so the command can
checkpoint or write what finished before it exits (with status :data:`EXIT_INTERRUPTED`), and
puts the previous handlers back afterwards.
"""

from __future__ import annotations

import signal
import threading
from collections.abc import Iterator
from contextlib import contextmanager

#: The exit status of a command stopped by Ctrl-C or SIGTERM (128 + SIGINT, the shell's convention).
EXIT_INTERRUPTED = 130


def _raise_interrupt(signum, frame):
    raise KeyboardInterrupt


@contextmanager
def interruptible() -> Iterator[None]:
    """SIGINT and SIGTERM raise KeyboardInterrupt inside the block (main thread only; elsewhere
    the handlers are left as they are, since Python only delivers signals to the main thread)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = {sig: signal.getsignal(sig) for sig in (signal.SIGINT, signal.SIGTERM)}
    signal.signal(signal.SIGINT, signal.default_int_handler)
    signal.signal(signal.SIGTERM, _raise_interrupt)
    try:
        yield
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
