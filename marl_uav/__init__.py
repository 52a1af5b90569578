"""marl-uav: N-UAV wireless-powered IoT data collection for multi-agent RL research."""

from marl_uav.config import ConfigError, EnvConfig, load_env_config

__all__ = ["ConfigError", "EnvConfig", "load_env_config"]
__version__ = "0.1.0"
