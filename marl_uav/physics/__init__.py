"""Physics of the UAV-assisted wireless-powered IoT network (thesis chapter 3).

Pure, vectorised NumPy functions with the units in their names. They know nothing of
reinforcement learning: the environment, the baselines and the learners all import them
from here, so each equation lives in exactly one place.

- :mod:`.channel`     air-to-ground channel gain and uplink rate (eqs 3.5-3.7, 3.12)
- :mod:`.harvesting`  non-linear RF energy harvesting (eqs 3.8-3.9, 3.14)
- :mod:`.propulsion`  rotary-wing propulsion power (eq 3.4, Zeng et al. 2019)
- :mod:`.traffic`     Poisson data buffers with overflow and upload priority (eqs 3.1-3.3)
- :mod:`.mobility`    random-walk of the mobile devices (section 3.4)
- :mod:`.layout`      where the devices are: uniform (paper) or clustered hotspots; where the bases are
"""

from marl_uav.physics.channel import channel_gain, elevation_deg, los_probability, uplink_rate_bps
from marl_uav.physics.harvesting import harvested_power_w, received_power_w
from marl_uav.physics.layout import clustered_positions_m, grid_centres_m, uniform_positions_m
from marl_uav.physics.mobility import draw_steps_m, walk_m
from marl_uav.physics.propulsion import (
    PowerCurve,
    climb_power_w,
    flight_energy_j,
    max_endurance_speed_mps,
    max_range_speed_mps,
    propulsion_power_w,
)
from marl_uav.physics.traffic import (
    SlotArrivals,
    buffer_packets,
    data_bits,
    lost_packets,
    offered_bits,
    upload_priority,
)

__all__ = [
    "PowerCurve",
    "SlotArrivals",
    "buffer_packets",
    "draw_steps_m",
    "channel_gain",
    "climb_power_w",
    "clustered_positions_m",
    "data_bits",
    "elevation_deg",
    "flight_energy_j",
    "grid_centres_m",
    "harvested_power_w",
    "los_probability",
    "lost_packets",
    "max_endurance_speed_mps",
    "max_range_speed_mps",
    "offered_bits",
    "propulsion_power_w",
    "received_power_w",
    "uniform_positions_m",
    "upload_priority",
    "uplink_rate_bps",
    "walk_m",
]
