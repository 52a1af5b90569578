"""PettingZoo's own API, seed and state tests over every combination of the env's options and the moves
wrapper's settings, as PettingZoo's ``all_parameter_combs_test`` runs its envs' arguments: each option changes
the spaces, the observations or the episode's course, and each combination must still be a conforming ParallelEnv
and AEC env."""

import itertools
import warnings

import pytest
from pettingzoo.test import api_test, parallel_api_test, parallel_seed_test, seed_test
from pettingzoo.test.state_test import state_test
from pettingzoo.utils import parallel_to_aec

from marl_uav.envs import Moves, MovesConfig, parallel_env

#: Each axis: its settings, each a set of EnvConfig overrides (the first is the paper's).
AXES = {
    "flight": {"2d": {}, "3d": {"flight": "3d"}},
    "association": {"priority": {}, "nearest": {"association": "nearest"},
                    "learned": {"association": "learned", "candidates_k": 4}},
    "uplinks": {"orthogonal": {}, "co_channel": {"interference": "co_channel"},
                "channels_learned": {"interference": "co_channel", "num_channels": 2, "channel_choice": "learned"}},
    "layout": {"uniform": {}, "clustered": {"device_layout": "clustered"}},
    "rules": {"paper": {}, "exact_segment_team": {"hover_release": "exact", "arrival_check": "segment",
                                                  "team_reward": True}},
    "uavs": {"n1": {"num_uavs": 1}, "n3": {"num_uavs": 3}},
    "moves": {"none": {}, "speed_only": {"moves": {"frame": "target", "heading_limit_deg": 0.0, "fit_slots": True,
                                                   "stay_in_area": True}},
              "limited_stop": {"moves": {"frame": "target", "heading_limit_deg": 45.0, "stop_at_target": True}}},
}
COMBINATIONS = [
    pytest.param({k: v for part in parts for k, v in part[1].items()}, id="-".join(name for name, _ in parts))
    for parts in itertools.product(*(settings.items() for settings in AXES.values()))
]
SHORT = {"mission_s": 60.0}  # episodes end within the tests' cycles


@pytest.fixture(autouse=True)
def _quiet():
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message="reset ignores unknown option")  # the API test passes options
        yield


def _parallel(options: dict) -> Moves:
    moves = options.get("moves", {})
    return Moves(parallel_env(**{k: v for k, v in options.items() if k != "moves"}, **SHORT), MovesConfig(**moves))


@pytest.mark.parametrize("options", COMBINATIONS)
def test_every_option_combination_passes_pettingzoos_api_seed_and_state_tests(options):
    parallel_api_test(_parallel(options), num_cycles=200)
    api_test(parallel_to_aec(_parallel(options)), num_cycles=200)
    parallel_seed_test(lambda: _parallel(options), num_cycles=100)
    seed_test(lambda: parallel_to_aec(_parallel(options)), num_cycles=100)
    state_test(parallel_to_aec(_parallel(options)), _parallel(options), num_cycles=50)
