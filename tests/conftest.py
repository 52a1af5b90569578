"""Fixtures the test modules share."""

from pathlib import Path

import pytest

CONFIGS = Path(__file__).resolve().parent.parent / "configs"

# A small map where the paper's learner learns in a few thousand steps: 10 static devices on
# 100 m x 100 m, 100-s missions, small networks, and the paper's weights divided by 100 (the same
# preference, rewards of order 1 instead of 100).
SMALL = f"""
extends: {CONFIGS / 'paper.yaml'}
env:
  area_width_m: 100.0
  area_height_m: 100.0
  start_box_m: [20.0, 80.0]
  num_devices: 10
  mobile_devices: 0
  mission_s: 100.0
  weights: [1.0, 1.0, 0.05, 0.01]
algo:
  buffer_size: 5000
  learning_starts: 500
  actor_hidden: [64, 64]
  actor_head: 64
  critic_hidden: [64, 64]
  tau: 0.01
  noise_sigma: 0.3
  noise_decay: 0.999
  noise_floor: 0.05
"""


@pytest.fixture
def small(tmp_path) -> Path:
    path = tmp_path / "small.yaml"
    path.write_text(SMALL)
    return path
