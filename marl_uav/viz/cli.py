"""The ``--rerun`` options that ``marl_uav.train`` and ``marl_uav.evaluate`` share.

Kept apart from :mod:`marl_uav.viz.rerun_logger` so that a CLI imports rerun-sdk only when
``--rerun`` is given: logging off costs nothing, not even the import.
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass
from typing import TYPE_CHECKING

from marl_uav.config import ConfigError, EnvConfig

if TYPE_CHECKING:
    from marl_uav.viz.rerun_logger import RerunLogger

SINKS = ("spawn", "save", "connect")
#: Training logs episodes 0, K, 2K, ... by default with K = this.
DEFAULT_EVERY = 50


@dataclass(frozen=True)
class RerunSink:
    """Where a recording goes: ``spawn`` a viewer, ``save`` to a ``.rrd`` path, ``connect`` to a URL."""

    mode: str
    target: str | None = None

    @classmethod
    def parse(cls, words: list[str]) -> RerunSink:
        """From the words after ``--rerun``: ``spawn``, ``save PATH.rrd`` or ``connect [URL]``."""
        mode, rest = (words[0], words[1:]) if words else ("", [])
        if mode not in SINKS:
            raise ConfigError(f"--rerun {' '.join(words)!r}: the sink must be one of {list(SINKS)}")
        if mode == "spawn" and rest:
            raise ConfigError(f"--rerun spawn takes no argument, got {rest}")
        if mode == "save" and (len(rest) != 1 or not rest[0].endswith(".rrd")):
            raise ConfigError(f"--rerun save needs one PATH ending in .rrd, got {rest}")
        if mode == "connect" and len(rest) > 1:
            raise ConfigError(f"--rerun connect takes at most one URL, got {rest}")
        return cls(mode, rest[0] if rest else None)


def add_rerun_arguments(parser: argparse.ArgumentParser, *, training: bool) -> None:
    """``--rerun SINK [TARGET]`` (and ``--rerun-every K`` for training) on a CLI."""
    parser.add_argument("--rerun", nargs="+", metavar="SINK",
                        help="log episodes to Rerun: 'spawn' (open a viewer), 'save PATH.rrd' or 'connect [URL]'")
    if training:
        parser.add_argument("--rerun-every", type=int, default=DEFAULT_EVERY, metavar="K",
                            help=f"with --rerun, log every K-th training episode (default {DEFAULT_EVERY})")


def make_logger(words: list[str], config: EnvConfig, name: str) -> RerunLogger:
    """The logger of ``--rerun words``, writing a recording called ``name``."""
    sink = RerunSink.parse(words)
    from marl_uav.viz.rerun_logger import RerunLogger, open_recording

    return RerunLogger(open_recording(sink, config, name), config)
