"""Signals and child processes: the process's signal handlers kept through native libraries that
reset them (gmsh), signals held back while a native import runs (OpenCascade), and worker processes
that end with the process that started them."""

import contextlib
import ctypes
import os
import signal
import sys
import threading
import time

#: the signals that end a command cleanly (Ctrl-C, kill, a closed terminal)
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)
#: prctl option: signal sent to this process when its parent dies (linux/prctl.h)
PR_SET_PDEATHSIG = 1
#: how often (s) a worker checks that the process that started it is still alive
PARENT_POLL_S = 0.5
#: bytes of an opaque ``struct sigaction`` buffer (152 on Linux x86-64 and arm64)
_SIGACTION_BYTES = 512


def _libc():
    return ctypes.CDLL(None, use_errno=True)


@contextlib.contextmanager
def signal_handlers_kept():
    """Run the body (a native library's initialisation: ``gmsh.initialize()`` resets SIGTERM and
    SIGHUP to their defaults) and then put back every STOP_SIGNALS disposition it had before, in
    whichever thread the body runs: a handler, the default, or an inherited 'ignore' (nohup)."""
    if not sys.platform.startswith("linux"):
        before = {s: signal.getsignal(s) for s in STOP_SIGNALS}
        try:
            yield
        finally:
            if threading.current_thread() is threading.main_thread():
                for signum, handler in before.items():
                    if handler is not None:
                        signal.signal(signum, handler)
        return
    libc = _libc()
    saved = {}
    for signum in STOP_SIGNALS:
        buffer = ctypes.create_string_buffer(_SIGACTION_BYTES)
        if libc.sigaction(signum, None, buffer) == 0:
            saved[signum] = buffer
    try:
        yield
    finally:
        for signum, buffer in saved.items():
            libc.sigaction(signum, buffer, None)


@contextlib.contextmanager
def signals_deferred():
    """Hold STOP_SIGNALS back while the body runs (a native import that would swallow the exception a
    handler raises, or turn it into an ImportError): in the main thread their handlers only note a
    signal meanwhile, and the first one noted is handled as it would have been right after the body
    (its handler called, or for the default action the signal sent again)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    noted = []

    def note(signum, frame):
        noted.append(signum)

    previous = {}
    for signum in STOP_SIGNALS:
        handler = signal.getsignal(signum)
        if handler not in (signal.SIG_IGN, None):
            previous[signum] = signal.signal(signum, note)
    try:
        yield
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, handler)
    if noted:
        signum = noted[0]
        handler = previous[signum]
        if callable(handler):
            handler(signum, None)
        else:  # the default action: end the process as the signal would have
            os.kill(os.getpid(), signum)


def bind_to_parent(parent: int):
    """In a worker process: exit when the process ``parent`` that started it is gone (a killed run must
    not leave its workers behind, waiting forever for work). On Linux the kernel kills the worker the
    moment its parent dies; everywhere a thread polls every PARENT_POLL_S. The parent's pid comes from
    the parent itself: a worker that starts after the kill has already been reparented, so its own
    getppid() would name the wrong process."""
    if sys.platform.startswith("linux"):
        try:
            _libc().prctl(PR_SET_PDEATHSIG, signal.SIGKILL)
        except (OSError, AttributeError):
            pass

    def exit_with_parent():
        while os.getppid() == parent:
            time.sleep(PARENT_POLL_S)
        os._exit(1)

    if os.getppid() != parent:
        os._exit(1)
    threading.Thread(target=exit_with_parent, daemon=True, name="exit-with-parent").start()


def dask_setup(worker=None):
    """Dask preload hook (``preload=["ctedesign.processes"]``): a LocalCluster's worker process ends
    with the process that started it."""
    bind_to_parent(os.getppid())


def stop_resource_tracker():
    """Stop (and wait for) multiprocessing's resource-tracker process that a spawned pool started:
    left alone it outlives the pool until the interpreter exits. The pool's semaphores are collected
    first, so that none restarts it; the next pool starts a new one."""
    import gc
    from multiprocessing import resource_tracker

    gc.collect()
    stop = getattr(resource_tracker._resource_tracker, "_stop", None)  # CPython 3.8+
    if stop is not None:
        stop()
