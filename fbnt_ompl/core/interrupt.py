"""Ctrl-C held back while a block runs, so that the block stops in its own order.

Python raises KeyboardInterrupt wherever the main thread happens to be when SIGINT arrives. Inside C++ that calls
back into Python (``import torch``, Ray's core worker in ``ray.get`` / ``ray.wait``) that either ends the process
with std::terminate or is turned into a task's error. :func:`ctrl_c_deferred` turns SIGINT into a request the
block polls; KeyboardInterrupt is raised once the block has ended.
"""

from __future__ import annotations

import contextlib
import signal
import threading
from typing import Callable, Iterator


@contextlib.contextmanager
def ctrl_c_deferred() -> Iterator[Callable[[], bool]]:
    """Hold Ctrl-C back until the block ends, then raise KeyboardInterrupt.

    Yields a function that tells whether Ctrl-C was pressed since the block began, for a loop that should stop early
    and clean up. Where SIGINT is not Python's default handler (a thread, an ignored SIGINT, a caller's own handler,
    an enclosing ``ctrl_c_deferred``) nothing is changed and the function reports False.
    """
    if threading.current_thread() is not threading.main_thread() \
            or signal.getsignal(signal.SIGINT) is not signal.default_int_handler:
        yield lambda: False  # not ours to change
        return
    caught: list[int] = []
    signal.signal(signal.SIGINT, lambda signum, frame: caught.append(signum))
    try:
        yield lambda: bool(caught)
    finally:
        signal.signal(signal.SIGINT, signal.default_int_handler)
    if caught:
        raise KeyboardInterrupt
