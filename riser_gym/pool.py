"""Ctrl-C handling for the package's long jobs, and a process pool that a Ctrl-C stops cleanly.

:func:`imap_unordered` runs jobs on worker processes and yields the finished results as they
come. A Ctrl-C (SIGINT to the parent, or to its whole process group as a terminal sends it)
raises KeyboardInterrupt in the caller between results, never inside a result's handling; the
pending jobs are cancelled, the workers terminated, and the interpreter then exits.

The SIGINT handler only records the signal while the pool waits, and the wait polls: a
KeyboardInterrupt raised inside ``concurrent.futures.wait`` can leave a future's lock held by
the main thread, and the pool's manager thread, which the interpreter joins at exit, then waits
on that lock forever.
"""

from __future__ import annotations

import os
import signal
import threading
import time
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from contextlib import contextmanager
from typing import Any

POLL_S = 0.1  # how often a waiting pool looks for a recorded Ctrl-C


def _main_thread() -> bool:
    return threading.current_thread() is threading.main_thread()


@contextmanager
def sigint_ignored():
    """Ignore SIGINT in the block (main thread only), so a second Ctrl-C cannot cut a cleanup short."""
    if not _main_thread():
        yield
        return
    prev = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, prev)


class Recorded:
    """The SIGINTs recorded in a :func:`sigint_recorded` block; :meth:`deliver` passes one on to
    the handler that was installed before the block (the default raises KeyboardInterrupt)."""

    def __init__(self, prev):
        self.prev = prev
        self.count = 0

    def __bool__(self) -> bool:
        return self.count > 0

    def deliver(self) -> None:
        if not self.count:
            return
        self.count = 0
        if callable(self.prev):
            self.prev(signal.SIGINT, None)
        elif self.prev != signal.SIG_IGN:  # SIG_DFL, or a handler set outside Python
            raise KeyboardInterrupt


@contextmanager
def sigint_recorded(block: bool = False):
    """Record SIGINTs in the block instead of acting on them; yields a :class:`Recorded`. Only
    the main thread records (Python runs signal handlers there), and nothing is recorded where
    SIGINT is ignored. ``block``: SIGINT is also blocked in the block (in the calling thread,
    and so in the processes it starts there: they inherit the mask); one that arrives meanwhile
    is recorded when the block ends."""
    main = _main_thread()
    got = Recorded(signal.getsignal(signal.SIGINT) if main else None)
    install = main and got.prev != signal.SIG_IGN

    def record(signum, frame):
        got.count += 1

    if install:
        signal.signal(signal.SIGINT, record)
    mask = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT}) if block else None
    try:
        yield got
    finally:
        if mask is not None:
            signal.pthread_sigmask(signal.SIG_SETMASK, mask)  # a pending SIGINT is recorded here
        if install:
            signal.signal(signal.SIGINT, got.prev)


@contextmanager
def sigint_deferred(block: bool = False):
    """Hold a Ctrl-C back in the block: a SIGINT there is recorded (:func:`sigint_recorded`) and
    passed on at the block's end, so it never cuts the block's work short."""
    with sigint_recorded(block) as got:
        yield
    got.deliver()


def _exit_with_parent(ppid: int, period: float = 0.5) -> None:
    while os.getppid() == ppid:
        time.sleep(period)
    os._exit(1)


def _init_worker() -> None:
    """Pool initializer: ignore SIGINT (the parent handles Ctrl-C) and exit once the parent is gone."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})  # blocked by the parent while forking
    threading.Thread(
        target=_exit_with_parent, args=(os.getppid(),), daemon=True, name="exit-with-parent"
    ).start()


def _stop_pool(ex: ProcessPoolExecutor) -> None:
    """Cancel the pending jobs, terminate the workers and wait for the pool's manager thread
    (after Ctrl-C or an error). The manager thread closes its wake-up pipe as it ends; one still
    running at interpreter exit races the exit hook that writes to that pipe (EBADF traceback)."""
    with sigint_ignored():
        procs = list((getattr(ex, "_processes", None) or {}).values())
        manager = getattr(ex, "_executor_manager_thread", None)
        ex.shutdown(wait=False, cancel_futures=True)
        for p in procs:
            p.terminate()
        for p in procs:
            p.join(5)
        if manager is not None:
            manager.join(5)


def imap_unordered(
    fn: Callable[[Any], Any], items: Iterable[Any], workers: int, poll: float = POLL_S
) -> Iterator[tuple[int, Any]]:
    """``(index into items, fn(item))`` as the jobs finish, on ``workers`` processes. The workers
    ignore SIGINT and exit with the parent; a job's exception is raised here. Ctrl-C: see the
    module docstring (it is raised at most ``poll`` seconds after it arrives, or when the caller
    asks for the next result). Close the iterator (or exhaust it) to stop the pool."""
    items = list(items)
    ex = ProcessPoolExecutor(workers, initializer=_init_worker)
    ok = False
    try:
        with sigint_recorded() as got:
            # SIGINT blocked while the workers fork: none gets it before its initializer ignores it
            with sigint_recorded(block=True) as forking:
                pending = {ex.submit(fn, item): i for i, item in enumerate(items)}
            forking.deliver()  # to `got`
            while pending:
                got.deliver()
                done, _ = wait(pending, timeout=poll, return_when=FIRST_COMPLETED)
                for fut in done:
                    yield pending.pop(fut), fut.result()
            got.deliver()
        ok = True
    finally:
        if ok:
            ex.shutdown()
        else:
            _stop_pool(ex)
