"""The ``--rerun`` options that ``marl_uav.train`` and ``marl_uav.evaluate`` share.

Kept apart from :mod:`marl_uav.viz.rerun_logger` so that a CLI imports rerun-sdk only when
``--rerun`` is given: logging off costs nothing, not even the import.
"""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import dataclass
from typing import TYPE_CHECKING

from marl_uav.config import ConfigError, EnvConfig

if TYPE_CHECKING:
    from marl_uav.viz.rerun_logger import RerunLogger

SINKS = ("spawn", "save", "connect", "serve")
#: Ports of ``--rerun serve`` when none are given: Rerun's own defaults for its web viewer and gRPC server.
DEFAULT_WEB_PORT, DEFAULT_GRPC_PORT = 9090, 9876
#: Training logs episodes 0, K, 2K, ... by default with K = this.
DEFAULT_EVERY = 50


@dataclass(frozen=True)
class RerunSink:
    """Where a recording goes: ``spawn`` a viewer, ``save`` to a ``.rrd`` path, ``connect`` to a URL, or
    ``serve`` the web viewer from this process (on ``ports``: the web viewer's and the gRPC server's)."""

    mode: str
    target: str | None = None
    ports: tuple[int, int] = (DEFAULT_WEB_PORT, DEFAULT_GRPC_PORT)

    @classmethod
    def parse(cls, words: list[str]) -> RerunSink:
        """From the words after ``--rerun``: ``spawn``, ``save PATH.rrd``, ``connect [URL]`` or
        ``serve [WEB_PORT [GRPC_PORT]]``."""
        mode, rest = (words[0], words[1:]) if words else ("", [])
        if mode not in SINKS:
            raise ConfigError(f"--rerun {' '.join(words)!r}: the sink must be one of {list(SINKS)}")
        if mode == "spawn" and rest:
            raise ConfigError(f"--rerun spawn takes no argument, got {rest}")
        if mode == "save" and (len(rest) != 1 or not rest[0].endswith(".rrd")):
            raise ConfigError(f"--rerun save needs one PATH ending in .rrd, got {rest}")
        if mode == "connect" and len(rest) > 1:
            raise ConfigError(f"--rerun connect takes at most one URL, got {rest}")
        if mode == "serve":
            if len(rest) > 2 or not all(w.isdigit() and 0 < int(w) < 65536 for w in rest):
                raise ConfigError(f"--rerun serve takes at most two ports (web viewer, gRPC) in 1..65535, got {rest}")
            ports = [int(w) for w in rest] + [DEFAULT_WEB_PORT, DEFAULT_GRPC_PORT][len(rest):]
            if ports[0] == ports[1]:
                raise ConfigError(f"--rerun serve {' '.join(rest)}: the web viewer and the gRPC server need two "
                                  "different ports")
            return cls(mode, None, (ports[0], ports[1]))
        return cls(mode, rest[0] if rest else None)


def add_rerun_arguments(parser: argparse.ArgumentParser, *, training: bool) -> None:
    """``--rerun SINK [TARGET]`` (and ``--rerun-every K`` for training) on a CLI."""
    parser.add_argument("--rerun", nargs="+", metavar="SINK",
                        help="log episodes to Rerun: 'spawn' (open a viewer), 'save PATH.rrd', 'connect [URL]' (a "
                             "running viewer) or 'serve [WEB_PORT [GRPC_PORT]]' (serve the web viewer from this "
                             f"process, on ports {DEFAULT_WEB_PORT} and {DEFAULT_GRPC_PORT} by default)")
    if training:
        parser.add_argument("--rerun-every", type=int, default=DEFAULT_EVERY, metavar="K",
                            help=f"with --rerun, log every K-th training episode (default {DEFAULT_EVERY})")


def keep_serving(words: list[str] | None, logger: RerunLogger | None) -> None:
    """After a run that logged to ``--rerun serve``: keep serving its recording until Ctrl-C (or SIGTERM), so that
    a user who opens the page after the run has ended still sees all of it; return at once for any other sink.
    Says so on stderr."""
    if logger is None or not words or words[0] != "serve":
        return
    print("The run has ended; its recording is still served at the URL above, so that it can be opened and watched "
          "whole. Press Ctrl-C to stop serving.", file=sys.stderr, flush=True)
    try:
        while True:
            time.sleep(3600.0)
    except KeyboardInterrupt:  # Ctrl-C, or SIGTERM where the command raises it as one (train)
        print("stopped serving", file=sys.stderr, flush=True)


def make_logger(words: list[str], config: EnvConfig, name: str) -> RerunLogger | None:
    """The logger of ``--rerun words``, writing a recording called ``name``; None (after a warning that says
    why) when that sink can show nothing: no display to spawn a viewer on, or no viewer listening."""
    sink = RerunSink.parse(words)
    from marl_uav.viz.rerun_logger import RerunLogger, open_recording

    recording = open_recording(sink, config, name)
    return None if recording is None else RerunLogger(recording, config)
