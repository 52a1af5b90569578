# Issue 15's learner search, round 12: round 10 again (the tuned preset with fit_slots, both N = 1 envs, seed 0,
# 300 episodes) with the replay keeping the middle of the commanded speeds that fly each move instead of the
# speed flown (round 10 ran at commit 18bc5f8, which kept the speed flown). Round 10's critic saw only
# fitted speeds l / (k R), so its actor learned to command them, the lower edges of their ranges, and
# drifted to slower legs: -380961 after 50 episodes,
# -387132 at the end on paper_static. The search reads eval.csv (validation) only. Resume with:
#   python -m marl_uav.sweep configs/sweeps/learner_search_r12.yaml --out ~/sweeps/learner_search_r12 --workers 2
base: ../paper_static_tuned.yaml
episodes: 300
grid:
  config: [../paper_static_tuned.yaml, ../paper_tuned.yaml]
