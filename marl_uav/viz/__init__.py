"""Views of what the UAVs do: a numpy map frame (the env's ``rgb_array``) and a Rerun logger.

:mod:`marl_uav.viz.scene` and :mod:`marl_uav.viz.raster` need numpy only (the env imports them; nothing in viz
imports the env, which hands its views a :class:`~marl_uav.viz.scene.Scene`); the Rerun logger lives in
:mod:`marl_uav.viz.rerun_logger` and is imported where it is used.
"""

from marl_uav.viz.raster import draw_frame, world_to_pixel
from marl_uav.viz.scene import Scene

__all__ = ["Scene", "draw_frame", "world_to_pixel"]
