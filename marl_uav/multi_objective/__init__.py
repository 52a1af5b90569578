"""Multi-objective tools: preferences over the three objectives and the fronts they trace.

:mod:`~marl_uav.multi_objective.preference` maps a preference on the simplex to the env's reward
weights and back (what a preference-conditioned learner is fed); :mod:`~marl_uav.multi_objective.front`
finds the non-dominated points of a set of objective vectors and scores a front by its hypervolume
(pymoo's indicator) and its expected utility. Neither knows of torch or of the env.
"""

from marl_uav.multi_objective.preference import (
    NUM_OBJECTIVES, OBJECTIVES, preference_of, sample_preferences, simplex_grid, weights_of,
)

__all__ = ["NUM_OBJECTIVES", "OBJECTIVES", "preference_of", "sample_preferences", "simplex_grid", "weights_of"]
