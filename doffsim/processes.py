"""Worker processes: how doffsim starts them, so that Ctrl-C stops a run in one line.

Workers are spawned (a forked copy of a process running MuJoCo's rollout
threads can hang) and ignore SIGINT: Ctrl-C in a terminal reaches every
process of the foreground group, and only the parent should answer it (it
stops the pool and reports what was finished), not each worker with a
traceback of its own.
"""

from __future__ import annotations

import multiprocessing
import signal
from multiprocessing.context import SpawnContext


def spawn_context() -> SpawnContext:
    """The multiprocessing context doffsim's pools use (spawn)."""
    return multiprocessing.get_context("spawn")


def worker_setup() -> None:
    """A pool's ``initializer``: the worker ignores SIGINT (the parent handles Ctrl-C)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
