"""Child processes that end with the process that started them, however it ends.

A sweep runs each trial as ``python -m marl_uav.train`` (then ``marl_uav.evaluate``) in a session of its own, so
that one Ctrl-C reaches each trial once, through the sweep. A sweep killed with SIGKILL, or by the kernel's
out-of-memory killer, forwards nothing: its trainers would run on, holding their run directories, and the rerun
that resumes the sweep would find them in use. The sweep names itself in :data:`PARENT_PID` of each child's
environment; :func:`exit_with_parent` there watches for the child being handed to another parent and then sends the
child SIGTERM, which stops a trainer as a job scheduler's would: it saves its last finished episode and exits.
"""

from __future__ import annotations

import os
import signal
import threading
import time

#: The environment variable that names the pid of the process a child must not outlive.
PARENT_PID = "MARL_UAV_PARENT_PID"
#: How often the watch looks at its parent (s): a trainer outlives a killed sweep by at most this.
POLL_S = 0.5


def exit_with_parent() -> None:
    """If :data:`PARENT_PID` is set, send this process SIGTERM once its parent is no longer that pid (the parent
    died, and the kernel handed this process to another); a daemon thread watches. Call it after the SIGTERM
    handler is set."""
    value = os.environ.get(PARENT_PID)
    if not value:
        return
    parent = int(value)

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(POLL_S)
        os.kill(os.getpid(), signal.SIGTERM)

    threading.Thread(target=watch, name="exit-with-parent", daemon=True).start()
