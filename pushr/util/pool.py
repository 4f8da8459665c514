"""A process pool whose workers stop with their coordinator: at once when it is interrupted, and when it dies.

Workers start from a clean interpreter (``forkserver`` on Linux, ``spawn`` elsewhere: no inherited threads or
open physics clients).  Two ways a plain :class:`~concurrent.futures.ProcessPoolExecutor` outlives its use:

- the coordinator is interrupted (Ctrl-C, SIGTERM): leaving the pool normally waits for the running tasks,
  whose results nobody will store; :func:`worker_pool` terminates the workers instead;
- the coordinator is killed (``kill -9``, the OOM killer): nothing tells the workers, and they (and the
  forkserver that forked them) run on, parented to init.  Every worker here holds the reading end of a pipe
  whose only writer is the coordinator and watches it from a thread: the kernel closes the pipe when the
  coordinator dies however it dies, the read sees end-of-file and the worker exits at once (the forkserver and
  multiprocessing's resource tracker then exit by themselves: their last client is gone).

Workers ignore SIGINT: a terminal's Ctrl-C reaches the whole process group, and it is the coordinator's to
handle (it keeps what finished and stops the workers).
"""

from __future__ import annotations

import contextlib
import multiprocessing
import os
import signal
import sys
import threading
import time
from collections.abc import Iterator
from concurrent.futures import ProcessPoolExecutor
from contextlib import contextmanager
from multiprocessing.connection import Connection

from pushr.util import interrupt


def _watch_coordinator(lifeline: Connection) -> None:
    """Worker initializer: ignore SIGINT; exit as soon as the coordinator's end of ``lifeline`` is closed."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)

    def watch() -> None:
        with contextlib.suppress(EOFError, OSError):
            lifeline.recv_bytes()  # the coordinator never writes: this returns only at end-of-file
        os._exit(1)  # no cleanup: the task in hand cannot be delivered to anyone

    threading.Thread(target=watch, name="pushr-coordinator-watch", daemon=True).start()


TERMINATE_WAIT_S = 2.0  # s a worker is given to die of SIGTERM before it is killed


def terminate_workers(pool: ProcessPoolExecutor) -> None:
    """Stop every worker process of ``pool`` now (SIGTERM; SIGKILL for one still alive after
    ``TERMINATE_WAIT_S``), abandoning their tasks."""
    processes = list((getattr(pool, "_processes", None) or {}).values())  # no public API before Python 3.14
    for process in processes:
        process.terminate()
    deadline = time.monotonic() + TERMINATE_WAIT_S
    for process in processes:
        process.join(max(0.0, deadline - time.monotonic()))
        if process.is_alive():
            process.kill()
            process.join()


@contextmanager
def worker_pool(workers: int) -> Iterator[ProcessPoolExecutor]:
    """A pool of ``workers`` processes that die with this one; see the module docstring.

    Leaving normally waits for the workers; leaving by an exception terminates them first.  An exception
    caused by a signal (e.g. a worker killed by the same SIGTERM) is raised as :class:`interrupt.Interrupted`."""
    context = multiprocessing.get_context("forkserver" if sys.platform.startswith("linux") else "spawn")
    lifeline, keep_alive = context.Pipe(duplex=False)  # workers get the reading end; only we hold the writer
    pool = ProcessPoolExecutor(
        max_workers=workers, mp_context=context, initializer=_watch_coordinator, initargs=(lifeline,)
    )
    try:
        yield pool
    except BaseException:
        terminate_workers(pool)
        # Waiting is quick once the workers are gone (the executor sees them die and stops its manager thread),
        # and it closes the executor's queues: without it their semaphores outlive the run, and the resource
        # tracker warns of "leaked semaphore objects" at exit.
        pool.shutdown(wait=True, cancel_futures=True)
        interrupt.check()
        raise
    else:
        pool.shutdown(wait=True)
    finally:
        keep_alive.close()
        lifeline.close()


__all__ = ["terminate_workers", "worker_pool"]
