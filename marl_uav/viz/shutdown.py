"""How a command line ends once a Rerun recording was abandoned; importing this does not import rerun-sdk.

:func:`marl_uav.viz.rerun_logger.end_within` abandons a recording whose sink does not take it in time, to a
thread that waits inside Rerun's native code, and sets :data:`ABANDONED`. The commands end through
:func:`exit_process`, so that ``python -m marl_uav.train`` loads rerun-sdk only when ``--rerun`` asks for it.
"""

from __future__ import annotations

import os
import sys
import threading
from typing import NoReturn

#: Set once a recording has been abandoned in this process.
ABANDONED = threading.Event()


def exit_process(code: int) -> NoReturn:
    """End a command line with status ``code``: ``sys.exit(code)``, or, once a recording was abandoned in this
    process (:data:`ABANDONED`), ``os._exit(code)`` after flushing stdout and stderr.

    The abandoned thread waits inside Rerun's native code and comes back when the sink lets go (a served web
    viewer's tab closed: about 1 s later). Coming back while the process shuts down (the interpreter's
    finalization, the native libraries' exit handlers) can abort it: status -6 and "terminate called without an
    active exception", seen once from a ``--rerun serve`` run on a busy machine whose browser was closed around
    the close's wait. Skipping the shutdown leaves that thread nothing to come back to. The commands write and
    close their files before they return their status.
    """
    if not ABANDONED.is_set():
        sys.exit(code)
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):  # a reader gone (`| head`) or a stream closed: nothing more to save
            pass
    os._exit(code)
