# BenchMARL's MASAC on the 3-UAV env through its speed-only moves: the few lines of docs/usage.md, run as they are
# (from a scratch directory: BenchMARL writes its run folder into the current one; venv: benchmarks/outside_learners.py).
from benchmarl.algorithms import MasacConfig
from benchmarl.environments.pettingzoo.common import PettingZooClass
from benchmarl.experiment import Experiment, ExperimentConfig
from benchmarl.models.mlp import MlpConfig
from torchrl.envs import PettingZooWrapper, RewardScaling

from marl_uav.envs import Moves, MovesConfig, UAVNetworkEnv


class UAVMoves(PettingZooClass):
    def get_env_fun(self, num_envs, continuous_actions, seed, device):
        return lambda: PettingZooWrapper(
            Moves(UAVNetworkEnv("multi_uav_static"),
                  MovesConfig(frame="target", heading_limit_deg=0.0, fit_slots=True, stay_in_area=True)),
            return_state=True, use_mask=False, seed=seed, device=device)

    def supports_continuous_actions(self): return True
    def supports_discrete_actions(self): return False
    def has_state(self): return True
    def has_render(self, env): return False
    def max_steps(self, env): return 700
    def info_spec(self, env): return None
    def get_env_transforms(self, env): return [RewardScaling(loc=0.0, scale=1e-3, in_keys=[("uav", "reward")])]
    @staticmethod
    def env_name(): return "marl_uav"


config = ExperimentConfig.get_from_yaml()
config.lr, config.max_n_frames = 3e-4, 120_000          # ~12 min on one busy CPU core
config.loggers, config.evaluation, config.render, config.create_json = [], False, False, False
experiment = Experiment(task=UAVMoves("uav_moves", {}), algorithm_config=MasacConfig.get_from_yaml(),
                        model_config=MlpConfig.get_from_yaml(), seed=0, config=config)
experiment.run()
# experiment.policy acts on TensorDict({"uav": {"observation": (3, 10)}}); under
# torchrl.envs.utils.set_exploration_type(ExplorationType.DETERMINISTIC) it is the trained policy without noise.
