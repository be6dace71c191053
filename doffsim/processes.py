"""Worker processes: how doffsim starts them, so that Ctrl-C stops a run in one line.

Workers are spawned (a forked copy of a process running MuJoCo's rollout
threads can hang) and ignore SIGINT: Ctrl-C in a terminal reaches every
process of the foreground group, and only the parent should answer it (it
stops the pool and reports what was finished), not each worker with a
traceback of its own. A worker ignores it from its first instruction
(:func:`spawned_pool`): a fresh interpreter whose SIGINT is ignored when it
starts installs no KeyboardInterrupt handler, so a Ctrl-C while the worker
is still importing doffsim (seconds, on a loaded machine) is no traceback
either.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import signal
import threading
from collections.abc import Iterator
from multiprocessing.context import SpawnContext
from multiprocessing.pool import Pool


def spawn_context() -> SpawnContext:
    """The multiprocessing context doffsim's pools use (spawn)."""
    return multiprocessing.get_context("spawn")


def worker_setup() -> None:
    """A pool's ``initializer``: the worker ignores SIGINT (the parent handles Ctrl-C)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


@contextlib.contextmanager
def spawned_pool(processes: int) -> Iterator[Pool]:
    """A pool of ``processes`` spawned workers that ignore SIGINT from their start.

    The parent ignores SIGINT while it starts them (they inherit it across
    the exec), then answers it again; leaving the block terminates the pool.
    Off the main thread (where no signal handler can be set) the workers
    ignore it from their initializer on.
    """
    main = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN) if main else None
    try:
        pool = spawn_context().Pool(processes, initializer=worker_setup)
    finally:
        if main:
            signal.signal(signal.SIGINT, previous)
    with pool:
        yield pool
