"""Signals around the local pool's children: Ctrl-C while they start, and their parent's death.

:func:`sigint_deferred` holds a Ctrl-C back while a child process (the forkserver, a worker)
starts, so the child never dies of it half-started and this process never loses track of it;
:func:`set_parent_death_signal` makes a worker die with its parent (Linux), so ``kill -9`` of
the catalogue leaves no builders behind.
"""

from __future__ import annotations

import contextlib
import os
import signal
import sys


def set_parent_death_signal(client_pid: int) -> None:
    """Linux: die with the parent (the forkserver, which exits when the catalogue does; with
    ``spawn`` the catalogue itself), so ``kill -9`` of the catalogue leaves no builders; exit
    now if the catalogue is already gone."""
    if sys.platform.startswith("linux"):
        try:
            import ctypes

            libc = ctypes.CDLL(None, use_errno=True)
            PR_SET_PDEATHSIG = 1
            libc.prctl(PR_SET_PDEATHSIG, signal.SIGKILL)
        except Exception:  # noqa: BLE001 - best effort
            pass
    try:
        os.kill(client_pid, 0)
    except ProcessLookupError:
        os._exit(1)
    except PermissionError:
        pass


@contextlib.contextmanager
def sigint_deferred():
    """A Ctrl-C while a child process starts (the forkserver, a worker) is held back, and
    raised when the block ends.

    Two things: SIGINT is blocked in this thread, and the child inherits that mask, so the
    signal cannot reach the child before it ignores SIGINT -- the forkserver imports
    :data:`moldgen.catalogue.pool.PRELOAD` for a second or more (several under load) before it ignores SIGINT, and a
    worker forked from it has the default handler until :func:`moldgen.catalogue.pool._worker_main` runs; a Ctrl-C
    in either window killed that child with a KeyboardInterrupt traceback (multiprocessing's
    resource tracker is started the same way, bpo-33613). And this process's Python handler is
    swapped for one that only notes the signal: another thread (the CAD kernel's, numpy's)
    still takes a process-wide SIGINT, and KeyboardInterrupt raised inside
    ``Process.start()`` left a forked worker the pool did not know, hence never killed. Once
    the child is in :attr:`moldgen.catalogue.pool.LocalPool.workers`, the noted signal goes to the old handler.
    """
    if not hasattr(signal, "pthread_sigmask"):
        yield
        return
    noted: list[int] = []
    old_handler = signal.getsignal(signal.SIGINT)
    if old_handler is signal.SIG_IGN or old_handler is None:  # ignored, or not Python's
        old_handler = None
    else:
        try:
            signal.signal(signal.SIGINT, lambda signum, _frame: noted.append(signum))
        except ValueError:  # not the main thread: the mask only
            old_handler = None
    old_mask = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old_mask)  # a blocked one is noted now
        if old_handler is not None:
            signal.signal(signal.SIGINT, old_handler)
            if noted:
                if callable(old_handler):
                    old_handler(signal.SIGINT, None)  # default_int_handler: KeyboardInterrupt
                elif old_handler == signal.SIG_DFL:
                    signal.raise_signal(signal.SIGINT)
